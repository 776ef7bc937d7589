// PCL's voxel filters behind a plain interface: this header names no PCL or Eigen type, so the
// PCL-facing code compiles in its own target with PCL's flags (see the Eigen alignment trap).
#pragma once

#include <cstddef>
#include <memory>
#include <span>
#include <vector>

namespace sc::bench {

class PclVoxelGrid {
 public:
  enum class Kind { voxel_grid, approximate_voxel_grid };
  PclVoxelGrid(std::span<const float> x, std::span<const float> y, std::span<const float> z,
               float leaf_m, Kind kind);
  ~PclVoxelGrid();
  /// Runs the filter once; returns the number of output points (voxels).
  std::size_t run();
  /// The output of the last run, as xyz triples.
  std::vector<float> output_xyz() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sc::bench
