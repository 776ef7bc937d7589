#include "sensorclouds/sim/points.hpp"

#include <stdexcept>
#include <string>

namespace sc::sim {

PointsSoA transform_points(const Eigen::Isometry3d& T_b_a, const PointsSoA& p_a) {
  PointsSoA p_b;
  p_b.reserve(p_a.size());
  for (std::size_t i = 0; i < p_a.size(); ++i) {
    const Eigen::Vector3d p = T_b_a * Eigen::Vector3d(p_a.x[i], p_a.y[i], p_a.z[i]);
    p_b.push_back(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
  }
  return p_b;
}

std::vector<std::size_t> regular_stride_indices(std::size_t m, std::size_t n) {
  if (n > m) {
    throw std::invalid_argument("sc::sim::regular_stride_indices: asked for " + std::to_string(n) +
                                " of only " + std::to_string(m) + " items");
  }
  std::vector<std::size_t> indices(n);
  // Integer arithmetic keeps the stride exact; i * m < n * m fits in 64 bits for any real cloud.
  for (std::size_t i = 0; i < n; ++i) {
    indices[i] = i * m / n;
  }
  return indices;
}

PointsSoA subsample_regular(const PointsSoA& points, std::size_t n) {
  const std::vector<std::size_t> indices = regular_stride_indices(points.size(), n);
  return {gather(points.x, indices), gather(points.y, indices), gather(points.z, indices)};
}

}  // namespace sc::sim
