#include "sensorclouds/safety/cluster_count.hpp"

#include <algorithm>
#include <bit>
#include <cmath>

namespace sc::safety {

ClusterCounter::ClusterCounter(std::size_t max_cells)
    : table_(std::bit_ceil(std::max<std::size_t>(16, 2 * max_cells))),
      used_(max_cells),
      max_cells_(max_cells) {}

std::size_t ClusterCounter::slot_of(std::int32_t x, std::int32_t y, std::int32_t z) const {
  std::uint64_t h = static_cast<std::uint32_t>(x) * 0x9E3779B97F4A7C15ull;
  h ^= static_cast<std::uint32_t>(y) * 0xC2B2AE3D27D4EB4Full;
  h ^= static_cast<std::uint32_t>(z) * 0x165667B19E3779F9ull;
  h ^= h >> 29;
  return static_cast<std::size_t>(h) & (table_.size() - 1);
}

void ClusterCounter::clear(double cluster_m) {
  for (std::size_t i = 0; i < used_count_; ++i) table_[used_[i]].weight = 0;
  used_count_ = 0;
  total_ = 0;
  overflow_ = false;
  inv_h_ = 2.0 / cluster_m;
}

void ClusterCounter::add(const Eigen::Vector3d& p, std::uint32_t weight) {
  if (weight == 0) return;
  total_ += weight;
  if (!p.allFinite()) {
    overflow_ = true;  // cannot be placed: counted as everywhere
    return;
  }
  const auto cell = [&](double v) {
    return static_cast<std::int32_t>(std::clamp(std::floor(v * inv_h_), -1e9, 1e9));
  };
  const std::int32_t x = cell(p.x()), y = cell(p.y()), z = cell(p.z());
  const std::size_t mask = table_.size() - 1;
  for (std::size_t s = slot_of(x, y, z);; s = (s + 1) & mask) {
    Cell& c = table_[s];
    if (c.weight == 0) {
      if (used_count_ == max_cells_) {
        overflow_ = true;
        return;
      }
      c = {x, y, z, weight};
      used_[used_count_++] = static_cast<std::uint32_t>(s);
      return;
    }
    if (c.x == x && c.y == y && c.z == z) {
      c.weight += weight;
      return;
    }
  }
}

std::uint32_t ClusterCounter::weight_at(std::int32_t x, std::int32_t y, std::int32_t z) const {
  const std::size_t mask = table_.size() - 1;
  for (std::size_t s = slot_of(x, y, z);; s = (s + 1) & mask) {
    const Cell& c = table_[s];
    if (c.weight == 0) return 0;
    if (c.x == x && c.y == y && c.z == z) return c.weight;
  }
}

std::uint32_t ClusterCounter::max_window() const {
  if (overflow_) return static_cast<std::uint32_t>(std::min<std::uint64_t>(total_, UINT32_MAX));
  std::uint64_t best = 0;
  // Every window that holds a point has that point's cell at one of its 8 corners.
  for (std::size_t i = 0; i < used_count_; ++i) {
    const Cell& c = table_[used_[i]];
    for (int o = 0; o < 8; ++o) {
      const std::int32_t x0 = c.x - (o & 1), y0 = c.y - ((o >> 1) & 1), z0 = c.z - ((o >> 2) & 1);
      std::uint64_t sum = 0;
      for (int d = 0; d < 8; ++d)
        sum += weight_at(x0 + (d & 1), y0 + ((d >> 1) & 1), z0 + ((d >> 2) & 1));
      best = std::max(best, sum);
    }
  }
  return static_cast<std::uint32_t>(std::min<std::uint64_t>(best, UINT32_MAX));
}

}  // namespace sc::safety
