// walk_rays (eight rays at a time) against the same walk one ray at a time, and both against a
// brute-force segment/box test, on frames of many rays from one sensor.
#include "sensorclouds/core/ray_lanes.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#include "fixtures/segment_box.hpp"

namespace {

struct Frame {
  int n = 0;
  Eigen::Vector3d sensor;
  std::vector<Eigen::Vector3d> points;  // voxel units
};

Frame random_frame(int n, std::size_t rays, double spread, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> inside(0.3, n - 0.3), around(-spread, n + spread);
  Frame f;
  f.n = n;
  f.sensor = {inside(rng), inside(rng), inside(rng)};
  for (std::size_t i = 0; i < rays; ++i)
    f.points.emplace_back(around(rng), around(rng), around(rng));
  return f;
}

// Walks every ray of the frame (measured point -> sensor, as OccupancyRays does) into a bit set.
std::vector<std::uint64_t> walk(const Frame& f, bool lanes) {
  const auto nb = static_cast<std::size_t>((f.n + 3) / 4);
  std::vector<std::uint64_t> bits(nb * nb * nb, 0);
  auto scratch = std::make_unique<sc::RayLanesScratch>();
  std::size_t next = 0;
  auto fill = [&](sc::RayBatch& batch) {
    for (; next < f.points.size() && !batch.full(); ++next) {
      const Eigen::Vector3d& p = f.points[next];
      const std::int32_t key[3] = {sc::voxel_key(p.x()), sc::voxel_key(p.y()),
                                   sc::voxel_key(p.z())};
      const bool inside =
          key[0] >= 0 && key[1] >= 0 && key[2] >= 0 && key[0] < f.n && key[1] < f.n && key[2] < f.n;
      sc::RaySetup r;
      if (sc::setup_ray(p, f.sensor, key, inside, f.n, r)) batch.add(r, f.n);
    }
    return batch.count;
  };
  if (lanes) {
    sc::walk_rays(*scratch, bits.data(), f.n, fill);
  } else {
    sc::walk_rays_scalar(*scratch, bits.data(), f.n, fill);
  }
  return bits;
}

bool marked(const std::vector<std::uint64_t>& bits, int n, int x, int y, int z) {
  const int nb = (n + 3) / 4;
  const std::size_t word = (static_cast<std::size_t>(z / 4) * nb + y / 4) * nb + x / 4;
  return (bits[word] >> ((x % 4) | (y % 4) << 2 | (z % 4) << 4) & 1u) != 0;
}

std::size_t count(const std::vector<std::uint64_t>& bits) {
  std::size_t c = 0;
  for (const std::uint64_t w : bits) c += static_cast<std::size_t>(std::popcount(w));
  return c;
}

TEST(RayLanes, EightAtATimeMarkTheVoxelsOneAtATimeDoes) {
  // Without AVX-512 the lane walk is the scalar walk: comparing it with itself proves nothing,
  // so the test says so instead (the native builds of scripts/test.sh run it).
  if (!sc::walk_rays_uses_lanes())
    GTEST_SKIP() << "this build has no AVX-512 ray lanes: nothing to compare the scalar walk with";
  RecordProperty("compared", "eight rays at a time (AVX-512) against one ray at a time");
  // Many batches, a log drained many times, rays that start or end outside the grid, and
  // grids whose size is not a multiple of the block edge.
  for (const int n : {64, 61}) {
    const Frame f = random_frame(n, 5000, 20.0, static_cast<std::uint64_t>(n));
    const auto lanes = walk(f, true), one = walk(f, false);
    EXPECT_EQ(lanes, one) << "n = " << n;
    EXPECT_GT(count(one), 20000u) << "n = " << n;
  }
  // Rays through voxel corners and edges from a voxel's centre: borders of two or three axes at
  // the same parameter, where the order of the comparisons decides the voxel.
  Frame ties;
  ties.n = 40;
  ties.sensor = {20.5, 20.5, 20.5};
  for (int a = -1; a <= 1; ++a)
    for (int b = -2; b <= 2; ++b)
      for (int c = -2; c <= 2; ++c)
        for (int k = 3; k <= 18; k += 5)
          ties.points.push_back(ties.sensor + k * Eigen::Vector3d(a, b, c));
  const auto lanes = walk(ties, true), one = walk(ties, false);
  EXPECT_EQ(lanes, one);
  EXPECT_GT(count(one), 1000u);
}

TEST(RayLanes, MarkExactlyTheVoxelsTheSegmentsCrossBeforeTheirEnd) {
  const int n = 24;
  const Frame f = random_frame(n, 300, 6.0, 11);
  const auto bits = walk(f, true);
  std::size_t checked = 0;
  for (int x = 0; x < n; ++x)
    for (int y = 0; y < n; ++y)
      for (int z = 0; z < n; ++z) {
        // Crossed by a ray that does not end in it (a ray's end voxel holds its hit).
        bool sure = false, unsure = false;
        for (const Eigen::Vector3d& p : f.points) {
          if (std::floor(p.x()) == x && std::floor(p.y()) == y && std::floor(p.z()) == z) continue;
          const int c = sc::test::segment_box(p, f.sensor, x, y, z, 1e-7);
          sure |= c == 1;
          unsure |= c < 0;
        }
        if (!sure && unsure) continue;
        ++checked;
        EXPECT_EQ(marked(bits, n, x, y, z), sure) << x << "," << y << "," << z;
      }
  EXPECT_GT(checked, static_cast<std::size_t>(n * n * n) * 9 / 10);
  EXPECT_GT(count(bits), 2000u);
}

}  // namespace
