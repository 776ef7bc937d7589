// OccupancyRays + LogOddsOccupancy against an analytic case and a brute-force segment/voxel
// intersection (the comparison with OctoMap is occupancy_octomap_test.cpp).
#include "sensorclouds/modules/occupancy_rays.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <set>
#include <tuple>
#include <vector>

#include "fixtures/segment_box.hpp"
#include "sensorclouds/core/sensor_cloud.hpp"
#include "sensorclouds/modules/log_odds.hpp"
#include "sensorclouds/sim/bench_scene.hpp"

namespace {

using Key = std::tuple<int, int, int>;

struct Cloud {
  std::vector<float> x, y, z;
  std::array<sc::FrameColumn, 3> columns;
  sc::PointFrame frame() {
    columns = {sc::FrameColumn{"x", sc::FieldType::f32, x.data()},
               sc::FrameColumn{"y", sc::FieldType::f32, y.data()},
               sc::FrameColumn{"z", sc::FieldType::f32, z.data()}};
    sc::PointFrame f;
    f.count = x.size();
    f.columns = columns;
    return f;
  }
  void add(double px, double py, double pz) {
    x.push_back(static_cast<float>(px));
    y.push_back(static_cast<float>(py));
    z.push_back(static_cast<float>(pz));
  }
};

struct Rig {
  sc::Device sensor;
  sc::SensorCloud cloud;
  Rig(const Eigen::Isometry3d& pose, int n, double r, sc::Origin origin,
      std::size_t active = 1 << 20, int threads = 1, int stop_after_cleared = 0)
      : sensor("depth", sc::xyz_fields(), pose),
        cloud(n, r, origin,
              sc::PipelineOptions{
                  .block_capacity = 65536, .active_capacity = active, .threads = threads}) {
    sc::OccupancyRays rays;
    rays.stop_after_cleared = stop_after_cleared;
    sensor.register_inserter(rays);
    cloud.add_devices(sensor)
        .complete_device_registration()
        .register_aggregator<sc::LogOddsOccupancy>({"occupancy"});
    cloud.build_pipeline();
  }
  // Voxel -> log-odds of every voxel the last cycle touched.
  std::map<Key, float> touched() const {
    std::map<Key, float> out;
    const sc::Pipeline& p = cloud.pipeline();
    p.for_each_active([&](sc::VoxelIndex v) {
      out[{v.x, v.y, v.z}] = *p.value<float>("occupancy", v);
    });
    return out;
  }
};

const float kHit = sc::log_odds(0.7);
const float kMiss = sc::log_odds(0.4);

TEST(OccupancyRays, AxisAlignedRayMissesEveryVoxelBeforeTheEndAndHitsTheEnd) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(0.5, 0.5, 0.5);
  Rig rig(pose, 16, 1.0, sc::Origin::corner());
  Cloud c;
  c.add(10.0, 0.0, 0.0);  // sensor frame: (10.5, 0.5, 0.5) in the world
  rig.sensor.submit(c.frame());
  rig.cloud.execute_pipeline();
  const auto t = rig.touched();
  ASSERT_EQ(t.size(), 11u);
  for (int i = 0; i < 10; ++i) EXPECT_FLOAT_EQ(t.at({i, 0, 0}), kMiss) << i;
  EXPECT_FLOAT_EQ(t.at({10, 0, 0}), kHit);
  const sc::InsertCounts& n = rig.cloud.pipeline().inserter_stats()[0].cycle;
  EXPECT_EQ(n.points, 1u);
  EXPECT_EQ(n.inserted, 1u);
}

// A full active set drops the misses past it, counted, and keeps the first ones in memory order
// (the hit first: it is numbered before the misses are drained).
TEST(OccupancyRays, AFullActiveSetKeepsTheFirstVoxelsAndCountsTheRest) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(0.5, 0.5, 0.5);
  for (const int threads : {1, 2}) {
    Rig rig(pose, 16, 1.0, sc::Origin::corner(), 5, threads);
    Cloud c;
    c.add(10.0, 0.0, 0.0);  // a hit at x = 10, misses at x = 0 .. 9
    rig.sensor.submit(c.frame());
    rig.cloud.execute_pipeline();
    const auto t = rig.touched();
    ASSERT_EQ(t.size(), 5u) << threads;
    EXPECT_FLOAT_EQ(t.at({10, 0, 0}), kHit);
    // Blocks are 4 voxels wide: x = 0 .. 3 come first, in the block of x = 0.
    for (int i = 0; i < 4; ++i) EXPECT_FLOAT_EQ(t.at({i, 0, 0}), kMiss) << i;
    EXPECT_EQ(rig.cloud.pipeline().inserter_stats()[0].cycle.overflow, 6u) << threads;
  }
}

TEST(OccupancyRays, AHitWinsOverAMissInTheSameCycleAndMissesRepeatAcrossCycles) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(0.5, 0.5, 0.5);
  Rig rig(pose, 16, 1.0, sc::Origin::corner());
  Cloud c;
  c.add(10.0, 0.0, 0.0);
  c.add(4.0, 0.0, 0.0);  // its end voxel lies on the first ray: hit wins
  for (int cycle = 1; cycle <= 3; ++cycle) {
    rig.sensor.submit(c.frame());
    rig.cloud.execute_pipeline();
    const auto t = rig.touched();
    const auto k = static_cast<float>(cycle);
    EXPECT_NEAR(t.at({4, 0, 0}), std::min(k * kHit, sc::log_odds(0.971)), 1e-5);
    EXPECT_NEAR(t.at({3, 0, 0}), std::max(k * kMiss, sc::log_odds(0.1192)), 1e-5);
  }
}

