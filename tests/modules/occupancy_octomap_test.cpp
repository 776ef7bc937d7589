// OccupancyRays + LogOddsOccupancy against OctoMap's insertPointCloud on the benchmark camera's
// whole frame (43,941 points): the same rays from the same origin, every voxel either map
// classifies compared. The two agree on every voxel both classify, and classify the same voxels
// up to a bounded few on the grid's boundary planes (explained below).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "fixtures/segment_box.hpp"
#include "octomap_peer.hpp"
#include "sensorclouds/core/sensor_cloud.hpp"
#include "sensorclouds/modules/log_odds.hpp"
#include "sensorclouds/modules/occupancy_rays.hpp"
#include "sensorclouds/sim/bench_scene.hpp"

namespace {

using Key = std::tuple<int, int, int>;

// How near (in voxels: 2.5 um) a ray must pass a voxel's boundary to only graze it.
constexpr double kMarginVoxels = 1e-4;
// The most voxels either map may classify alone.
constexpr std::size_t kMaxOneSided = 6;

std::string text(const Key& k) {
  std::ostringstream s;
  s << '(' << std::get<0>(k) << ", " << std::get<1>(k) << ", " << std::get<2>(k) << ')';
  return s.str();
}

// Our map after one cycle: voxel -> occupied, by world key (the centred 256^3 grid's voxel
// (i, j, k) is the world's (i - 128, j - 128, k - 128)).
std::map<Key, bool> ours(const sc::sim::BenchCloud& bench, int threads) {
  sc::Device sensor("depth", sc::xyz_fields(), bench.T_world_sensor);
  sc::SensorCloud cloud(256, 0.025, sc::Origin::center(),
                        sc::PipelineOptions{
                            .block_capacity = 65536, .active_capacity = 1 << 22, .threads = threads});
  sensor.register_inserter(sc::OccupancyRays{});
  cloud.add_devices(sensor).complete_device_registration().register_aggregator<sc::LogOddsOccupancy>(
      {"occupancy"});
  cloud.build_pipeline();
  std::vector<float> x = bench.x, y = bench.y, z = bench.z;
  const std::array<sc::FrameColumn, 3> columns = {sc::FrameColumn{"x", sc::FieldType::f32, x.data()},
                                                  sc::FrameColumn{"y", sc::FieldType::f32, y.data()},
                                                  sc::FrameColumn{"z", sc::FieldType::f32, z.data()}};
  sc::PointFrame f;
  f.count = x.size();
  f.columns = columns;
  sensor.submit(f);
  cloud.execute_pipeline();
  std::map<Key, bool> out;
  const sc::Pipeline& p = cloud.pipeline();
  p.for_each_active([&](sc::VoxelIndex v) {
    out[{v.x - 128, v.y - 128, v.z - 128}] = *p.value<float>("occupancy", v) > 0.0f;
  });
  return out;
}

// OctoMap's map of the same frame, its points in world coordinates, restricted to our grid.
std::map<Key, bool> octomaps(const sc::sim::BenchCloud& bench) {
  const sc::sim::PointsSoA w = sc::sim::to_world(bench);
  sc::bench::OctomapPeer tree(0.025);
  tree.set_points(w.x, w.y, w.z);
  const Eigen::Vector3d o = bench.T_world_sensor.translation();
  tree.insert_rays(o.x(), o.y(), o.z());
  std::map<Key, bool> out;
  for (const sc::bench::OctomapVoxel& v : tree.classified()) {
    if (std::min({v.x, v.y, v.z}) < -128 || std::max({v.x, v.y, v.z}) >= 128) continue;
    out[{v.x, v.y, v.z}] = v.occupied;
  }
  return out;
}

class AgainstOctoMap : public testing::TestWithParam<int> {};

TEST_P(AgainstOctoMap, OccupiedAndFreeVoxelsAgreeOnTheWholeBenchFrame) {
  const sc::sim::BenchCloud bench = sc::sim::make_bench_cloud();
  ASSERT_EQ(bench.size(), 43941u);
  const std::map<Key, bool> a = ours(bench, GetParam());
  const std::map<Key, bool> b = octomaps(bench);
  std::size_t both = 0, agree = 0, occupied = 0;
  std::vector<Key> only_ours, only_octomap;
  for (const auto& [k, occ] : a) {
    const auto it = b.find(k);
    if (it == b.end()) {
      only_ours.push_back(k);
      continue;
    }
    ++both;
    agree += it->second == occ;
    occupied += occ && it->second;
  }
  for (const auto& [k, occ] : b)
    if (!a.contains(k)) only_octomap.push_back(k);
  std::printf("classified by both: %zu (occupied in both %zu), agreeing %zu, ours only %zu, "
              "OctoMap only %zu\n",
              both, occupied, agree, only_ours.size(), only_octomap.size());
  // A voxel one map classifies and the other does not is one that rays only graze: a ray passes
  // within rounding of its edge or corner (the two walks, and the two transforms to world
  // coordinates, round differently there), and no ray passes through it.
  const sc::sim::PointsSoA w = sc::sim::to_world(bench);
  const Eigen::Vector3d origin = bench.T_world_sensor.translation() / 0.025;
  const auto grazed_only = [&](const Key& k) {
    int grazing = 0, through = 0;
    for (std::size_t i = 0; i < w.x.size(); ++i) {
      const Eigen::Vector3d end(w.x[i] / 0.025, w.y[i] / 0.025, w.z[i] / 0.025);
      const int hit = sc::test::segment_box(origin, end, std::get<0>(k), std::get<1>(k),
                                            std::get<2>(k), kMarginVoxels);
      grazing += hit == -1;
      through += hit == 1;
    }
    return grazing > 0 && through == 0;
  };
  for (const Key& k : only_ours) EXPECT_TRUE(grazed_only(k)) << "ours only: " << text(k);
  for (const Key& k : only_octomap) EXPECT_TRUE(grazed_only(k)) << "OctoMap only: " << text(k);
  EXPECT_GT(both, 1900000u);
  EXPECT_GT(occupied, 30000u);
  EXPECT_EQ(agree, both) << "every voxel both maps classify has the same class";
  // Measured: 3 on either side (of 1,998,078), none of them adjacent to another.
  EXPECT_LE(only_ours.size(), kMaxOneSided);
  EXPECT_LE(only_octomap.size(), kMaxOneSided);
}
INSTANTIATE_TEST_SUITE_P(Threads, AgainstOctoMap, testing::Values(1, 2));

}  // namespace
