#include "sensorclouds/safety/static_world.hpp"

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>
#include <set>
#include <tuple>
#include <vector>

namespace sc::safety {
namespace {

// 0: the hashed table; 41: the plain array of a 41^3 grid (11 bricks per axis, the last partial).
class VoxelSetLayout : public ::testing::TestWithParam<int> {};

TEST_P(VoxelSetLayout, HoldsExactlyTheVoxelsItWasGiven) {
  std::mt19937_64 rng(1);
  std::uniform_int_distribution<int> c(0, 40);
  std::vector<VoxelIndex> in;
  std::set<std::tuple<int, int, int>> want;
  for (int i = 0; i < 3000; ++i) {
    const VoxelIndex v{c(rng), c(rng), c(rng)};
    in.push_back(v);
    want.insert({v.x, v.y, v.z});
  }
  const VoxelSet s(in, GetParam());
  EXPECT_EQ(s.dense(), GetParam() > 0);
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

INSTANTIATE_TEST_SUITE_P(HashedAndDense, VoxelSetLayout, ::testing::Values(0, 41));

TEST(VoxelSet, AGridPast512CubedIsHashedAndAVoxelOutsideTheGridIsRefused) {
  const std::vector<VoxelIndex> far{{600, 3, 700}};
  const VoxelSet big(far, 1024);
  EXPECT_FALSE(big.dense());
  EXPECT_TRUE(big.contains({600, 3, 700}));
  EXPECT_FALSE(big.contains({600, 3, 701}));
  EXPECT_THROW(VoxelSet(far, 512), std::invalid_argument);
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
