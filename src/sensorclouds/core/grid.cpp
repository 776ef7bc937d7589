#include "sensorclouds/core/grid.hpp"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace sc {
namespace {

Eigen::Vector3d min_corner_of(const GridConfig& c) {
  switch (c.origin.kind) {
    case Origin::Kind::center:
      return Eigen::Vector3d::Constant(-0.5 * c.voxels_per_axis * c.resolution_m);
    case Origin::Kind::corner:
      return Eigen::Vector3d::Zero();
    case Origin::Kind::point:
      return c.origin.min_corner_m;
  }
  return Eigen::Vector3d::Zero();
}

// The corner is "aligned" when it lies on a multiple of the resolution: then voxel boundaries
// are the multiples of r and the mapping needs no shift (bit-identical to floor(p * (1/r))).
bool aligned(double corner_m, double resolution_m, std::int32_t& k) {
  const double q = corner_m / resolution_m;
  const double r = std::round(q);
  if (std::abs(q - r) > 1e-6 || std::abs(r) > (1 << 23)) return false;
  k = static_cast<std::int32_t>(r);
  return true;
}

}  // namespace

Grid::Grid(const GridConfig& config) : config_(config) {
  if (config.voxels_per_axis < 8 || config.voxels_per_axis > 4096) {
    throw std::invalid_argument("grid: voxels per axis must be in [8, 4096], got " +
                                std::to_string(config.voxels_per_axis));
  }
  if (!(config.resolution_m > 0.0) || !std::isfinite(config.resolution_m)) {
    throw std::invalid_argument("grid: resolution must be a positive finite length in metres");
  }
  n_ = config.voxels_per_axis;
  resolution_m_ = config.resolution_m;
  min_corner_m_ = min_corner_of(config);
  if (!min_corner_m_.allFinite()) throw std::invalid_argument("grid: origin must be finite");

  const float r = static_cast<float>(resolution_m_);
  mapping_.inv_resolution = 1.0f / r;  // as PCL's VoxelGrid computes it
  for (int a = 0; a < 3; ++a) {
    std::int32_t k = 0;
    if (aligned(min_corner_m_[a], resolution_m_, k)) {
      mapping_.shift[a] = 0.0f;
      mapping_.k0[a] = k;
    } else {
      mapping_.shift[a] = static_cast<float>(min_corner_m_[a]);
      mapping_.k0[a] = 0;
    }
    mapping_.lo[a] = static_cast<float>(mapping_.k0[a]);
    mapping_.hi[a] = static_cast<float>(mapping_.k0[a] + n_);
  }
}

std::string Grid::describe() const {
  std::ostringstream s;
  const Eigen::Vector3d hi = max_corner_m();
  s << n_ << "^3 voxels at " << resolution_m_ * 100.0 << " cm, [" << min_corner_m_.x() << ", "
    << hi.x() << "] x [" << min_corner_m_.y() << ", " << hi.y() << "] x [" << min_corner_m_.z()
    << ", " << hi.z() << "] m";
  return s.str();
}

}  // namespace sc
