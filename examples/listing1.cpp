// The paper's Listing 1 with stand-in point sources: an overhead "RGB-D" cloud and a floor-level
// "laser" scan feed one 256^3 model at 2.5 cm; a mean aggregator fuses x, y, z; a range filter
// marks the voxels whose height is in a band (a stand-in for the thermal filter, which needs the
// thermal camera of the devices module); an export collects them.
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <vector>

#include "sensorclouds/core/sensor_cloud.hpp"
#include "sensorclouds/modules/export.hpp"
#include "sensorclouds/modules/mean.hpp"
#include "sensorclouds/modules/points_inserter.hpp"
#include "sensorclouds/modules/range_filter.hpp"

namespace {

// A stand-in source: points on a sphere of radius r around c, in the sensor frame.
struct SpherePoints {
  std::vector<float> x, y, z;
  std::vector<sc::FrameColumn> columns;
  SpherePoints(float r, Eigen::Vector3f c, int n) {
    for (int i = 0; i < n; ++i) {
      const float u = static_cast<float>(i) / static_cast<float>(n);
      const float theta = std::acos(1.0f - 2.0f * u), phi = 2.39996323f * static_cast<float>(i);
      x.push_back(c.x() + r * std::sin(theta) * std::cos(phi));
      y.push_back(c.y() + r * std::sin(theta) * std::sin(phi));
      z.push_back(c.z() + r * std::cos(theta));
    }
    columns = {{"x", sc::FieldType::f32, x.data()},
               {"y", sc::FieldType::f32, y.data()},
               {"z", sc::FieldType::f32, z.data()}};
  }
  sc::PointFrame frame(std::uint64_t seq) const {
    return {static_cast<double>(seq) / 30.0, seq, x.size(), columns};
  }
};

}  // namespace

int main() {
  sc::SensorCloud cloud(256, 0.025, sc::Origin::center());

  sc::Device realsense("rs", sc::xyz_fields(), Eigen::Isometry3d(Eigen::Translation3d(0, 0, 2.0)));
  realsense.register_inserter<sc::PointsInserter>();
  sc::Device sick("sick", sc::xyz_fields(), Eigen::Isometry3d(Eigen::Translation3d(0, 0, 0.2)));
  sick.register_inserter<sc::PointsInserter>();

  sc::ExportBuffer out(100000);
  cloud.add_devices(realsense, sick)
      .complete_device_registration()
      .register_aggregator<sc::Mean>({"x", "y", "z"})
      .register_processor(sc::RangeFilter{.field = "z", .lo = 0.9f, .hi = 1.1f, .mask = "band"})
      .register_processor(sc::Export{.mask = "band", .fields = {"x", "y", "z"}, .out = &out});
  cloud.build_pipeline();
  std::printf("%s", cloud.pipeline().describe().c_str());

  const SpherePoints body(0.5f, {1.0f, 0.0f, -1.0f}, 20000), legs(0.3f, {1.0f, 0.0f, 0.0f}, 2000);
  for (std::uint64_t cycle = 0; cycle < 10; ++cycle) {
    realsense.submit(body.frame(cycle));
    sick.submit(legs.frame(cycle));
    cloud.execute_pipeline();
  }
  const auto& p = cloud.pipeline();
  std::printf("cycles %llu, active voxels %zu, exported %zu voxels in the band\n",
              static_cast<unsigned long long>(p.cycles()), p.active_voxels(), out.size());
  return 0;
}