TEST(OccupancyRays, PointsOutsideTheGridStillClearTheVoxelsInsideAndAreCounted) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(0.5, 0.5, 0.5);
  Rig rig(pose, 16, 1.0, sc::Origin::corner());
  Cloud c;
  c.add(30.0, 0.0, 0.0);
  c.add(std::nan(""), 0.0, 0.0);
  c.add(0.0, std::numeric_limits<double>::infinity(), 0.0);
  rig.sensor.submit(c.frame());
  rig.cloud.execute_pipeline();
  const auto t = rig.touched();
  ASSERT_EQ(t.size(), 16u);
  for (const auto& [k, l] : t) EXPECT_FLOAT_EQ(l, kMiss);
  const sc::InsertCounts& n = rig.cloud.pipeline().inserter_stats()[0].cycle;
  EXPECT_EQ(n.out_of_grid, 1u);
  EXPECT_EQ(n.non_finite, 2u);
  EXPECT_EQ(n.inserted, 0u);
}

// Grids up to 512^3 collect misses in a grid-wide bit set (one per thread), larger ones per
// block: both must give the same voxels.
class FreeVoxels : public testing::TestWithParam<std::tuple<int, int>> {};

TEST_P(FreeVoxels, AreExactlyThoseTheSegmentCrosses) {
  const auto [n, threads] = GetParam();
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(0.3, 19.7);
  for (int trial = 0; trial < 100; ++trial) {
    const Eigen::Vector3d o(u(rng), u(rng), u(rng)), p(u(rng), u(rng), u(rng));
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.translation() = o;
    Rig rig(pose, n, 1.0, sc::Origin::corner(), 1 << 14, threads);
    Cloud c;
    c.add(p.x() - o.x(), p.y() - o.y(), p.z() - o.z());
    rig.sensor.submit(c.frame());
    rig.cloud.execute_pipeline();
    const auto t = rig.touched();
    const Key end{static_cast<int>(std::floor(c.x[0] + o.x())),
                  static_cast<int>(std::floor(c.y[0] + o.y())),
                  static_cast<int>(std::floor(c.z[0] + o.z()))};
    ASSERT_TRUE(t.count(end)) << trial;
    EXPECT_FLOAT_EQ(t.at(end), kHit);
    const Eigen::Vector3d pe(c.x[0] + o.x(), c.y[0] + o.y(), c.z[0] + o.z());
    for (int x = 0; x < 20; ++x)
      for (int y = 0; y < 20; ++y)
        for (int z = 0; z < 20; ++z) {
          const Key k{x, y, z};
          if (k == end) continue;
          const int crossed = sc::test::segment_box(o, pe, x, y, z, 1e-7);
          if (crossed < 0) continue;
          EXPECT_EQ(t.count(k) == 1, crossed == 1)
              << "trial " << trial << " voxel " << x << "," << y << "," << z;
          if (t.count(k)) {
            EXPECT_FLOAT_EQ(t.at(k), kMiss);
          }
        }
  }
}

INSTANTIATE_TEST_SUITE_P(GridWideAndPerBlock, FreeVoxels,
                         testing::Values(std::tuple{20, 1}, std::tuple{20, 2}, std::tuple{600, 1}));

// Rays that end in space the frame's earlier rays cleared: a subset of the exact rays' voxels,
// each with the exact value, nearly all of them; the same voxels every cycle and every run.
class EndingInClearedSpace : public testing::TestWithParam<std::tuple<int, int>> {};

TEST_P(EndingInClearedSpace, LeavesFewOfTheExactVoxelsUnknownAndNoneWrong) {
  const auto [n, threads] = GetParam();
  const sc::sim::BenchCloud bench = sc::sim::make_bench_cloud(6000, 3);
  Cloud c;
  c.x = bench.x;
  c.y = bench.y;
  c.z = bench.z;
  const auto run = [&](int stop, int cycles) {
    Rig rig(bench.T_world_sensor, n, 0.025, sc::Origin::center(), 1 << 21, threads, stop);
    std::map<Key, float> first;
    const auto keys = [](const std::map<Key, float>& m) {
      std::set<Key> out;
      for (const auto& kv : m) out.insert(kv.first);
      return out;
    };
    for (int k = 0; k < cycles; ++k) {
      rig.sensor.submit(c.frame());
      rig.cloud.execute_pipeline();
      const auto t = rig.touched();
      if (k == 0) {
        first = t;
      } else {
        EXPECT_EQ(keys(t), keys(first)) << "cycle " << k;  // log-odds add up over cycles
      }
    }
    return first;
  };
  const auto exact = run(0, 1);
  const auto within = [&](const std::map<Key, float>& part) {
    std::size_t wrong = 0;
    for (const auto& [key, value] : part) {
      const auto it = exact.find(key);
      wrong += it == exact.end() || it->second != value;
    }
    return wrong;
  };
  const auto early = run(16, 3);
  EXPECT_EQ(run(16, 1), early);
  const auto eager = run(1, 1);  // a ray ends at the first voxel cleared before it
  EXPECT_EQ(within(early), 0u);
  EXPECT_EQ(within(eager), 0u);
  const double exact_size = static_cast<double>(exact.size());
  std::printf("exact rays: %zu voxels; ending after 16 cleared: %zu; after 1: %zu\n", exact.size(),
              early.size(), eager.size());
  EXPECT_GE(static_cast<double>(early.size()), 0.995 * exact_size);
  EXPECT_LT(static_cast<double>(eager.size()), 0.99 * exact_size);
}
// The grid-wide bit set on one and two threads, and the per-block bits of a large grid.
INSTANTIATE_TEST_SUITE_P(GridWideAndPerBlock, EndingInClearedSpace,
                         testing::Values(std::tuple{256, 1}, std::tuple{256, 2},
                                         std::tuple{1024, 1}));

}  // namespace
