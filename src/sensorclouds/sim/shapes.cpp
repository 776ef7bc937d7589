#include "sensorclouds/sim/shapes.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace sc::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Below this |cosine| a ray counts as parallel to a plane or axis (avoids dividing by ~0).
constexpr double kParallelEps = 1e-12;

// A parameter interval [enter, exit] along a ray; empty when enter > exit.
struct Interval {
  double enter = kInf;
  double exit = -kInf;

  bool empty() const { return enter > exit; }
  Interval clipped(const Interval& other) const {
    return {std::max(enter, other.enter), std::min(exit, other.exit)};
  }
  Interval united(const Interval& other) const {
    if (empty()) {
      return other;
    }
    if (other.empty()) {
      return *this;
    }
    return {std::min(enter, other.enter), std::max(exit, other.exit)};
  }
};

// Nearest end of a solid's interval inside (t_min, t_max): the entry, or the exit when the ray
// starts inside the solid.
std::optional<double> nearest_end(const Interval& span, const Ray& ray) {
  if (span.empty()) {
    return std::nullopt;
  }
  if (span.enter > ray.t_min && span.enter < ray.t_max) {
    return span.enter;
  }
  if (span.exit > ray.t_min && span.exit < ray.t_max) {
    return span.exit;
  }
  return std::nullopt;
}

// Roots of |origin + t d - centre|^2 = r^2 with |d| = 1: t = -b -+ sqrt(b^2 - c),
// b = (o - centre).d, c = |o - centre|^2 - r^2.
Interval sphere_interval(const Eigen::Vector3d& centre, double radius_m, const Ray& ray) {
  const Eigen::Vector3d oc = ray.origin - centre;
  const double b = oc.dot(ray.direction);
  const double c = oc.squaredNorm() - radius_m * radius_m;
  const double h = b * b - c;
  if (h < 0.0) {
    return {};
  }
  const double s = std::sqrt(h);
  return {-b - s, -b + s};
}

// Interval inside the infinite cylinder of radius r about the unit axis w through a. Removing
// the axial part of both the offset and the direction leaves a 2-D circle problem:
// A t^2 + 2 B t + C = 0 with A = |d_perp|^2, B = d_perp . oa_perp, C = |oa_perp|^2 - r^2.
Interval infinite_cylinder_interval(const Eigen::Vector3d& a, const Eigen::Vector3d& w,
                                    double radius_m, const Ray& ray) {
  const Eigen::Vector3d oa = ray.origin - a;
  const Eigen::Vector3d d_perp = ray.direction - ray.direction.dot(w) * w;
  const Eigen::Vector3d oa_perp = oa - oa.dot(w) * w;
  const double big_a = d_perp.squaredNorm();
  const double big_b = d_perp.dot(oa_perp);
  const double big_c = oa_perp.squaredNorm() - radius_m * radius_m;
  if (big_a < kParallelEps) {  // ray parallel to the axis: inside for all t or never
    return big_c <= 0.0 ? Interval{-kInf, kInf} : Interval{};
  }
  const double h = big_b * big_b - big_a * big_c;
  if (h < 0.0) {
    return {};
  }
  const double s = std::sqrt(h);
  return {(-big_b - s) / big_a, (-big_b + s) / big_a};
}

// Interval where lo <= (origin + t d) . axis - offset <= hi, for one pair of parallel planes.
Interval slab_interval(double origin_along, double direction_along, double lo, double hi) {
  if (std::abs(direction_along) < kParallelEps) {
    return (origin_along >= lo && origin_along <= hi) ? Interval{-kInf, kInf} : Interval{};
  }
  const double t0 = (lo - origin_along) / direction_along;
  const double t1 = (hi - origin_along) / direction_along;
  return {std::min(t0, t1), std::max(t0, t1)};
}

// Plane parameter t = n.(p0 - o) / n.d, or nullopt when parallel or outside (t_min, t_max).
std::optional<double> plane_t(const Eigen::Vector3d& point, const Eigen::Vector3d& normal,
                              const Ray& ray) {
  const double denom = normal.dot(ray.direction);
  if (std::abs(denom) < kParallelEps) {
    return std::nullopt;
  }
  const double t = normal.dot(point - ray.origin) / denom;
  if (!(t > ray.t_min && t < ray.t_max)) {
    return std::nullopt;
  }
  return t;
}

Eigen::Vector3d closest_point_on_segment(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                         const Eigen::Vector3d& p) {
  const Eigen::Vector3d ab = b - a;
  const double len2 = ab.squaredNorm();
  if (len2 <= 0.0) {
    return a;
  }
  const double s = std::clamp((p - a).dot(ab) / len2, 0.0, 1.0);
  return a + s * ab;
}

}  // namespace

Rectangle::Rectangle(const Eigen::Vector3d& centre, const Eigen::Vector3d& axis_u,
                     const Eigen::Vector3d& axis_v, double half_u_m, double half_v_m)
    : centre_(centre),
      axis_u_(axis_u.normalized()),
      axis_v_((axis_v - axis_v.dot(axis_u_) * axis_u_).normalized()),
      normal_(axis_u_.cross(axis_v_)),
      half_u_m_(half_u_m),
      half_v_m_(half_v_m) {}

Box make_aabb_box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  Box box;
  box.T_world_box = Eigen::Isometry3d::Identity();
  box.T_world_box.translation() = 0.5 * (lo + hi);
  box.half_extents_m = 0.5 * (hi - lo);
  return box;
}

std::optional<ShapeHit> intersect(const Plane& plane, const Ray& ray) {
  const auto t = plane_t(plane.point, plane.normal, ray);
  if (!t) {
    return std::nullopt;
  }
  return ShapeHit{*t, plane.normal};
}

