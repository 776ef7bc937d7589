// "Enough points close together": the largest number of weighted points in one cube of edge
// cluster_m, over the cubes of a lattice of pitch cluster_m / 2.
//
// Points are binned into cells of edge h = cluster_m / 2; a window is 2 x 2 x 2 cells (a cube
// of edge cluster_m). Any set of points that fits in a cube of edge h lies inside one window
// (each of its intervals of length h spans at most two cells), so such a cluster is always
// counted whole; and a window never holds points farther apart than a cube of edge cluster_m.
//
// A counter has one or more channels (one per sensor and one for their sum, say) that share
// the cells: a point adds a weight to each, and one pass over the cells gives every channel's
// largest window. Compact cells (a person) are summed in a dense box around them, pairs along
// x, then y, then z; scattered ones by looking up each cell's 26 neighbours. Both are exact.
// The tables are sized once; adding and counting allocate nothing.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace sc::safety {

class ClusterCounter {
 public:
  static constexpr std::size_t kMaxChannels = 16;

  /// Room for `max_cells` distinct cells per evaluation (more are counted as overflow()), and
  /// a dense box of up to `dense_cells` cells (0: never dense).
  explicit ClusterCounter(std::size_t max_cells = 16384, std::size_t channels = 1,
                          std::size_t dense_cells = 65536);

  void clear(double cluster_m);
  /// Adds a point of that weight to channel 0.
  void add(const Eigen::Vector3d& p_m, std::uint32_t weight);
  /// Adds a point with one weight per channel (weights.size() == channels()).
  void add(const Eigen::Vector3d& p_m, std::span<const std::uint32_t> weights);
  /// Channel 0's largest window sum; with an overflow, the sum of every weight added (an upper
  /// bound, so that doubt does not hide a cluster).
  std::uint32_t max_window() const;
  /// Every channel's largest window sum (out.size() == channels()), as max_window() does it.
  void max_windows(std::span<std::uint32_t> out) const;
  std::uint64_t total(std::size_t channel = 0) const { return total_[channel]; }
  bool overflow() const { return overflow_; }
  std::size_t channels() const { return channels_; }
  /// Distinct cells holding a point since clear().
  std::size_t cells() const { return used_count_; }
  /// Whether max_windows() sums in the dense box this time (else cell by cell).
  bool dense_now() const;

 private:
  struct Cell {
    std::int32_t x = 0, y = 0, z = 0;
    std::uint32_t used = 0;  // 0: empty slot
  };
  std::size_t slot_of(std::int32_t x, std::int32_t y, std::int32_t z) const;
  /// The slot of that cell, or npos when no point lies in it.
  std::size_t find(std::int32_t x, std::int32_t y, std::int32_t z) const;
  static constexpr std::size_t npos = ~std::size_t{0};
  void max_windows_sparse(std::span<std::uint64_t> best) const;
  void max_windows_dense(std::span<std::uint64_t> best) const;
  std::size_t box_cells() const;

  std::vector<Cell> table_;
  std::vector<std::uint32_t> weights_;  // [slot * channels + channel]
  std::vector<std::uint32_t> used_;     // slots in use, to clear and scan in O(cells)
  std::size_t used_count_ = 0;
  std::size_t max_cells_;
  std::size_t channels_;
  double inv_h_ = 20.0;
  std::vector<std::uint64_t> total_;
  bool overflow_ = false;
  std::array<std::int32_t, 3> lo_{}, hi_{};       // the cells' bounding box
  mutable std::vector<std::uint64_t> box_;         // [channel][cell of the box], dense_cells each
  std::size_t dense_cells_;
};

}  // namespace sc::safety
