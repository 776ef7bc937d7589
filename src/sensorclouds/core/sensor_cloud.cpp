#include "sensorclouds/core/sensor_cloud.hpp"

#include <stdexcept>

namespace sc {

SensorCloud::SensorCloud(const GridConfig& grid, const PipelineOptions& options)
    : grid_(grid), options_(options) {}

SensorCloud::SensorCloud(int voxels_per_axis, double resolution_m, Origin origin,
                         const PipelineOptions& options)
    : SensorCloud(GridConfig{voxels_per_axis, resolution_m, origin}, options) {}

SensorCloud& SensorCloud::add_device(Device& device) {
  if (devices_complete_)
    throw BuildError("device '" + device.name() + "' added after complete_device_registration()");
  devices_.push_back(&device);
  return *this;
}

SensorCloud& SensorCloud::complete_device_registration() {
  devices_complete_ = true;
  return *this;
}

SensorCloud& SensorCloud::build_pipeline() {
  if (pipeline_)
    throw BuildError("the pipeline is already built: the model is immutable after build");
  pipeline_ = std::make_unique<Pipeline>(grid_, devices_, std::move(aggregators_),
                                         std::move(processors_), options_);
  devices_complete_ = true;
  return *this;
}

void SensorCloud::execute_pipeline() {
  pipeline().execute();
}

Pipeline& SensorCloud::pipeline() {
  if (!pipeline_) throw std::logic_error("SensorCloud: build_pipeline() has not been called");
  return *pipeline_;
}
const Pipeline& SensorCloud::pipeline() const {
  if (!pipeline_) throw std::logic_error("SensorCloud: build_pipeline() has not been called");
  return *pipeline_;
}

}  // namespace sc
