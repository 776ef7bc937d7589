// Ray traversal for OccupancyRays on small grids: the voxels each ray crosses, as bits of the
// grid-wide bit set (one 64-bit word per 4^3 block, bit = the voxel's index in its block).
//
// The traversal is Amanatides & Woo's (OctoMap's computeRayKeys): per step, the axis whose next
// border is nearest. Which axis that is follows no pattern a branch predictor can learn, so
// walk_rays() steps eight rays at once, one per 64-bit lane of an AVX-512 register, with the
// same double-precision comparisons (the same voxels, bit for bit, as the scalar walk). A lane
// whose ray ends takes the next ray of the batch. Each lane gathers the bits of the block it is
// in, and logs them when it leaves the block; the log is ORed into the bit set in memory order
// of the log, four runs interleaved (neighbouring rays often share a block).
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

namespace sc {

/// One ray, ready to walk: voxel units, from the measured point towards the sensor.
struct RaySetup {
  std::int32_t k[3];    // the voxel it starts in
  std::int32_t s[3];    // step per axis: -1, 0 or 1
  double t[3];          // ray parameter of the next border per axis (max() when parallel)
  double d[3];          // parameter between two borders per axis
  std::int64_t budget;  // steps at most (|goal - start| per axis, summed)
  bool skip_first;      // the start voxel holds the point (a hit): not crossed
};

/// The voxel coordinate of v (voxel units): floor, clamped first so that far points cannot
/// overflow the conversion.
inline std::int32_t voxel_key(double v) {
  return static_cast<std::int32_t>(std::floor(std::clamp(v, -1e9, 1e9)));
}

/// Sets up the walk from a (the measured point) to b (the sensor), clipped to the grid's box
/// [0, n]^3; a_key is a's voxel. False when the segment misses the grid or has no length.
inline bool setup_ray(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const std::int32_t* a_key,
                      bool skip_first, int n, RaySetup& r) {
  const Eigen::Vector3d d = b - a;
  double t0 = 0.0, t1 = 1.0;
  for (int i = 0; i < 3; ++i) {
    if (d[i] == 0.0) {
      if (a[i] < 0.0 || a[i] > n) return false;
      continue;
    }
    double ta = (0.0 - a[i]) / d[i], tb = (n - a[i]) / d[i];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (t0 > t1) return false;
  const double length = d.norm();
  if (length == 0.0) return false;
  const auto clamp_key = [&](double v) { return std::clamp(voxel_key(v), 0, n - 1); };
  if (t0 == 0.0) {
    for (int i = 0; i < 3; ++i) r.k[i] = a_key[i];
  } else {
    const Eigen::Vector3d s = a + t0 * d;  // where the segment enters the grid
    for (int i = 0; i < 3; ++i) r.k[i] = clamp_key(s[i]);
    skip_first = false;
  }
  const Eigen::Vector3d g = a + t1 * d;  // the sensor, or where the segment leaves the grid
  constexpr double kInf = std::numeric_limits<double>::max();
  r.budget = 0;
  for (int i = 0; i < 3; ++i) {
    const double dir = d[i] / length;
    r.s[i] = dir > 0.0 ? 1 : (dir < 0.0 ? -1 : 0);
    if (r.s[i] != 0) {
      const double border = r.k[i] + 0.5 + 0.5 * r.s[i];
      r.t[i] = (border - a[i]) / dir;
      r.d[i] = 1.0 / std::abs(dir);
    } else {
      r.t[i] = kInf;
      r.d[i] = kInf;
    }
    // At most |goal - start| steps per axis, whatever the rounding.
    r.budget += std::abs(std::int64_t{clamp_key(g[i])} - r.k[i]);
  }
  r.skip_first = skip_first;
  return true;
}

/// The grid-wide bit set's layout: one 64-bit word per 4^3 block (BlockStore's blocks), words in
/// block order x, then y, then z over nb blocks per axis; the bit is the voxel's index in its
/// block.
inline constexpr int kRayBitsEdge = 2;  // log2 of the block edge
inline std::int64_t ray_bits_word(std::int64_t x, std::int64_t y, std::int64_t z, std::int64_t nb) {
  return ((z >> kRayBitsEdge) * nb + (y >> kRayBitsEdge)) * nb + (x >> kRayBitsEdge);
}
inline std::uint64_t ray_bits_bit(std::int64_t x, std::int64_t y, std::int64_t z) {
  constexpr std::int64_t m = (1 << kRayBitsEdge) - 1;
  return std::uint64_t{1} << ((x & m) | (y & m) << kRayBitsEdge | (z & m) << (2 * kRayBitsEdge));
}
/// Whether voxel (x, y, z) lies outside a grid of n voxels per axis.
inline bool outside_grid(std::int64_t x, std::int64_t y, std::int64_t z, int n) {
  const auto u = static_cast<std::uint64_t>(n);
  return static_cast<std::uint64_t>(x) >= u || static_cast<std::uint64_t>(y) >= u ||
         static_cast<std::uint64_t>(z) >= u;
}

/// One step of the walk, to the neighbouring voxel across the nearest border: x where its
/// border is nearer than both others, else y where nearer than z, else z. t: each axis's next
/// border, d: the parameter between two borders, s: the step per axis.
template <class K, class S>
[[gnu::always_inline]] inline void step_ray(K& x, K& y, K& z, double& tx, double& ty, double& tz,
                                            S sx, S sy, S sz, double dx, double dy, double dz) {
  if (tx < ty) {
    if (tx < tz) {
      x += sx;
      tx += dx;
    } else {
      z += sz;
      tz += dz;
    }
  } else if (ty < tz) {
    y += sy;
    ty += dy;
  } else {
    z += sz;
    tz += dz;
  }
}

/// Rays for walk_rays(), as columns (one lane's worth of padding at the end).
struct RayBatch {
  static constexpr std::size_t kRays = 512;
  static constexpr std::size_t kPad = 8;
  alignas(64) double t[3][kRays + kPad];
  alignas(64) double d[3][kRays + kPad];
  alignas(64) std::int64_t k[3][kRays + kPad];
  alignas(64) std::int64_t s[3][kRays + kPad];
  alignas(64) std::int64_t visits[kRays + kPad];  // voxels to mark, from k on
  std::size_t count = 0;

  bool full() const { return count == kRays; }
  /// Appends a ray (a start voxel holding the point is stepped over first); rays that cross no
  /// voxel of the grid are left out.
  void add(const RaySetup& r, int n);
};

/// (word, bits) pairs a lane logged on leaving a block.
struct RayLog {
  static constexpr std::size_t kEntries = 4096;
  alignas(64) std::int64_t word[kEntries + 16];
  alignas(64) std::uint64_t bits[kEntries + 16];
  std::size_t count = 0;
};

/// What one thread's walk_rays() works in, allocated with the pipeline.
struct RayLanesScratch {
  RayBatch batch;
  RayLog log;
};

/// Fills `batch` (count == 0 on entry) with the next rays; returns how many (0: none left).
using FillRays = std::size_t (*)(void* context, RayBatch& batch);

template <class F>
std::size_t call_fill(void* context, RayBatch& batch) {
  return (*static_cast<F*>(context))(batch);
}

/// Marks, in `bits` (the grid-wide bit set of a grid of n <= 2^15 voxels per axis), every voxel
/// each ray crosses, batch after batch until fill returns 0. Eight rays at a time where the CPU
/// has AVX-512, else walk_rays_scalar().
void walk_rays(RayLanesScratch& scratch, std::uint64_t* bits, int n, FillRays fill, void* context);
/// The same, one ray after another.
void walk_rays_scalar(RayLanesScratch& scratch, std::uint64_t* bits, int n, FillRays fill,
                      void* context);
/// Whether walk_rays() runs eight rays at a time.
bool walk_rays_uses_lanes();

/// walk_rays() and walk_rays_scalar() with a callable `std::size_t fill(RayBatch&)`.
template <class F>
void walk_rays(RayLanesScratch& scratch, std::uint64_t* bits, int n, F& fill) {
  walk_rays(scratch, bits, n, &call_fill<F>, &fill);
}
template <class F>
void walk_rays_scalar(RayLanesScratch& scratch, std::uint64_t* bits, int n, F& fill) {
  walk_rays_scalar(scratch, bits, n, &call_fill<F>, &fill);
}

}  // namespace sc
