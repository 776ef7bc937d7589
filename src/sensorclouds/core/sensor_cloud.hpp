// SensorCloud: the application's entry point, in the shape of the paper's Listing 1.
//
//   sc::SensorCloud cloud(256, 0.025, sc::Origin::center());
//   sc::Device camera("rs", sc::xyz_fields(), T_world_camera);
//   camera.register_inserter<sc::PointsInserter>();
//   cloud.add_devices(camera, laser)
//       .complete_device_registration()
//       .register_aggregator<sc::Mean>({"x", "y", "z"})
//       .register_processor(sc::thermal_filter(36.1f, 37.2f));
//   cloud.build_pipeline();
//   cloud.execute_pipeline();
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "sensorclouds/core/aggregator.hpp"
#include "sensorclouds/core/device.hpp"
#include "sensorclouds/core/grid.hpp"
#include "sensorclouds/core/pipeline.hpp"
#include "sensorclouds/core/processor_node.hpp"

namespace sc {

class SensorCloud {
 public:
  explicit SensorCloud(const GridConfig& grid, const PipelineOptions& options = {});
  SensorCloud(int voxels_per_axis, double resolution_m, Origin origin,
              const PipelineOptions& options = {});

  /// Devices stay owned by the caller and must outlive the cloud.
  template <class... D>
  SensorCloud& add_devices(D&... devices) {
    (add_device(devices), ...);
    return *this;
  }
  SensorCloud& add_device(Device& device);
  SensorCloud& complete_device_registration();

  template <class A>
  SensorCloud& register_aggregator(std::vector<std::string> fields, const A& aggregator = {}) {
    A a = aggregator;
    if constexpr (requires { a.prepare(); }) a.prepare();
    aggregators_.push_back(
        {std::string(A::name), std::move(fields),
         [a](FieldType t, std::size_t width) { return make_aggregator_node(a, t, width); }});
    return *this;
  }

  template <ProcessorModule P>
  SensorCloud& register_processor(P processor = {}) {
    processors_.push_back(std::make_unique<ProcessorNodeImpl<P>>(std::move(processor)));
    return *this;
  }

  /// Composes the model, checks every contract, orders and allocates. Throws BuildError.
  SensorCloud& build_pipeline();
  /// One real-time cycle over each device's newest frame.
  void execute_pipeline();

  bool built() const { return pipeline_ != nullptr; }
  /// The built pipeline (throws std::logic_error before build_pipeline()).
  Pipeline& pipeline();
  const Pipeline& pipeline() const;
  const Grid& grid() const { return grid_; }

 private:
  Grid grid_;
  PipelineOptions options_;
  std::vector<Device*> devices_;
  bool devices_complete_ = false;
  std::vector<AggregatorRegistration> aggregators_;
  std::vector<std::unique_ptr<ProcessorNode>> processors_;
  std::unique_ptr<Pipeline> pipeline_;
};

}  // namespace sc
