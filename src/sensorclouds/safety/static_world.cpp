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

VoxelSet::VoxelSet(std::span<const VoxelIndex> voxels, int grid_n) {
  const std::size_t nb = grid_n > 0 ? (static_cast<std::size_t>(grid_n) + 3) / 4 : 0;
  if (nb > 0 && nb * nb * nb <= kMaxDenseBricks) {
    grid_n_ = grid_n;
    bricks_per_axis_ = static_cast<int>(nb);
    bricks_.assign(nb * nb * nb, 0);
    for (const VoxelIndex& v : voxels) {
      if (v.x < 0 || v.y < 0 || v.z < 0 || v.x >= grid_n || v.y >= grid_n || v.z >= grid_n)
        throw std::invalid_argument("voxel set: a voxel lies outside the grid");
      std::uint64_t& m = bricks_[brick_of(v)];
      const std::uint64_t bit = std::uint64_t{1} << bit_of(v);
      size_ += (m & bit) == 0;
      m |= bit;
    }
    return;
  }
  std::unordered_set<std::uint64_t> blocks;
  for (const VoxelIndex& v : voxels) blocks.insert(key_of(v));
  table_.resize(std::bit_ceil(std::max<std::size_t>(16, 2 * blocks.size())));
  for (const VoxelIndex& v : voxels) {
    const std::uint64_t key = key_of(v);
    const std::uint64_t bit = std::uint64_t{1} << bit_of(v);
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

bool VoxelSet::hashed_contains(VoxelIndex v) const {
  if (table_.empty()) return false;
  const std::uint64_t key = key_of(v);
  const std::uint64_t bit = std::uint64_t{1} << bit_of(v);
  for (std::size_t s = slot_of(key);; s = (s + 1) & (table_.size() - 1)) {
    const Entry& e = table_[s];
    if (e.key == kEmpty) return false;
    if (e.key == key) return (e.mask & bit) != 0;
  }
}

std::vector<VoxelIndex> VoxelSet::voxels() const {
  std::vector<VoxelIndex> out;
  out.reserve(size_);
  const auto unpack = [&](std::int32_t bx, std::int32_t by, std::int32_t bz, std::uint64_t mask) {
    for (int i = 0; i < 64; ++i) {
      if (mask >> i & 1) out.push_back({bx + (i & 3), by + ((i >> 2) & 3), bz + (i >> 4)});
    }
  };
  const auto nb = static_cast<std::size_t>(bricks_per_axis_);
  for (std::size_t b = 0; b < bricks_.size(); ++b) {
    if (bricks_[b] == 0) continue;
    unpack(static_cast<std::int32_t>(b % nb) << 2, static_cast<std::int32_t>(b / nb % nb) << 2,
           static_cast<std::int32_t>(b / (nb * nb)) << 2, bricks_[b]);
  }
  for (const Entry& e : table_) {
    if (e.key == kEmpty) continue;
    unpack(static_cast<std::int32_t>(e.key & 0x1FFFFF) << 2,
           static_cast<std::int32_t>((e.key >> 21) & 0x1FFFFF) << 2,
           static_cast<std::int32_t>((e.key >> 42) & 0x1FFFFF) << 2, e.mask);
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
    : grid_(grid), tolerance_m_(tolerance_m) {
  if (!(tolerance_m >= 0.0) || !std::isfinite(tolerance_m))
    throw std::invalid_argument("static world: the tolerance must be finite and >= 0");
  for (const VoxelIndex& v : voxels) {
    if (v.x < 0 || v.y < 0 || v.z < 0 || v.x >= grid.n() || v.y >= grid.n() || v.z >= grid.n())
      throw std::invalid_argument("static world: a voxel lies outside the grid");
  }
  occupied_ = VoxelSet(voxels, grid.n());
  const std::vector<VoxelIndex> near = dilate(grid, voxels, tolerance_m);
  near_ = VoxelSet(near, grid.n());
}

}  // namespace sc::safety
