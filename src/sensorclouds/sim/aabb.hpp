#pragma once
// Axis-aligned bounding boxes and the slab test against a ray.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <limits>

namespace sc::sim {

struct Aabb {
  // Default: empty (lo > hi), so extend() from an empty box yields the other box.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());

  void extend(const Aabb& other) {
    lo = lo.cwiseMin(other.lo);
    hi = hi.cwiseMax(other.hi);
  }
  void extend(const Eigen::Vector3d& p) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  Eigen::Vector3d centre() const { return 0.5 * (lo + hi); }
  bool empty() const { return (lo.array() > hi.array()).any(); }
};

// Reciprocal ray direction for the slab test. Zero components are nudged to a tiny value of the
// same sign so that (bound - origin) * inv never computes 0 * inf = NaN; the nudge changes t by
// a negligible amount and only ever for boxes the ray runs parallel to.
inline Eigen::Vector3d safe_inverse_direction(const Eigen::Vector3d& direction) {
  constexpr double kTiny = 1e-30;
  Eigen::Vector3d inv;
  for (int i = 0; i < 3; ++i) {
    const double d = direction[i];
    inv[i] = 1.0 / (std::abs(d) < kTiny ? (std::signbit(d) ? -kTiny : kTiny) : d);
  }
  return inv;
}

// Slab test (Kay & Kajiya 1986; Williams et al. 2005): the ray's parameter interval inside the box
// is the intersection of its intervals between each pair of parallel faces. Returns the entry
// parameter clamped to t_min, or +inf when the interval inside the box misses (t_min, t_max).
inline double slab_entry(const Aabb& box, const Eigen::Vector3d& origin,
                         const Eigen::Vector3d& inv_direction, double t_min, double t_max) {
  // Scalar on purpose: this is the innermost test, and GCC inlines this form but not the
  // equivalent Eigen array expression.
  double t_near = t_min;
  double t_far = t_max;
  for (int i = 0; i < 3; ++i) {
    const double t0 = (box.lo[i] - origin[i]) * inv_direction[i];
    const double t1 = (box.hi[i] - origin[i]) * inv_direction[i];
    t_near = std::max(t_near, std::min(t0, t1));
    t_far = std::min(t_far, std::max(t0, t1));
  }
  return t_near <= t_far ? t_near : std::numeric_limits<double>::infinity();
}

}  // namespace sc::sim
