// The cluster counter against a brute-force enumeration of the same lattice windows, and the
// guarantee it gives: points inside any cube of edge cluster/2 are counted whole.
#include "sensorclouds/safety/cluster_count.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <stdexcept>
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

// 0: every count cell by cell; 65536: in the dense box whenever the cells are compact enough.
class ClusterCounterPath : public ::testing::TestWithParam<std::size_t> {};

TEST_P(ClusterCounterPath, MatchesABruteForceEnumerationOfTheWindows) {
  std::mt19937_64 rng(1);
  ClusterCounter c(4096, 1, GetParam());
  int dense = 0;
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
    dense += c.dense_now() ? 1 : 0;
    EXPECT_EQ(c.max_window(), brute_max_window(pts, 0.1)) << "trial " << trial;
  }
  if (GetParam() == 0) {
    EXPECT_EQ(dense, 0);
  } else {
    EXPECT_GT(dense, 10);  // both ways were taken
    EXPECT_LT(dense, 50);
  }
}

TEST_P(ClusterCounterPath, ACompactClusterBesideAFarPointIsCountedExactly) {
  // A person-sized cluster and one point 3 m away: the box would be huge, so the far point
  // sends the count cell by cell; both give the brute-force answer.
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0.0, 0.4);
  std::vector<Weighted> pts;
  for (int i = 0; i < 400; ++i) pts.push_back({{u(rng), u(rng), 4 * u(rng)}, 1});
  ClusterCounter c(4096, 1, GetParam());
  c.clear(0.1);
  for (const Weighted& a : pts) c.add(a.p, a.w);
  EXPECT_EQ(c.dense_now(), GetParam() > 0);
  EXPECT_EQ(c.max_window(), brute_max_window(pts, 0.1));
  pts.push_back({{3.0, -3.0, 0.0}, 7});
  c.add(pts.back().p, 7);
  EXPECT_FALSE(c.dense_now());
  EXPECT_EQ(c.max_window(), brute_max_window(pts, 0.1));
}

INSTANTIATE_TEST_SUITE_P(SparseAndDense, ClusterCounterPath, ::testing::Values(0, 65536));

TEST(ClusterCounter, EachChannelMatchesBruteForceOverItsOwnPoints) {
  // Three channels sharing cells (two sensors and their sum, as the monitor counts them):
  // each channel's largest window is the brute force over the points of that channel alone.
  std::mt19937_64 rng(3);
  ClusterCounter c(4096, 3);
  ASSERT_EQ(c.channels(), 3u);
  int dense = 0;
  for (int trial = 0; trial < 30; ++trial) {
    std::uniform_real_distribution<double> u(-0.4, 0.4);
    std::uniform_int_distribution<std::uint32_t> w(0, 6);
    std::vector<Weighted> a, b, sum;
    c.clear(0.1);
    for (int i = 0; i < 20 + trial * 15; ++i) {
      const Eigen::Vector3d p(u(rng), u(rng), u(rng));
      const std::uint32_t wa = w(rng), wb = trial % 3 == 0 ? 0 : w(rng);
      const std::uint32_t ws[3] = {wa, wb, wa + wb};
      c.add(p, ws);
      if (wa > 0) a.push_back({p, wa});
      if (wb > 0) b.push_back({p, wb});
      if (wa + wb > 0) sum.push_back({p, wa + wb});
    }
    std::uint32_t got[3] = {};
    dense += c.dense_now() ? 1 : 0;
    c.max_windows(got);
    EXPECT_EQ(got[0], brute_max_window(a, 0.1)) << "trial " << trial;
    EXPECT_EQ(got[1], brute_max_window(b, 0.1)) << "trial " << trial;
    EXPECT_EQ(got[2], brute_max_window(sum, 0.1)) << "trial " << trial;
    EXPECT_EQ(c.max_window(), got[0]);
  }
  EXPECT_GT(dense, 0);
  EXPECT_LT(dense, 30);
  EXPECT_THROW(ClusterCounter(16, 0), std::invalid_argument);
  EXPECT_THROW(ClusterCounter(16, ClusterCounter::kMaxChannels + 1), std::invalid_argument);
  const std::uint32_t two[2] = {1, 2};
  EXPECT_THROW(c.add({0, 0, 0}, two), std::invalid_argument);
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
