// "Enough points close together": the largest number of weighted points in one cube of edge
// cluster_m, over the cubes of a lattice of pitch cluster_m / 2.
//
// Points are binned into cells of edge h = cluster_m / 2; a window is 2 x 2 x 2 cells (a cube
// of edge cluster_m). Any set of points that fits in a cube of edge h lies inside one window
// (each of its intervals of length h spans at most two cells), so such a cluster is always
// counted whole; and a window never holds points farther apart than a cube of edge cluster_m.
// The table is sized once; adding allocates nothing.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace sc::safety {

class ClusterCounter {
 public:
  /// Room for `max_cells` distinct cells per evaluation (more are counted as overflow()).
  explicit ClusterCounter(std::size_t max_cells = 16384);

  void clear(double cluster_m);
  void add(const Eigen::Vector3d& p_m, std::uint32_t weight);
  /// The largest window sum; with an overflow, the sum of every weight added (an upper bound,
  /// so that doubt does not hide a cluster).
  std::uint32_t max_window() const;
  std::uint64_t total() const { return total_; }
  bool overflow() const { return overflow_; }

 private:
  struct Cell {
    std::int32_t x = 0, y = 0, z = 0;
    std::uint32_t weight = 0;  // 0: empty slot
  };
  std::size_t slot_of(std::int32_t x, std::int32_t y, std::int32_t z) const;
  std::uint32_t weight_at(std::int32_t x, std::int32_t y, std::int32_t z) const;

  std::vector<Cell> table_;
  std::vector<std::uint32_t> used_;  // slots in use, to clear and scan in O(cells)
  std::size_t used_count_ = 0;
  std::size_t max_cells_;
  double inv_h_ = 20.0;
  std::uint64_t total_ = 0;
  bool overflow_ = false;
};

}  // namespace sc::safety
