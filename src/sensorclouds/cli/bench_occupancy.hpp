// Agreement of two occupancy maps on the voxels both classify.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace sc::cli {

/// A voxel by its world key (voxel (x, y, z) spans [x r, (x + 1) r) on each axis) and its class.
struct ClassifiedVoxel {
  std::int32_t x = 0, y = 0, z = 0;
  bool occupied = false;
  friend bool operator==(const ClassifiedVoxel&, const ClassifiedVoxel&) = default;
};

struct OccupancyAgreement {
  std::size_t both = 0;           // voxels classified by both maps
  std::size_t agree = 0;          // of those, same class
  std::size_t occupied_both = 0;  // occupied in both
  std::size_t free_both = 0;      // free in both
  std::size_t only_ours = 0;      // classified by ours only
  std::size_t only_theirs = 0;    // classified by theirs only
  /// agree / both in percent (100 when both is 0).
  double percent() const {
    return both == 0 ? 100.0 : 100.0 * static_cast<double>(agree) / static_cast<double>(both);
  }
};

/// Compares two classifications; each lists a voxel at most once (a repeated key counts once,
/// its first entry wins).
OccupancyAgreement compare_occupancy(std::vector<ClassifiedVoxel> ours,
                                     std::vector<ClassifiedVoxel> theirs);

}  // namespace sc::cli
