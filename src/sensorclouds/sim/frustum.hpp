#pragma once
// The pyramid of rays through a rectangle of the image plane, for culling shapes per image tile.

#include <Eigen/Core>
#include <array>

#include "sensorclouds/sim/aabb.hpp"

namespace sc::sim {

// Intersection of four half-spaces n . (p - apex) >= 0 whose planes pass through the apex: the
// convex cone (pyramid without near or far plane) swept by the rays from the apex between four
// corner directions. Contains only the forward cone, never its mirror image behind the apex.
struct Frustum {
  Eigen::Vector3d apex = Eigen::Vector3d::Zero();
  std::array<Eigen::Vector3d, 4> inward_normals;
};

// Corners in cyclic order (either winding), any lengths, spanning less than a half-space.
Frustum frustum_through(const Eigen::Vector3d& apex, const std::array<Eigen::Vector3d, 4>& corners);

// Conservative: false only when the box lies entirely outside one side plane, so it may say true
// for a box that merely straddles the planes' extensions. An empty box never intersects.
inline bool may_intersect(const Frustum& frustum, const Aabb& box) {
  if (box.empty()) {
    return false;
  }
  for (const Eigen::Vector3d& n : frustum.inward_normals) {
    // The box corner farthest along n (the "p-vertex", Greene 1994) decides.
    const Eigen::Vector3d p_far = (n.array() >= 0.0).select(box.hi, box.lo);
    if (n.dot(p_far - frustum.apex) < 0.0) {
      return false;
    }
  }
  return true;
}

}  // namespace sc::sim