std::optional<ShapeHit> intersect(const Rectangle& rect, const Ray& ray) {
  const auto t = plane_t(rect.centre(), rect.normal(), ray);
  if (!t) {
    return std::nullopt;
  }
  const Eigen::Vector3d offset = ray.at(*t) - rect.centre();
  if (std::abs(offset.dot(rect.axis_u())) > rect.half_u_m() ||
      std::abs(offset.dot(rect.axis_v())) > rect.half_v_m()) {
    return std::nullopt;
  }
  return ShapeHit{*t, rect.normal()};
}

// Slab test in the box frame. The face hit is the one whose slab bounds the interval: at entry
// the normal points against the ray on the last slab entered, at exit along it on the first left.
std::optional<ShapeHit> intersect(const Box& box, const Ray& ray) {
  const Eigen::Matrix3d R_box_world = box.T_world_box.linear().transpose();
  const Eigen::Vector3d o_box = R_box_world * (ray.origin - box.T_world_box.translation());
  const Eigen::Vector3d d_box = R_box_world * ray.direction;
  Interval span{-kInf, kInf};
  int enter_axis = -1;
  int exit_axis = -1;
  for (int i = 0; i < 3; ++i) {
    const double h = box.half_extents_m[i];
    const Interval axis_span = slab_interval(o_box[i], d_box[i], -h, h);
    if (axis_span.enter > span.enter) {
      span.enter = axis_span.enter;
      enter_axis = i;
    }
    if (axis_span.exit < span.exit) {
      span.exit = axis_span.exit;
      exit_axis = i;
    }
    if (span.empty()) {
      return std::nullopt;
    }
  }
  const auto t = nearest_end(span, ray);
  if (!t) {
    return std::nullopt;
  }
  const bool entering = (*t == span.enter);
  const int axis = entering ? enter_axis : exit_axis;
  Eigen::Vector3d n_box = Eigen::Vector3d::Zero();
  const double sign = std::signbit(d_box[axis]) ? -1.0 : 1.0;
  n_box[axis] = entering ? -sign : sign;
  return ShapeHit{*t, box.T_world_box.linear() * n_box};
}

std::optional<ShapeHit> intersect(const Sphere& sphere, const Ray& ray) {
  const auto t = nearest_end(sphere_interval(sphere.centre, sphere.radius_m, ray), ray);
  if (!t) {
    return std::nullopt;
  }
  return ShapeHit{*t, (ray.at(*t) - sphere.centre) / sphere.radius_m};
}

// A capsule is convex (segment (+) ball), so a line meets it in one interval, and since the two
// end spheres and the finite cylinder cover it, that interval is the union of the three pieces'
// intervals. The normal at p is the direction from the closest point on the segment to p.
std::optional<ShapeHit> intersect(const Capsule& capsule, const Ray& ray) {
  Interval span = sphere_interval(capsule.a, capsule.radius_m, ray)
                      .united(sphere_interval(capsule.b, capsule.radius_m, ray));
  const Eigen::Vector3d ab = capsule.b - capsule.a;
  const double length_m = ab.norm();
  if (length_m > 0.0) {
    const Eigen::Vector3d w = ab / length_m;
    const Interval tube = infinite_cylinder_interval(capsule.a, w, capsule.radius_m, ray);
    const Interval between_caps =
        slab_interval((ray.origin - capsule.a).dot(w), ray.direction.dot(w), 0.0, length_m);
    span = span.united(tube.clipped(between_caps));
  }
  const auto t = nearest_end(span, ray);
  if (!t) {
    return std::nullopt;
  }
  const Eigen::Vector3d p = ray.at(*t);
  const Eigen::Vector3d n = p - closest_point_on_segment(capsule.a, capsule.b, p);
  return ShapeHit{*t, n / capsule.radius_m};
}

std::optional<ShapeHit> intersect(const Shape& shape, const Ray& ray) {
  return std::visit([&ray](const auto& geometry) { return intersect(geometry, ray); },
                    shape.geometry);
}

namespace {

Aabb bounds_of(const Plane& /*plane*/) {
  return {};
}

Aabb bounds_of(const Rectangle& rect) {
  // Padded so that the thin box of an axis-aligned rectangle has non-zero thickness.
  constexpr double kPad = 1e-6;
  const Eigen::Vector3d half = rect.axis_u().cwiseAbs() * rect.half_u_m() +
                               rect.axis_v().cwiseAbs() * rect.half_v_m() +
                               Eigen::Vector3d::Constant(kPad);
  return {rect.centre() - half, rect.centre() + half};
}

// The half-extent of a rotated box along world axis i is sum_j |R_ij| h_j (Arvo 1990).
Aabb bounds_of(const Box& box) {
  const Eigen::Vector3d half = box.T_world_box.linear().cwiseAbs() * box.half_extents_m;
  return {box.T_world_box.translation() - half, box.T_world_box.translation() + half};
}

Aabb bounds_of(const Sphere& sphere) {
  const Eigen::Vector3d r = Eigen::Vector3d::Constant(sphere.radius_m);
  return {sphere.centre - r, sphere.centre + r};
}

Aabb bounds_of(const Capsule& capsule) {
  const Eigen::Vector3d r = Eigen::Vector3d::Constant(capsule.radius_m);
  return {capsule.a.cwiseMin(capsule.b) - r, capsule.a.cwiseMax(capsule.b) + r};
}

}  // namespace

std::optional<Aabb> bounds(const Shape& shape) {
  if (std::holds_alternative<Plane>(shape.geometry)) {
    return std::nullopt;
  }
  return std::visit([](const auto& geometry) { return bounds_of(geometry); }, shape.geometry);
}

}  // namespace sc::sim
