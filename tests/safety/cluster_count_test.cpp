// The cluster counter against a brute-force enumeration of the same lattice windows, and the
// guarantee it gives: points inside any cube of edge cluster/2 are counted whole.
#include "sensorclouds/safety/cluster_count.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <tuple>
#include <vector>

namespace sc::safety {
namespace {

struct Weighted {
  Eigen::Vector3d p;
  std::uint32_t w;
};

// Every window with min corner cell (i, j, k): the sum of the points whose cells lie in it.
std::uint32_t brute_max_window(const std::vector<Weighted>& pts, double cluster) {
  const double h = cluster / 2.0;
  std::map<std::tuple<long, long, long>, std::uint64_t> windows;
  for (const Weighted& a : pts) {
    const long x = std::lround(std::floor(a.p.x() / h)), y = std::lround(std::floor(a.p.y() / h)),
               z = std::lround(std::floor(a.p.z() / h));
    for (int o = 0; o < 8; ++o)
      windows[{x - (o & 1), y - ((o >> 1) & 1), z - ((o >> 2) & 1)}] += a.w;
  }
  std::uint64_t best = 0;
  for (const auto& [k, v] : windows) best = std::max(best, v);
  return static_cast<std::uint32_t>(best);
}

TEST(ClusterCounter, MatchesABruteForceEnumerationOfTheWindows) {
  std::mt19937_64 rng(1);
  ClusterCounter c(4096);
  for (int trial = 0; trial < 50; ++trial) {
    std::uniform_real_distribution<double> u(-0.6, 0.6);
    std::uniform_int_distribution<std::uint32_t> w(1, 9);
    std::vector<Weighted> pts;
    const int n = 10 + trial * 20;
    for (int i = 0; i < n; ++i) pts.push_back({{u(rng), u(rng), u(rng)}, w(rng)});
    c.clear(0.1);
    std::uint64_t total = 0;
    for (const Weighted& a : pts) {
      c.add(a.p, a.w);
      total += a.w;
    }
    ASSERT_FALSE(c.overflow());
    EXPECT_EQ(c.total(), total);
    EXPECT_EQ(c.max_window(), brute_max_window(pts, 0.1)) << "trial " << trial;
  }
}

TEST(ClusterCounter, CountsWholeAnyClusterThatFitsInACubeOfHalfTheEdge) {
  std::mt19937_64 rng(2);
  ClusterCounter c(1024);
  for (int trial = 0; trial < 500; ++trial) {
    std::uniform_real_distribution<double> corner(-2.0, 2.0), in(0.0, 0.05);
    const Eigen::Vector3d o(corner(rng), corner(rng), corner(rng));
    c.clear(0.1);
    for (int i = 0; i < 70; ++i) c.add(o + Eigen::Vector3d(in(rng), in(rng), in(rng)), 1);
    EXPECT_GE(c.max_window(), 70u);
  }
}

TEST(ClusterCounter, NeverJoinsPointsFartherApartThanTheClusterEdge) {
  // Points on a lattice 0.11 m apart: no window of 0.1 m holds two of them.
  ClusterCounter c(4096);
  c.clear(0.1);
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) c.add({0.11 * i + 0.003, 0.11 * j + 0.003, 0.5}, 5);
  EXPECT_EQ(c.max_window(), 5u);
}

TEST(ClusterCounter, AnOverflowOrAnUnplaceablePointCountsEverything) {
  ClusterCounter c(4);
  c.clear(0.1);
  for (int i = 0; i < 10; ++i) c.add({1.0 * i, 0, 0}, 2);  // 10 cells, room for 4
  EXPECT_TRUE(c.overflow());
  EXPECT_EQ(c.max_window(), 20u);
  c.clear(0.1);
  c.add({std::nan(""), 0, 0}, 3);
  c.add({0, 0, 0}, 1);
  EXPECT_EQ(c.max_window(), 4u);
}

}  // namespace
}  // namespace sc::safety
