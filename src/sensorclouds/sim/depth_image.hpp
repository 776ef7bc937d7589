#pragma once
// Pinhole intrinsics and the depth image a depth camera produces.

#include <cmath>
#include <cstddef>
#include <vector>

#include "sensorclouds/sim/label.hpp"

namespace sc::sim {

// Pixel (u, v) has its centre at integer coordinates; u right, v down, (0, 0) top-left.
struct PinholeIntrinsics {
  int width = 0;
  int height = 0;
  double fx = 0.0, fy = 0.0;
  double cx = 0.0, cy = 0.0;

  std::size_t pixel_count() const {
    return static_cast<std::size_t>(width) * static_cast<std::size_t>(height);
  }
};

// Row-major images: index = v * width + u.
struct DepthImage {
  int width = 0;
  int height = 0;
  std::vector<float> depth_m;  // z in the sensor frame (not ray length); NaN = invalid
  std::vector<Label> label;    // ground truth surface under the pixel, even where depth is invalid;
                               // Label::none where the ray hit nothing

  std::size_t index(int u, int v) const {
    return static_cast<std::size_t>(v) * static_cast<std::size_t>(width) +
           static_cast<std::size_t>(u);
  }
  float depth(int u, int v) const { return depth_m[index(u, v)]; }
  std::size_t valid_count() const {
    std::size_t n = 0;
    for (const float z : depth_m) {
      n += std::isfinite(z) ? 1U : 0U;
    }
    return n;
  }
};

}  // namespace sc::sim
