// The benchmark cloud: size, bounds, labels, determinism, and its time per image.

#include "sensorclouds/sim/bench_scene.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <numbers>
#include <set>

#include "sensorclouds/sim/back_projection.hpp"

namespace sc::sim {
namespace {

std::set<Label> labels_of(const BenchCloud& cloud) {
  return {cloud.label.begin(), cloud.label.end()};
}

void expect_finite_and_inside_cell(const BenchCloud& cloud) {
  const PointsSoA p_world = to_world(cloud);
  ASSERT_EQ(p_world.size(), cloud.size());
  for (std::size_t i = 0; i < p_world.size(); ++i) {
    for (const float c : {p_world.x[i], p_world.y[i], p_world.z[i]}) {
      ASSERT_TRUE(std::isfinite(c)) << i;
      ASSERT_GE(c, -3.2f) << i;
      ASSERT_LE(c, 3.2f) << i;
    }
  }
}

TEST(BenchCloud, HasExactly43941FinitePointsInsideTheCell) {
  const BenchCloud cloud = make_bench_cloud();
  ASSERT_EQ(cloud.size(), 43941U);
  ASSERT_EQ(cloud.y.size(), 43941U);
  ASSERT_EQ(cloud.z.size(), 43941U);
  ASSERT_EQ(cloud.label.size(), 43941U);
  expect_finite_and_inside_cell(cloud);
}

TEST(BenchCloud, FullCloudKeepsNearlyEveryPixel) {
  const BenchCloud full = make_bench_cloud_full();
  EXPECT_GE(full.size(), 270000U);
  EXPECT_LE(full.size(), 307000U);
  ASSERT_EQ(full.label.size(), full.size());
  expect_finite_and_inside_cell(full);
}

TEST(BenchCloud, SeesFloorWallsTableAndPerson) {
  for (const BenchCloud& cloud : {make_bench_cloud(), make_bench_cloud_full()}) {
    const std::set<Label> seen = labels_of(cloud);
    for (const Label label : {Label::floor, Label::wall, Label::table, Label::person}) {
      EXPECT_TRUE(seen.count(label)) << to_string(label);
    }
    EXPECT_FALSE(seen.count(Label::none));
  }
}

TEST(BenchCloud, IsARegularStrideThroughTheFullCloud) {
  const BenchCloud full = make_bench_cloud_full(3);
  const BenchCloud cloud = make_bench_cloud(1000, 3);
  ASSERT_EQ(cloud.size(), 1000U);
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const std::size_t j = i * full.size() / 1000;
    ASSERT_EQ(cloud.x[i], full.x[j]);
    ASSERT_EQ(cloud.y[i], full.y[j]);
    ASSERT_EQ(cloud.z[i], full.z[j]);
    ASSERT_EQ(cloud.label[i], full.label[j]);
  }
  EXPECT_THROW(make_bench_cloud(full.size() + 1, 3), std::invalid_argument);
}

TEST(BenchCloud, SameSeedIsBitIdenticalAndOtherSeedsDiffer) {
  const BenchCloud a = make_bench_cloud(kBenchPoints, 1);
  const BenchCloud b = make_bench_cloud(kBenchPoints, 1);
  const BenchCloud c = make_bench_cloud(kBenchPoints, 2);
  EXPECT_EQ(a.x, b.x);
  EXPECT_EQ(a.y, b.y);
  EXPECT_EQ(a.z, b.z);
  EXPECT_EQ(a.label, b.label);
  EXPECT_NE(a.z, c.z);
}

TEST(BenchCloud, CameraPoseIsTwoMetresUpPitchedThirtyDegreesDown) {
  const Eigen::Isometry3d T = make_bench_camera().T_world_sensor;
  EXPECT_TRUE(T.isApprox(make_bench_cloud(10).T_world_sensor));
  EXPECT_NEAR((T.translation() - Eigen::Vector3d(-2.6, -2.6, 2.0)).norm(), 0.0, 1e-12);
  const Eigen::Vector3d forward = T.linear().col(2);
  EXPECT_NEAR(std::asin(-forward.z()), std::numbers::pi / 6.0, 1e-12);
  EXPECT_NEAR(std::atan2(forward.y(), forward.x()), std::numbers::pi / 4.0, 1e-12);
}

// Without noise, every back-projected point lies on the surface it is labelled with.
TEST(BenchCloud, NoiselessPointsLieOnTheirSurfaces) {
  const Scene scene = make_bench_scene();
  const DepthCamera camera = make_bench_camera();
  PointsSoA p_sensor;
  std::vector<Label> labels;
  back_project(camera.render_noiseless(scene), camera.intrinsics, p_sensor, labels);
  const PointsSoA p_world = transform_points(camera.T_world_sensor, p_sensor);
  std::size_t on_walls = 0;
  for (std::size_t i = 0; i < p_world.size(); ++i) {
    const Eigen::Vector3d p(p_world.x[i], p_world.y[i], p_world.z[i]);
    if (labels[i] == Label::floor) {
      ASSERT_NEAR(p.z(), 0.0, 1e-4) << i;
    }
    if (labels[i] == Label::wall) {
      ASSERT_NEAR(std::max(p.x(), p.y()), 3.0, 1e-4) << i;  // only the walls x = 3, y = 3
      ++on_walls;
    }
    if (labels[i] == Label::table) {
      ASSERT_LE(p.z(), 0.75 + 1e-4) << i;
    }
    if (labels[i] == Label::person) {
      ASSERT_LE(p.z(), 1.75 + 1e-4) << i;
    }
  }
  EXPECT_GT(on_walls, 10000U);
}

// Reports the time per 640 x 480 frame (ray cast + noise, one thread). Not asserted: it depends
// on the machine and the build type; the budget is 33 ms (30 Hz) in a Release build.
TEST(BenchCloud, ReportsRenderTimePerImage) {
  const Scene scene = make_bench_scene();
  const DepthCamera camera = make_bench_camera();
  std::mt19937_64 rng(1);
#ifdef NDEBUG
  constexpr int kFrames = 5;
#else
  constexpr int kFrames = 1;  // unoptimised Eigen is ~100x slower; the number means little there
#endif
  double best_ms = 1e9;
  for (int i = 0; i < kFrames; ++i) {
    const auto start = std::chrono::steady_clock::now();
    const DepthImage image = camera.render(scene, rng);
    const auto stop = std::chrono::steady_clock::now();
    ASSERT_GT(image.valid_count(), 0U);
    best_ms = std::min(best_ms, std::chrono::duration<double, std::milli>(stop - start).count());
  }
  RecordProperty("render_ms_per_image", std::to_string(best_ms));
  std::cout << "[ sc_sim   ] 640x480 depth image: " << best_ms << " ms (best of " << kFrames
            << ")\n";
}

}  // namespace
}  // namespace sc::sim
