// Sensor geometry a device declares and its inserters use: pinhole intrinsics for cameras, the
// beam layout of a 2D laser scanner.
#pragma once

#include <cstddef>
#include <cstdint>

namespace sc {

/// Pixel (u, v) has its centre at integer coordinates; u right, v down; optical frame x right,
/// y down, z forward.
struct PinholeIntrinsics {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  double fx = 0.0, fy = 0.0;
  double cx = 0.0, cy = 0.0;

  std::size_t pixel_count() const { return std::size_t{width} * height; }
  bool valid() const { return width > 0 && height > 0 && fx > 0.0 && fy > 0.0; }
};

/// Beam i points at angle_min + i * angle_increment about the sensor's z axis, from +x towards
/// +y, in the sensor's xy plane.
struct LaserGeometry {
  double angle_min_rad = 0.0;
  double angle_increment_rad = 0.0;
  std::uint32_t beams = 0;
  double range_min_m = 0.0;
  double range_max_m = 0.0;
};

}  // namespace sc
