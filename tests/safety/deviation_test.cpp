// The deviation processor in a real pipeline: a wall the static world knows, a person-sized
// blob it does not, and a robot link; the ROI against a brute-force classification.
#include "sensorclouds/safety/deviation.hpp"

#include <gtest/gtest.h>

#include <map>
#include <random>
#include <set>
#include <tuple>

#include "sensorclouds/core/sensor_cloud.hpp"
#include "sensorclouds/modules/count.hpp"
#include "sensorclouds/modules/mean.hpp"
#include "sensorclouds/modules/points_inserter.hpp"

namespace sc::safety {
namespace {

// Points as one frame; the frame views this object's columns.
struct XyzCloud {
  explicit XyzCloud(const std::vector<Eigen::Vector3f>& pts) {
    for (const Eigen::Vector3f& p : pts) {
      x.push_back(p.x());
      y.push_back(p.y());
      z.push_back(p.z());
    }
    columns = {{{"x", FieldType::f32, x.data()},
                {"y", FieldType::f32, y.data()},
                {"z", FieldType::f32, z.data()}}};
  }
  PointFrame frame() const { return {0.0, 0, x.size(), columns}; }
  std::vector<float> x, y, z;
  std::array<FrameColumn, 3> columns;
};

// One device's points into x, y, z (Mean) and a point count (Count), then the deviation.
struct DeviationRig {
  DeviationRig(const Grid& grid, const Deviation& deviation)
      : cam("cam", xyz_fields()), cloud(grid.config()) {
    cam.register_inserter<PointsInserter>();
    cam.register_inserter(HitsInserter{.occupancy_field = "points"});
    cloud.add_devices(cam).complete_device_registration();
    cloud.register_aggregator<Mean>({"x", "y", "z"});
    cloud.register_aggregator<Count>({"points"});
    cloud.register_processor(deviation);
    cloud.build_pipeline();
  }
  Device cam;
  SensorCloud cloud;  // after the device: destroyed before the device it points to
};

struct Scene {
  std::vector<Eigen::Vector3f> wall, blob, arm;
};

Scene make_scene() {
  Scene s;
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int i = 0; i < 20000; ++i) s.wall.push_back({1.5f, -1.0f + 2.0f * u(rng), 2.0f * u(rng)});
  for (int i = 0; i < 3000; ++i)
    s.blob.push_back({0.2f + 0.3f * u(rng), 0.1f + 0.3f * u(rng), 0.5f + 0.8f * u(rng)});
  for (int i = 0; i < 3000; ++i)
    s.arm.push_back({-0.6f + 0.01f * u(rng), -0.6f + 0.01f * u(rng), 0.2f + 0.6f * u(rng)});
  return s;
}

TEST(Deviation, TheRoiIsWhatTheWorldDoesNotExplainAndTheRobotIsNot) {
  const Scene scene = make_scene();
  const Grid grid(
      GridConfig{.voxels_per_axis = 256, .resolution_m = 0.025, .origin = Origin::center()});
  // The static world: the wall's voxels, from the wall's points.
  std::vector<VoxelIndex> wall;
  for (const Eigen::Vector3f& p : scene.wall) {
    VoxelIndex v;
    if (grid.voxel_of(p, v)) wall.push_back(v);
  }
  const StaticWorld world(grid, wall, 0.05);
  RobotBody robot;
  robot.clear(0.05f);
  robot.add({-0.595f, -0.595f, 0.2f}, {-0.595f, -0.595f, 0.8f}, 0.03f);

  DeviationRig rig(grid, Deviation{.world = &world, .robot = &robot});

  std::vector<Eigen::Vector3f> all = scene.wall;
  all.insert(all.end(), scene.blob.begin(), scene.blob.end());
  all.insert(all.end(), scene.arm.begin(), scene.arm.end());
  const XyzCloud frame(all);
  rig.cam.submit(frame.frame());
  rig.cloud.execute_pipeline();

  // Brute force: each voxel with a point, by the distance from its centre to the nearest wall
  // voxel centre and to the robot's axis.
  std::map<std::tuple<int, int, int>, bool> expected;
  for (const Eigen::Vector3f& p : all) {
    VoxelIndex v;
    if (!grid.voxel_of(p, v) || expected.count({v.x, v.y, v.z}) != 0) continue;
    const Eigen::Vector3d c = grid.center_of(v);
    bool near_world = false;
    for (const VoxelIndex& w : wall) near_world |= (grid.center_of(w) - c).norm() <= 0.05 + 1e-9;
    const Eigen::Vector2d axis(-0.595, -0.595);
    const double dz = std::max({0.0, 0.2 - c.z(), c.z() - 0.8});
    const bool on_robot = std::hypot((c.head<2>() - axis).norm(), dz) <= 0.08 + 1e-6;
    expected[{v.x, v.y, v.z}] = !near_world && !on_robot;
  }
  const Pipeline& pipe = rig.cloud.pipeline();
  std::size_t roi = 0, checked = 0;
  pipe.for_each_active([&](VoxelIndex v) {
    const auto got = pipe.value<std::uint8_t>("roi", v);
    ASSERT_TRUE(got);
    const auto it = expected.find({v.x, v.y, v.z});
    ASSERT_NE(it, expected.end());
    EXPECT_EQ(*got != 0, it->second) << v.x << " " << v.y << " " << v.z;
    roi += *got != 0;
    ++checked;
  });
  EXPECT_EQ(checked, expected.size());
  // The blob lies far from the wall and the arm: the ROI is exactly the blob's voxels.
  std::set<std::tuple<int, int, int>> blob;
  for (const Eigen::Vector3f& p : scene.blob) {
    VoxelIndex v;
    if (grid.voxel_of(p, v)) blob.insert({v.x, v.y, v.z});
  }
  EXPECT_EQ(roi, blob.size());
  EXPECT_GT(blob.size(), 2000u);
}

TEST(Deviation, WithoutAWorldEveryVoxelWithPointsDeviates) {
  DeviationRig rig(
      Grid(GridConfig{.voxels_per_axis = 64, .resolution_m = 0.05, .origin = Origin::center()}),
      Deviation{});
  const XyzCloud frame({{0.1f, 0.1f, 0.1f}, {0.5f, 0.5f, 0.5f}});
  rig.cam.submit(frame.frame());
  rig.cloud.execute_pipeline();
  std::size_t roi = 0;
  rig.cloud.pipeline().for_each_active(
      [&](VoxelIndex v) { roi += rig.cloud.pipeline().value<std::uint8_t>("roi", v).value_or(0); });
  EXPECT_EQ(roi, 2u);
}

}  // namespace
}  // namespace sc::safety
