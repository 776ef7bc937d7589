#include "sensorclouds/sim/frustum.hpp"

#include <Eigen/Geometry>

namespace sc::sim {

Frustum frustum_through(const Eigen::Vector3d& apex,
                        const std::array<Eigen::Vector3d, 4>& corners) {
  Frustum frustum;
  frustum.apex = apex;
  const Eigen::Vector3d axis = corners[0].normalized() + corners[1].normalized() +
                               corners[2].normalized() + corners[3].normalized();
  for (std::size_t i = 0; i < 4; ++i) {
    // The side plane through the apex and two neighbouring corner rays has normal c_i x c_i+1;
    // flip it to the side the central axis lies on, whatever the corners' winding.
    Eigen::Vector3d n = corners[i].cross(corners[(i + 1) % 4]);
    if (n.dot(axis) < 0.0) {
      n = -n;
    }
    frustum.inward_normals[i] = n;
  }
  return frustum;
}

}  // namespace sc::sim
