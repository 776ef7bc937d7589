// The paper's motivating example end to end, in the simulated cell: RGB-D + laser build the
// voxels, the thermal camera's image is projected onto them, and the ThermalFilter flags skin.
// Checked against the simulator's ground truth over 300 cycles (10 s at 30 Hz).
//
// Precision is counted against the skin's surface and recall over every skin voxel the thermal
// camera and a geometric sensor both see, however few points it holds; the depth noise
// (1.5e-3 z^2, about 2 cm at the person) scatters points into voxels off the surface, which the
// filter's min_points gate ignores, so recall over the voxels past the gate is printed too.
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
// Measured over seeds 7, 8, 9: precision 96.16 to 96.93 %, recall 11.30 to 11.47 % (85.48 to
// 86.47 % of the skin voxels past the gate). The gate trades recall for precision: most skin
// voxels the two sensors see hold fewer than 8 points.
constexpr double kMinPrecision = 0.96;
constexpr double kMinRecall = 0.11;
constexpr double kMinGatedRecall = 0.85;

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

struct Fusion {
  std::size_t thermal_cycles = 0, flagged = 0, flagged_on_skin = 0, flagged_on_person = 0;
  std::size_t skin = 0, skin_flagged = 0;              // every skin voxel both kinds of sensor see
  std::size_t skin_gated = 0, skin_gated_flagged = 0;  // of those, the ones past min_points
};

// One 10 s run of the cell (sensor noise from `seed`) with the thermal filter, against the
// simulator's ground truth at each thermal frame.
Fusion run_cell(std::uint64_t seed) {
  const sc::sim::RobotCell cell;
  sc::app::CellDevices devices(cell, seed);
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
  Fusion f;
  double last_thermal = -1.0;
  for (int k = 0; k < 300; ++k) {
    const double t = t0 + k / 30.0;
    devices.publish_due(t);
    cloud.execute_pipeline();
    const auto& counts =
        static_cast<const sc::ProjectionNode&>(*devices.thermal().projections()[0]).counts();
    if (counts.frames == 0) continue;
    ++f.thermal_cycles;
    const double t_thermal = devices.thermal().current()->stamp_s;
    EXPECT_GT(t_thermal, last_thermal);
    last_thermal = t_thermal;
    const double t_geometry = devices.rgbd().current()->stamp_s;
    const auto parts = cell.person_capsules(t_geometry);
    p.for_each_active([&](sc::VoxelIndex v) {
      // Every active voxel holds points of a geometric sensor this cycle (the thermal camera
      // inserts none): "seen by a geometric sensor".
      const Eigen::Vector3d m(*p.value<float>("x", v), *p.value<float>("y", v),
                              *p.value<float>("z", v));
      const bool human = *p.value<std::uint8_t>("human", v) != 0;
      const Nearest n = nearest_part(cell, parts, m);
      const bool on_surface = std::abs(n.distance) <= r;  // within a voxel of the body's surface
      if (human) {
        ++f.flagged;
        f.flagged_on_person += n.distance <= r;
        f.flagged_on_skin += on_surface && n.skin;
      }
      if (!n.skin || std::abs(n.distance) > 0.5 * r ||
          !cell.visible_from_thermal(m, t_thermal, 2 * r))
        return;
      ++f.skin;
      f.skin_flagged += human;
      if (*p.value<std::uint32_t>("points", v) >= kMinPoints) {
        ++f.skin_gated;
        f.skin_gated_flagged += human;
      }
    });
  }
  return f;
}

double ratio(std::size_t a, std::size_t b) { return static_cast<double>(a) / static_cast<double>(b); }

// Precision against the skin surface (a flagged voxel counts only within one voxel of a skin
// part: the body's interior and its clothing count against it), recall over every skin voxel
// that the thermal camera and a geometric sensor both see, whatever its point count, over
// several noise seeds. The thresholds are the measured worst seed, rounded down.
TEST(CellFusion, TheThermalFilterFindsThePersonsSkinAndLittleElse) {
  for (const std::uint64_t seed : {7u, 8u, 9u}) {
    const Fusion f = run_cell(seed);
    ASSERT_GE(f.thermal_cycles, 80u);
    ASSERT_GT(f.flagged, 500u);
    ASSERT_GT(f.skin, 5000u);
    const double precision = ratio(f.flagged_on_skin, f.flagged);
    const double recall = ratio(f.skin_flagged, f.skin);
    std::printf(
        "seed %llu: %zu thermal cycles; flagged %zu voxels: %.2f %% on the skin's surface, "
        "%.2f %% within a voxel of the body; skin seen by the thermal camera and a geometric "
        "sensor: %zu voxels, %.2f %% flagged (of the %zu past min_points %u: %.2f %%)\n",
        static_cast<unsigned long long>(seed), f.thermal_cycles, f.flagged, 100.0 * precision,
        100.0 * ratio(f.flagged_on_person, f.flagged), f.skin, 100.0 * recall, f.skin_gated,
        kMinPoints, 100.0 * ratio(f.skin_gated_flagged, f.skin_gated));
    EXPECT_GE(precision, kMinPrecision) << "seed " << seed;
    EXPECT_GE(recall, kMinRecall) << "seed " << seed;
    EXPECT_GE(ratio(f.skin_gated_flagged, f.skin_gated), kMinGatedRecall) << "seed " << seed;
  }
}

}  // namespace
