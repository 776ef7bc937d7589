// The voxel grid: resolution, voxels per axis and origin, and the world <-> voxel mapping.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cstdint>
#include <string>
#include <variant>

namespace sc {

/// Where the grid sits: centred on the world origin, with its minimum corner on it, or with its
/// minimum corner at an explicit point.
struct Origin {
  enum class Kind { center, corner, point } kind = Kind::center;
  Eigen::Vector3d min_corner_m = Eigen::Vector3d::Zero();  // used when kind == point

  static Origin center() { return {Kind::center, {}}; }
  static Origin corner() { return {Kind::corner, {}}; }
  static Origin at(const Eigen::Vector3d& min_corner_m) { return {Kind::point, min_corner_m}; }
};

struct GridConfig {
  int voxels_per_axis = 256;    // n, from 8 to 4096
  double resolution_m = 0.025;  // voxel edge
  Origin origin = Origin::center();
};

/// Integer voxel coordinates, each in [0, n).
struct VoxelIndex {
  std::int32_t x = 0, y = 0, z = 0;
  friend constexpr bool operator==(VoxelIndex, VoxelIndex) = default;
};

/// Immutable mapping between world points and voxels.
///
/// A point p falls into voxel floor(p / r) - k0 when the minimum corner is a multiple of the
/// resolution (k0 = min / r, an integer): voxel boundaries then lie on multiples of r, exactly as
/// PCL's VoxelGrid places them, computed the same way (float multiply by 1/r, then floor). For
/// other corners the voxel is floor((p - min) / r).
class Grid {
 public:
  /// Throws std::invalid_argument naming the bad setting.
  explicit Grid(const GridConfig& config);

  int n() const { return n_; }
  double resolution_m() const { return resolution_m_; }
  const Eigen::Vector3d& min_corner_m() const { return min_corner_m_; }
  Eigen::Vector3d max_corner_m() const {
    return min_corner_m_ + Eigen::Vector3d::Constant(n_ * resolution_m_);
  }
  const GridConfig& config() const { return config_; }

  /// Parameters of the point -> voxel mapping, for kernels (plain floats, no branches).
  struct Mapping {
    std::array<float, 3> shift{};  // subtracted before scaling (0 when aligned)
    float inv_resolution = 1.0f;
    std::array<float, 3> lo{};  // accepted scaled range [lo, hi) per axis
    std::array<float, 3> hi{};
    std::array<std::int32_t, 3> k0{};  // subtracted after floor
  };
  const Mapping& mapping() const { return mapping_; }

  /// The voxel of a world point, or false when the point is not finite or outside the grid.
  bool voxel_of(const Eigen::Vector3f& p_world, VoxelIndex& out) const;

  /// World position of a voxel's centre.
  Eigen::Vector3d center_of(VoxelIndex v) const {
    return min_corner_m_ +
           (Eigen::Vector3d(v.x, v.y, v.z) + Eigen::Vector3d::Constant(0.5)) * resolution_m_;
  }

  std::string describe() const;

 private:
  GridConfig config_;
  int n_;
  double resolution_m_;
  Eigen::Vector3d min_corner_m_;
  Mapping mapping_;
};

/// The floor of x for |x| < 2^31, in plain conversions so loops of it vectorise.
inline std::int32_t floor_to_int(float x) {
  const auto t = static_cast<std::int32_t>(x);
  return t - static_cast<std::int32_t>(x < static_cast<float>(t));
}

/// Scaled coordinate -> voxel coordinate on one axis; returns -1 outside [lo, hi) or for NaN.
inline std::int32_t axis_index(float p, const Grid::Mapping& m, int axis) {
  const float f = (p - m.shift[axis]) * m.inv_resolution;
  const bool inside = (f >= m.lo[axis]) & (f < m.hi[axis]);  // false for NaN; no branch
  // Clamp (NaN -> lo) so the conversion is always defined and runs unconditionally: the loop
  // over points then vectorises.
  const float safe = std::min(std::max(m.lo[axis], f), m.hi[axis]);
  const std::int32_t i = floor_to_int(safe) - m.k0[axis];
  return inside ? i : -1;
}

inline bool Grid::voxel_of(const Eigen::Vector3f& p_world, VoxelIndex& out) const {
  out = {axis_index(p_world.x(), mapping_, 0), axis_index(p_world.y(), mapping_, 1),
         axis_index(p_world.z(), mapping_, 2)};
  return (out.x | out.y | out.z) >= 0;
}

}  // namespace sc
