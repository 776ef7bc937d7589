#pragma once
// A scene: a list of labelled shapes and the nearest-hit ray query over them.

#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include "sensorclouds/sim/bvh.hpp"
#include "sensorclouds/sim/frustum.hpp"
#include "sensorclouds/sim/shapes.hpp"

namespace sc::sim {

using ShapeId = std::int32_t;

// The nearest surface a ray hit. A miss has shape_id < 0, label none and t = ray.t_max.
struct Hit {
  double t = std::numeric_limits<double>::infinity();
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit; outward for solids
  Label label = Label::none;
  ShapeId shape_id = -1;  // index in Scene::shapes(): a per-surface id for ground truth

  bool hit() const { return shape_id >= 0; }
  explicit operator bool() const { return hit(); }
};

class Scene {
 public:
  Scene() = default;
  explicit Scene(std::vector<Shape> shapes);

  // Ids are indices, stable for the scene's lifetime (shapes are never removed, only replaced).
  ShapeId add(Shape shape);
  void add(const std::vector<Shape>& shapes);
  // Replaces a shape, e.g. to move a robot link or a person between frames.
  void set(ShapeId id, Shape shape);

  const std::vector<Shape>& shapes() const { return shapes_; }
  std::size_t size() const { return shapes_.size(); }

  // Nearest hit with t in (ray.t_min, ray.t_max). Thread-safe (const, no caches).
  Hit cast(const Ray& ray) const;
  // Same answer by testing every shape; the reference the accelerated cast is tested against.
  Hit cast_brute_force(const Ray& ray) const;

  // For coherent rays (an image tile): the shapes a ray inside `frustum` might hit, replacing
  // `out`. Conservative. Large shapes come first so that they set a tight t_max in cast().
  void collect_candidates(const Frustum& frustum, std::vector<ShapeId>& out) const;
  // Nearest hit among `candidates` only; equals cast(ray) when the ray lies inside the frustum
  // the candidates were collected for.
  Hit cast(const Ray& ray, std::span<const ShapeId> candidates) const;

 private:
  void rebuild_index();
  void consider(ShapeId id, const Ray& ray, Hit& best) const;

  std::vector<Shape> shapes_;
  std::vector<Aabb> bounds_;            // per shape; empty for unbounded ones
  std::vector<std::uint8_t> is_large_;  // per shape: 1 if in large_
  std::vector<ShapeId> large_;          // planes, floors, walls: tested directly, before the BVH
  std::vector<ShapeId> compact_;        // everything else, also held by the BVH
  Bvh bvh_;
};

}  // namespace sc::sim
