#include "sensorclouds/safety/cluster_count.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <stdexcept>

namespace sc::safety {

ClusterCounter::ClusterCounter(std::size_t max_cells, std::size_t channels,
                               std::size_t dense_cells)
    : table_(std::bit_ceil(std::max<std::size_t>(16, 2 * max_cells))),
      used_(max_cells),
      max_cells_(max_cells),
      channels_(channels),
      total_(channels, 0),
      dense_cells_(dense_cells) {
  if (channels == 0 || channels > kMaxChannels)
    throw std::invalid_argument("cluster counter: 1 to 16 channels");
  weights_.assign(table_.size() * channels, 0);
  box_.assign(dense_cells * channels, 0);
}

std::size_t ClusterCounter::slot_of(std::int32_t x, std::int32_t y, std::int32_t z) const {
  std::uint64_t h = static_cast<std::uint32_t>(x) * 0x9E3779B97F4A7C15ull;
  h ^= static_cast<std::uint32_t>(y) * 0xC2B2AE3D27D4EB4Full;
  h ^= static_cast<std::uint32_t>(z) * 0x165667B19E3779F9ull;
  h ^= h >> 29;
  return static_cast<std::size_t>(h) & (table_.size() - 1);
}

void ClusterCounter::clear(double cluster_m) {
  for (std::size_t i = 0; i < used_count_; ++i) {
    const std::size_t s = used_[i];
    table_[s].used = 0;
    std::fill_n(weights_.begin() + static_cast<std::ptrdiff_t>(s * channels_), channels_, 0u);
  }
  used_count_ = 0;
  std::fill(total_.begin(), total_.end(), 0);
  overflow_ = false;
  inv_h_ = 2.0 / cluster_m;
}

void ClusterCounter::add(const Eigen::Vector3d& p, std::uint32_t weight) {
  std::array<std::uint32_t, kMaxChannels> w{};
  w[0] = weight;
  add(p, std::span<const std::uint32_t>(w.data(), channels_));
}

void ClusterCounter::add(const Eigen::Vector3d& p, std::span<const std::uint32_t> weights) {
  if (weights.size() != channels_)
    throw std::invalid_argument("cluster counter: one weight per channel");
  std::uint32_t any = 0;
  for (std::size_t c = 0; c < channels_; ++c) {
    total_[c] += weights[c];
    any |= weights[c];
  }
  if (any == 0) return;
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
    if (c.used == 0) {
      if (used_count_ == max_cells_) {
        overflow_ = true;
        return;
      }
      c = {x, y, z, 1};
      if (used_count_ == 0) {
        lo_ = {x, y, z};
        hi_ = {x, y, z};
      }
      lo_ = {std::min(lo_[0], x), std::min(lo_[1], y), std::min(lo_[2], z)};
      hi_ = {std::max(hi_[0], x), std::max(hi_[1], y), std::max(hi_[2], z)};
      used_[used_count_++] = static_cast<std::uint32_t>(s);
    } else if (c.x != x || c.y != y || c.z != z) {
      continue;
    }
    std::uint32_t* w = weights_.data() + s * channels_;
    for (std::size_t k = 0; k < channels_; ++k) w[k] += weights[k];
    return;
  }
}

std::size_t ClusterCounter::find(std::int32_t x, std::int32_t y, std::int32_t z) const {
  const std::size_t mask = table_.size() - 1;
  for (std::size_t s = slot_of(x, y, z);; s = (s + 1) & mask) {
    const Cell& c = table_[s];
    if (c.used == 0) return npos;
    if (c.x == x && c.y == y && c.z == z) return s;
  }
}

std::uint32_t ClusterCounter::max_window() const {
  std::array<std::uint32_t, kMaxChannels> out{};
  max_windows(std::span<std::uint32_t>(out.data(), channels_));
  return out[0];
}

std::size_t ClusterCounter::box_cells() const {
  std::size_t n = 1;
  for (int a = 0; a < 3; ++a) {
    const auto extent = static_cast<std::size_t>(static_cast<std::int64_t>(hi_[a]) - lo_[a] + 1);
    if (extent > dense_cells_) return dense_cells_ + 1;
    n *= extent;
    if (n > dense_cells_) return dense_cells_ + 1;
  }
  return n;
}

