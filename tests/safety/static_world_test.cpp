#include "sensorclouds/safety/static_world.hpp"

#include <gtest/gtest.h>

#include <random>
#include <set>
#include <tuple>

namespace sc::safety {
namespace {

TEST(VoxelSet, HoldsExactlyTheVoxelsItWasGiven) {
  std::mt19937_64 rng(1);
  std::uniform_int_distribution<int> c(0, 40);
  std::vector<VoxelIndex> in;
  std::set<std::tuple<int, int, int>> want;
  for (int i = 0; i < 3000; ++i) {
    const VoxelIndex v{c(rng), c(rng), c(rng)};
    in.push_back(v);
    want.insert({v.x, v.y, v.z});
  }
  const VoxelSet s(in);
  EXPECT_EQ(s.size(), want.size());
  for (int x = 0; x <= 41; ++x)
    for (int y = 0; y <= 41; ++y)
      for (int z = 0; z <= 41; ++z)
        ASSERT_EQ(s.contains({x, y, z}), want.count({x, y, z}) == 1) << x << " " << y << " " << z;
  EXPECT_FALSE(s.contains({-1, 0, 0}));
  std::set<std::tuple<int, int, int>> back;
  for (const VoxelIndex& v : s.voxels()) back.insert({v.x, v.y, v.z});
  EXPECT_EQ(back, want);
}

TEST(StaticWorld, NearIsTheWorldDilatedByTheToleranceAgainstBruteForce) {
  GridConfig cfg;
  cfg.voxels_per_axis = 32;
  const Grid g(cfg);
  std::mt19937_64 rng(2);
  std::uniform_int_distribution<int> c(0, 31);
  std::vector<VoxelIndex> world;
  for (int i = 0; i < 40; ++i) world.push_back({c(rng), c(rng), c(rng)});
  const StaticWorld w(g, world, 2.2 * g.resolution_m());
  for (int x = 0; x < 32; ++x)
    for (int y = 0; y < 32; ++y)
      for (int z = 0; z < 32; ++z) {
        double best = 1e9;
        for (const VoxelIndex& v : world)
          best = std::min(best, (g.center_of(v) - g.center_of({x, y, z})).norm());
        ASSERT_EQ(w.near({x, y, z}), best <= 2.2 * g.resolution_m() + 1e-12)
            << x << " " << y << " " << z;
      }
  EXPECT_TRUE(w.occupied(world[0]));
}

}  // namespace
}  // namespace sc::safety
