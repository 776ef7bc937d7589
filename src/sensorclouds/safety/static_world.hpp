// The scanned static world as the deviation step asks it: is this voxel part of the world, or
// within the tolerance of it? Voxels are kept as 4^3 bit masks built once: for a grid of up to
// 512^3 one mask per brick of the grid in a plain array (a lookup is one load, 2 MiB at 256^3),
// for a larger one in a hash table, so memory follows the world's surface, not n^3. A lookup in
// the cycle allocates nothing.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "sensorclouds/core/grid.hpp"

namespace sc::safety {

/// An immutable set of voxels.
class VoxelSet {
 public:
  VoxelSet() = default;
  /// `grid_n`: the voxels per axis of the grid they lie in (0: unknown, always hashed).
  explicit VoxelSet(std::span<const VoxelIndex> voxels, int grid_n = 0);
  bool contains(VoxelIndex v) const {
    if (v.x < 0 || v.y < 0 || v.z < 0) return false;
    if (!bricks_.empty()) {
      if (v.x >= grid_n_ || v.y >= grid_n_ || v.z >= grid_n_) return false;
      const std::size_t b = brick_of(v);
      return (bricks_[b] >> bit_of(v) & 1u) != 0;
    }
    return hashed_contains(v);
  }
  std::size_t size() const { return size_; }
  std::size_t bytes() const {
    return table_.size() * sizeof(Entry) + bricks_.size() * sizeof(std::uint64_t);
  }
  /// True when lookups go to the plain brick array.
  bool dense() const { return !bricks_.empty(); }
  /// Every voxel of the set, in no particular order.
  std::vector<VoxelIndex> voxels() const;

 private:
  struct Entry {
    std::uint64_t key = kEmpty;  // block coordinates packed 21 bits each
    std::uint64_t mask = 0;      // bit x + 4 (y + 4 z) of the block's 4^3 voxels
  };
  static constexpr std::uint64_t kEmpty = ~0ull;
  /// Grids up to this many 4^3 bricks (512^3 voxels, 16 MiB of masks) get the plain array.
  static constexpr std::size_t kMaxDenseBricks = std::size_t{1} << 21;
  static std::uint64_t key_of(VoxelIndex v);
  static unsigned bit_of(VoxelIndex v) {
    return static_cast<unsigned>((v.x & 3) + 4 * ((v.y & 3) + 4 * (v.z & 3)));
  }
  std::size_t brick_of(VoxelIndex v) const {
    const auto nb = static_cast<std::size_t>(bricks_per_axis_);
    return static_cast<std::size_t>(v.x >> 2) +
           nb * (static_cast<std::size_t>(v.y >> 2) + nb * static_cast<std::size_t>(v.z >> 2));
  }
  std::size_t slot_of(std::uint64_t key) const;
  bool hashed_contains(VoxelIndex v) const;

  std::vector<Entry> table_;           // hashed: sparse bricks
  std::vector<std::uint64_t> bricks_;  // dense: every brick of the grid
  int grid_n_ = 0;
  int bricks_per_axis_ = 0;
  std::size_t size_ = 0;
};

class StaticWorld {
 public:
  /// `tolerance_m`: how far from a world voxel (centre to centre) a voxel still counts as the
  /// world; the near set is the world dilated by a ball of that radius.
  StaticWorld(const Grid& grid, std::span<const VoxelIndex> voxels, double tolerance_m);

  const Grid& grid() const { return grid_; }
  double tolerance_m() const { return tolerance_m_; }
  bool occupied(VoxelIndex v) const { return occupied_.contains(v); }
  bool near(VoxelIndex v) const { return near_.contains(v); }
  std::size_t size() const { return occupied_.size(); }
  /// The world's voxels, in no particular order.
  std::vector<VoxelIndex> voxels() const { return occupied_.voxels(); }
  std::size_t near_size() const { return near_.size(); }

 private:
  Grid grid_;
  double tolerance_m_;
  VoxelSet occupied_;
  VoxelSet near_;
};

}  // namespace sc::safety