bool ClusterCounter::dense_now() const {
  // The box costs a few operations per cell of it, the neighbour lookups some hundred per cell
  // in use: the box wins unless the cells are scattered through it.
  const std::size_t box = box_cells();
  return used_count_ > 0 && box <= dense_cells_ && box <= 64 * used_count_;
}

void ClusterCounter::max_windows(std::span<std::uint32_t> out) const {
  if (out.size() != channels_)
    throw std::invalid_argument("cluster counter: one result per channel");
  if (overflow_) {
    for (std::size_t c = 0; c < channels_; ++c)
      out[c] = static_cast<std::uint32_t>(std::min<std::uint64_t>(total_[c], UINT32_MAX));
    return;
  }
  std::array<std::uint64_t, kMaxChannels> best{};
  const std::span<std::uint64_t> b(best.data(), channels_);
  if (dense_now()) {
    max_windows_dense(b);
  } else {
    max_windows_sparse(b);
  }
  for (std::size_t c = 0; c < channels_; ++c)
    out[c] = static_cast<std::uint32_t>(std::min<std::uint64_t>(best[c], UINT32_MAX));
}

void ClusterCounter::max_windows_sparse(std::span<std::uint64_t> best) const {
  // Every window that holds a point has that point's cell at one of its 8 corners, and those 8
  // windows lie in the cell's 3 x 3 x 3 neighbourhood: 27 lookups give all 8 sums.
  std::array<std::size_t, 27> near{};
  for (std::size_t i = 0; i < used_count_; ++i) {
    const Cell& c = table_[used_[i]];
    for (int n = 0; n < 27; ++n)
      near[static_cast<std::size_t>(n)] = find(c.x + n % 3 - 1, c.y + n / 3 % 3 - 1, c.z + n / 9 - 1);
    for (int o = 0; o < 8; ++o) {
      // The window whose low corner is the neighbour (ox, oy, oz) in {0, 1}^3 of the 3^3 block.
      const int ox = o & 1, oy = (o >> 1) & 1, oz = (o >> 2) & 1;
      std::array<std::uint64_t, kMaxChannels> sum{};
      for (int d = 0; d < 8; ++d) {
        const int n = (ox + (d & 1)) + 3 * (oy + ((d >> 1) & 1)) + 9 * (oz + ((d >> 2) & 1));
        const std::size_t s = near[static_cast<std::size_t>(n)];
        if (s == npos) continue;
        const std::uint32_t* w = weights_.data() + s * channels_;
        for (std::size_t k = 0; k < channels_; ++k) sum[k] += w[k];
      }
      for (std::size_t k = 0; k < channels_; ++k) best[k] = std::max(best[k], sum[k]);
    }
  }
}

void ClusterCounter::max_windows_dense(std::span<std::uint64_t> best) const {
  // Weights are never negative, so a window reaching past the box is outdone by the one
  // shifted inside it: windows with their low corner in the box are all that need summing, and
  // a neighbour past the box's high side counts 0.
  const auto ext = [&](int a) { return static_cast<std::size_t>(hi_[a] - lo_[a] + 1); };
  const std::size_t nx = ext(0), ny = ext(1), nz = ext(2), n = nx * ny * nz;
  for (std::size_t k = 0; k < channels_; ++k) {
    std::uint64_t* box = box_.data() + k * dense_cells_;
    std::fill_n(box, n, 0);
    for (std::size_t i = 0; i < used_count_; ++i) {
      const Cell& c = table_[used_[i]];
      const auto at = static_cast<std::size_t>(c.x - lo_[0]) +
                      nx * (static_cast<std::size_t>(c.y - lo_[1]) +
                            ny * static_cast<std::size_t>(c.z - lo_[2]));
      box[at] = weights_[used_[i] * channels_ + k];
    }
    // In place, ascending: box[i] + box[i + step] before box[i + step] itself changes.
    const std::size_t rows = ny * nz, plane = nx * ny;
    for (std::size_t r = 0; r < rows; ++r) {
      std::uint64_t* row = box + r * nx;
      for (std::size_t x = 0; x + 1 < nx; ++x) row[x] += row[x + 1];
    }
    for (std::size_t z = 0; z < nz; ++z) {
      std::uint64_t* p = box + z * plane;
      for (std::size_t i = 0; i + nx < plane; ++i) p[i] += p[i + nx];
    }
    for (std::size_t i = 0; i + plane < n; ++i) box[i] += box[i + plane];
    best[k] = *std::max_element(box, box + n);
  }
}

}  // namespace sc::safety
