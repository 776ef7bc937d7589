#pragma once
// Primitive surfaces the simulator can ray-cast: planes, rectangles, boxes, spheres, capsules.
//
// Each primitive is a plain struct in world coordinates with a free `intersect` function that
// returns the nearest hit with t in (ray.t_min, ray.t_max). Solids (box, sphere, capsule) report
// the exit point when the ray starts inside them. A `Shape` pairs a primitive with its label.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <variant>

#include "sensorclouds/sim/aabb.hpp"
#include "sensorclouds/sim/label.hpp"
#include "sensorclouds/sim/ray.hpp"

namespace sc::sim {

// Infinite plane through `point` with unit `normal`. Hit from either side.
struct Plane {
  Eigen::Vector3d point = Eigen::Vector3d::Zero();
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();
};

// Bounded plane: the rectangle centre + a*axis_u + b*axis_v, |a| <= half_u_m, |b| <= half_v_m,
// with normal axis_u x axis_v. Hit from either side. A class so that the cached normal always
// matches the axes (the ray test is hot; recomputing the cross product per ray cost ~20 %).
class Rectangle {
 public:
  Rectangle() = default;  // 1 m square in the world xy-plane, centred at the origin
  // axis_v is re-orthogonalised against axis_u (Gram-Schmidt), and both are normalised.
  Rectangle(const Eigen::Vector3d& centre, const Eigen::Vector3d& axis_u,
            const Eigen::Vector3d& axis_v, double half_u_m, double half_v_m);

  const Eigen::Vector3d& centre() const { return centre_; }
  const Eigen::Vector3d& axis_u() const { return axis_u_; }
  const Eigen::Vector3d& axis_v() const { return axis_v_; }
  const Eigen::Vector3d& normal() const { return normal_; }
  double half_u_m() const { return half_u_m_; }
  double half_v_m() const { return half_v_m_; }

 private:
  Eigen::Vector3d centre_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d axis_u_ = Eigen::Vector3d::UnitX();
  Eigen::Vector3d axis_v_ = Eigen::Vector3d::UnitY();
  Eigen::Vector3d normal_ = Eigen::Vector3d::UnitZ();
  double half_u_m_ = 0.5;
  double half_v_m_ = 0.5;
};

// Oriented box: |p_box[i]| <= half_extents_m[i] in the box frame, p_world = T_world_box * p_box.
struct Box {
  Eigen::Isometry3d T_world_box = Eigen::Isometry3d::Identity();
  Eigen::Vector3d half_extents_m = Eigen::Vector3d::Constant(0.5);
};

struct Sphere {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double radius_m = 0.5;
};

// All points within radius_m of the segment [a, b] (a == b degenerates to a sphere).
struct Capsule {
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::UnitZ();
  double radius_m = 0.1;
};

using Geometry = std::variant<Plane, Rectangle, Box, Sphere, Capsule>;

struct Shape {
  Geometry geometry;
  Label label = Label::other;
};

// Builds an axis-aligned box from its min and max corners.
Box make_aabb_box(const Eigen::Vector3d& lo, const Eigen::Vector3d& hi);

std::optional<ShapeHit> intersect(const Plane& plane, const Ray& ray);
std::optional<ShapeHit> intersect(const Rectangle& rect, const Ray& ray);
std::optional<ShapeHit> intersect(const Box& box, const Ray& ray);
std::optional<ShapeHit> intersect(const Sphere& sphere, const Ray& ray);
std::optional<ShapeHit> intersect(const Capsule& capsule, const Ray& ray);
std::optional<ShapeHit> intersect(const Shape& shape, const Ray& ray);

// World-frame bounds; std::nullopt for unbounded shapes (planes).
std::optional<Aabb> bounds(const Shape& shape);

}  // namespace sc::sim
