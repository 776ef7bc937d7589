// The scanned static world as the deviation step asks it: is this voxel part of the world, or
// within the tolerance of it? Voxels are kept as 4^3 bit masks in a hash table built once, so
// memory follows the world's surface, not n^3, and a lookup in the cycle allocates nothing.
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
  explicit VoxelSet(std::span<const VoxelIndex> voxels);
  bool contains(VoxelIndex v) const;
  std::size_t size() const { return size_; }
  std::size_t bytes() const { return table_.size() * sizeof(Entry); }
  /// Every voxel of the set, in no particular order.
  std::vector<VoxelIndex> voxels() const;

 private:
  struct Entry {
    std::uint64_t key = kEmpty;  // block coordinates packed 21 bits each
    std::uint64_t mask = 0;      // bit x + 4 (y + 4 z) of the block's 4^3 voxels
  };
  static constexpr std::uint64_t kEmpty = ~0ull;
  static std::uint64_t key_of(VoxelIndex v);
  std::size_t slot_of(std::uint64_t key) const;

  std::vector<Entry> table_;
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
