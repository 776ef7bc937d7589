#include "sensorclouds/safety/static_world.hpp"

#include <bit>
#include <cmath>
#include <stdexcept>
#include <unordered_set>

namespace sc::safety {

std::uint64_t VoxelSet::key_of(VoxelIndex v) {
  const auto b = [](std::int32_t c) { return static_cast<std::uint64_t>(c >> 2) & 0x1FFFFF; };
  return b(v.x) | b(v.y) << 21 | b(v.z) << 42;
}

std::size_t VoxelSet::slot_of(std::uint64_t key) const {
  std::uint64_t h = key * 0x9E3779B97F4A7C15ull;
  h ^= h >> 31;
  return static_cast<std::size_t>(h) & (table_.size() - 1);
}

VoxelSet::VoxelSet(std::span<const VoxelIndex> voxels) {
  std::unordered_set<std::uint64_t> blocks;
  for (const VoxelIndex& v : voxels) blocks.insert(key_of(v));
  table_.resize(std::bit_ceil(std::max<std::size_t>(16, 2 * blocks.size())));
  for (const VoxelIndex& v : voxels) {
    const std::uint64_t key = key_of(v);
    const std::uint64_t bit = 1ull << ((v.x & 3) + 4 * ((v.y & 3) + 4 * (v.z & 3)));
    for (std::size_t s = slot_of(key);; s = (s + 1) & (table_.size() - 1)) {
      Entry& e = table_[s];
      if (e.key == kEmpty) e.key = key;
      if (e.key != key) continue;
      size_ += (e.mask & bit) == 0;
      e.mask |= bit;
      break;
    }
  }
}

bool VoxelSet::contains(VoxelIndex v) const {
  if (table_.empty() || v.x < 0 || v.y < 0 || v.z < 0) return false;
  const std::uint64_t key = key_of(v);
  const std::uint64_t bit = 1ull << ((v.x & 3) + 4 * ((v.y & 3) + 4 * (v.z & 3)));
  for (std::size_t s = slot_of(key);; s = (s + 1) & (table_.size() - 1)) {
    const Entry& e = table_[s];
    if (e.key == kEmpty) return false;
    if (e.key == key) return (e.mask & bit) != 0;
  }
}

std::vector<VoxelIndex> VoxelSet::voxels() const {
  std::vector<VoxelIndex> out;
  out.reserve(size_);
  for (const Entry& e : table_) {
    if (e.key == kEmpty) continue;
    const auto bx = static_cast<std::int32_t>(e.key & 0x1FFFFF) << 2;
    const auto by = static_cast<std::int32_t>((e.key >> 21) & 0x1FFFFF) << 2;
    const auto bz = static_cast<std::int32_t>((e.key >> 42) & 0x1FFFFF) << 2;
    for (int i = 0; i < 64; ++i) {
      if (e.mask >> i & 1) out.push_back({bx + (i & 3), by + ((i >> 2) & 3), bz + (i >> 4)});
    }
  }
  return out;
}

namespace {

std::vector<VoxelIndex> dilate(const Grid& grid, std::span<const VoxelIndex> voxels,
                               double tolerance_m) {
  const double r = tolerance_m / grid.resolution_m();
  const int reach = static_cast<int>(std::floor(r + 1e-9));
  std::vector<VoxelIndex> ball;
  for (int dz = -reach; dz <= reach; ++dz)
    for (int dy = -reach; dy <= reach; ++dy)
      for (int dx = -reach; dx <= reach; ++dx)
        if (dx * dx + dy * dy + dz * dz <= r * r + 1e-9) ball.push_back({dx, dy, dz});
  std::vector<VoxelIndex> out;
  out.reserve(voxels.size() * ball.size());
  for (const VoxelIndex& v : voxels) {
    for (const VoxelIndex& o : ball) {
      const VoxelIndex w{v.x + o.x, v.y + o.y, v.z + o.z};
      if (w.x < 0 || w.y < 0 || w.z < 0 || w.x >= grid.n() || w.y >= grid.n() || w.z >= grid.n())
        continue;
      out.push_back(w);
    }
  }
  return out;
}

}  // namespace

StaticWorld::StaticWorld(const Grid& grid, std::span<const VoxelIndex> voxels, double tolerance_m)
    : grid_(grid), tolerance_m_(tolerance_m), occupied_(voxels) {
  if (!(tolerance_m >= 0.0) || !std::isfinite(tolerance_m))
    throw std::invalid_argument("static world: the tolerance must be finite and >= 0");
  for (const VoxelIndex& v : voxels) {
    if (v.x < 0 || v.y < 0 || v.z < 0 || v.x >= grid.n() || v.y >= grid.n() || v.z >= grid.n())
      throw std::invalid_argument("static world: a voxel lies outside the grid");
  }
  const std::vector<VoxelIndex> near = dilate(grid, voxels, tolerance_m);
  near_ = VoxelSet(near);
}

}  // namespace sc::safety
