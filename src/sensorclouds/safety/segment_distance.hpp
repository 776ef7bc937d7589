// The squared distance from a point to the segment a-b (a == b: to the point a), for regions and
// the robot's link capsules, in double or float.
#pragma once

#include <algorithm>

namespace sc::safety {

template <class Vec>
auto segment_distance_squared(const Vec& p, const Vec& a, const Vec& b) {
  using S = typename Vec::Scalar;
  const Vec ab = b - a;
  const S len2 = ab.squaredNorm();
  const S t = len2 > S(0) ? std::clamp((p - a).dot(ab) / len2, S(0), S(1)) : S(0);
  return (p - (a + t * ab)).squaredNorm();
}

}  // namespace sc::safety
