#pragma once
// A ray and the range of parameters along it that count as a hit.

#include <Eigen/Core>
#include <limits>

namespace sc::sim {

// Points on the ray are origin + t * direction. `direction` must be unit length, so t is a
// distance in metres. Hits count only for t in the open interval (t_min, t_max).
struct Ray {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  Eigen::Vector3d direction = Eigen::Vector3d::UnitZ();
  double t_min = 0.0;
  double t_max = std::numeric_limits<double>::infinity();

  Eigen::Vector3d at(double t) const { return origin + t * direction; }
};

// What one shape reports for the nearest hit: distance and the outward (or plane) unit normal.
struct ShapeHit {
  double t = std::numeric_limits<double>::infinity();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
};

}  // namespace sc::sim
