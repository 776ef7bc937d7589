// A voxel filter over a whole cloud: one point per occupied voxel, the mean of its points (as
// PCL's VoxelGrid), built from the core's modules.
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "sensorclouds/core/grid.hpp"

namespace sc::tools {

struct VoxelizeResult {
  std::vector<float> x, y, z;  // one mean per occupied voxel, in the order first touched
  std::vector<VoxelIndex> voxels;
  std::uint64_t points = 0;
  std::uint64_t non_finite = 0;
  std::uint64_t out_of_grid = 0;
};

/// Voxelizes points given in the grid's (world) frame.
VoxelizeResult voxelize(std::span<const float> x, std::span<const float> y,
                        std::span<const float> z, const GridConfig& grid);

}  // namespace sc::tools
