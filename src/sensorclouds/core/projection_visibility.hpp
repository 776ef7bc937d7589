// The visibility test of a voxel-driven inserter (projection_node.hpp): which voxels of a range
// the camera sees, listed in a loop that vectorises where the CPU has AVX-512.
#pragma once

#include <cstddef>
#include <cstdint>

namespace sc {

/// A voxel's pixel when it lands outside the image (or behind the camera).
inline constexpr std::uint32_t kNoPixel = 0xffffffffu;

/// Lists in `shown`, in increasing order, the ids in [begin, end) whose pixel is in the image
/// and whose depth z[id] is not behind the nearest depth at that pixel by more than `margin`
/// (a NaN depth is not behind); returns how many it listed, and adds to `outside` the ids whose
/// pixel is kNoPixel. `shown` holds end - begin entries.
std::size_t list_visible(const std::uint32_t* pixel, const float* z, const float* nearest,
                         float margin, std::size_t begin, std::size_t end, std::uint32_t* shown,
                         std::size_t& outside);

}  // namespace sc
