// The paper's motivating example end to end, in the simulated cell: RGB-D + laser build the
// voxels, the thermal camera's image is projected onto them, and the ThermalFilter flags skin.
// Checked against the simulator's ground truth over 300 cycles (10 s at 30 Hz).
//
// A voxel counts as seen by a geometric sensor when it holds at least kMinPoints points in the
// cycle: the depth noise (1.5e-3 z^2, about 2 cm at the person) scatters a few points into
// voxels off the surface, and the filter ignores those. The figures over every voxel, however
// few points it holds, are printed too.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "sensorclouds/app/cell_devices.hpp"
#include "sensorclouds/core/sensor_cloud.hpp"
#include "sensorclouds/modules/count.hpp"
#include "sensorclouds/modules/mean.hpp"
#include "sensorclouds/modules/range_filter.hpp"

namespace {

constexpr std::uint32_t kMinPoints = 8;

double segment_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                        const Eigen::Vector3d& b) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  const double s = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + s * ab)).norm();
}

struct Nearest {
  double distance;  // to the body's surface (<= 0 inside)
  bool skin;
};

Nearest nearest_part(const sc::sim::RobotCell& cell, const std::vector<sc::sim::Capsule>& parts,
                     const Eigen::Vector3d& p) {
  Nearest best{1e9, false};
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const double d = segment_distance(p, parts[i].a, parts[i].b) - parts[i].radius_m;
    if (d < best.distance) {
      best = {d, cell.is_skin(cell.first_person_id() + static_cast<sc::sim::ShapeId>(i))};
    }
  }
  return best;
}

TEST(CellFusion, TheThermalFilterFindsThePersonsSkinAndLittleElse) {
  const sc::sim::RobotCell cell;
  sc::app::CellDevices devices(cell, 7);
  sc::app::register_default_inserters(devices);
  sc::SensorCloud cloud(256, 0.025, sc::Origin::center(),
                        sc::PipelineOptions{.block_capacity = 16384, .active_capacity = 262144});
  cloud.add_devices(devices.rgbd(), devices.laser(), devices.thermal())
      .complete_device_registration()
      .register_aggregator<sc::Mean>({"x", "y", "z"})
      .register_aggregator<sc::Mean>({"color"})
      .register_aggregator<sc::Count>({"points"})
      .register_processor(sc::dense_thermal_filter(36.1f, 37.2f, kMinPoints));
  cloud.build_pipeline();
  const sc::Pipeline& p = cloud.pipeline();
  const double r = cloud.grid().resolution_m();

  // 10 s from shortly before the person reaches the robot: walking in, standing, turning away.
  const double t0 = cell.person().arrive_s() - 4.0;
  std::size_t thermal_cycles = 0, flagged = 0, flagged_on_person = 0;
  std::size_t skin_seen = 0, skin_flagged = 0, person_seen = 0, person_flagged = 0;
  std::size_t skin_any = 0, skin_any_flagged = 0;
  double last_thermal = -1.0;
  for (int k = 0; k < 300; ++k) {
    const double t = t0 + k / 30.0;
    devices.publish_due(t);
    cloud.execute_pipeline();
    const auto& counts =
        static_cast<const sc::ProjectionNode&>(*devices.thermal().projections()[0]).counts();
    if (counts.frames == 0) continue;
    ++thermal_cycles;
    const double t_thermal = devices.thermal().current()->stamp_s;
    ASSERT_GT(t_thermal, last_thermal);
    last_thermal = t_thermal;
    const double t_geometry = devices.rgbd().current()->stamp_s;
    const auto parts = cell.person_capsules(t_geometry);
    p.for_each_active([&](sc::VoxelIndex v) {
      const Eigen::Vector3d m(*p.value<float>("x", v), *p.value<float>("y", v),
                              *p.value<float>("z", v));
      const bool human = *p.value<std::uint8_t>("human", v) != 0;
      const Nearest n = nearest_part(cell, parts, m);
      if (human) {
        ++flagged;
        flagged_on_person += n.distance <= r;
      }
      if (n.distance > 0.5 * r || !cell.visible_from_thermal(m, t_thermal, 2 * r)) return;
      if (n.skin) {
        ++skin_any;
        skin_any_flagged += human;
      }
      if (*p.value<std::uint32_t>("points", v) >= kMinPoints) {
        ++person_seen;
        person_flagged += human;
        if (n.skin) {
          ++skin_seen;
          skin_flagged += human;
        }
      }
    });
  }
  ASSERT_GE(thermal_cycles, 80u);
  ASSERT_GT(flagged, 500u);
  ASSERT_GT(skin_seen, 1000u);
  const double precision = static_cast<double>(flagged_on_person) / static_cast<double>(flagged);
  const double recall = static_cast<double>(skin_flagged) / static_cast<double>(skin_seen);
  std::printf(
      "300 cycles, %zu with a thermal image\n"
      "flagged human: %zu voxels, %.2f %% within one voxel of the person's body\n"
      "person's skin seen by the thermal camera and a geometric sensor: %zu voxels, %.2f %% "
      "flagged\n"
      "(all of the person's surface seen by both, clothing included: %zu voxels, %.2f %% "
      "flagged;\n skin voxels with any number of points: %zu, %.2f %% flagged)\n",
      thermal_cycles, flagged, 100.0 * precision, skin_seen, 100.0 * recall, person_seen,
      100.0 * static_cast<double>(person_flagged) / static_cast<double>(person_seen), skin_any,
      100.0 * static_cast<double>(skin_any_flagged) / static_cast<double>(skin_any));
  EXPECT_GE(precision, 0.95);
  EXPECT_GE(recall, 0.85);
}

}  // namespace
