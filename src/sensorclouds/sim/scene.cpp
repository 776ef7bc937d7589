#include "sensorclouds/sim/scene.hpp"

#include <optional>
#include <stdexcept>
#include <utility>

namespace sc::sim {

Scene::Scene(std::vector<Shape> shapes) : shapes_(std::move(shapes)) {
  rebuild_index();
}

ShapeId Scene::add(Shape shape) {
  shapes_.push_back(std::move(shape));
  rebuild_index();
  return static_cast<ShapeId>(shapes_.size() - 1);
}

void Scene::add(const std::vector<Shape>& shapes) {
  shapes_.insert(shapes_.end(), shapes.begin(), shapes.end());
  rebuild_index();
}

void Scene::set(ShapeId id, Shape shape) {
  if (id < 0 || static_cast<std::size_t>(id) >= shapes_.size()) {
    throw std::out_of_range("sc::sim::Scene::set: no shape with this id");
  }
  shapes_[static_cast<std::size_t>(id)] = std::move(shape);
  rebuild_index();
}

namespace {

double surface_area(const Aabb& box) {
  if (box.empty()) {
    return 0.0;
  }
  const Eigen::Vector3d e = box.hi - box.lo;
  return 2.0 * (e.x() * e.y() + e.y() * e.z() + e.z() * e.x());
}

// Bounds covering at least this share of the scene's bounding surface area mark a shape as large.
// A ray's chance of entering a box is proportional to its surface area (the surface-area
// heuristic, MacDonald & Booth 1990), so a floor or wall would be entered by most rays wherever it
// sat in the tree, and its box would enclose and de-cull every node above it. Testing the few
// large shapes first also gives the BVH a tight t_max to prune with.
constexpr double kLargeAreaShare = 0.1;

}  // namespace

void Scene::rebuild_index() {
  large_.clear();
  compact_.clear();
  bounds_.clear();
  is_large_.assign(shapes_.size(), 0);
  Aabb scene_bounds;
  for (const Shape& shape : shapes_) {
    bounds_.push_back(bounds(shape).value_or(Aabb{}));
    scene_bounds.extend(bounds_.back());
  }
  const double large_area = kLargeAreaShare * surface_area(scene_bounds);
  std::vector<Aabb> boxes;
  for (std::size_t i = 0; i < shapes_.size(); ++i) {
    const auto id = static_cast<ShapeId>(i);
    if (bounds_[i].empty() || surface_area(bounds_[i]) >= large_area) {
      large_.push_back(id);
      is_large_[i] = 1;
    } else {
      boxes.push_back(bounds_[i]);
      compact_.push_back(id);
    }
  }
  bvh_.build(boxes, compact_);
}

void Scene::consider(ShapeId id, const Ray& ray, Hit& best) const {
  Ray clipped = ray;
  clipped.t_max = best.t;  // only hits in front of the best so far matter
  const Shape& shape = shapes_[static_cast<std::size_t>(id)];
  if (const auto hit = intersect(shape, clipped)) {
    best = {hit->t, hit->normal, shape.label, id};
  }
}

Hit Scene::cast(const Ray& ray) const {
  Hit best;
  best.t = ray.t_max;
  for (const ShapeId id : large_) {
    consider(id, ray, best);
  }
  bvh_.traverse(ray, best.t, [&](ShapeId id) {
    consider(id, ray, best);
    return best.t;
  });
  return best;
}

void Scene::collect_candidates(const Frustum& frustum, std::vector<ShapeId>& out) const {
  out.clear();
  for (const ShapeId id : large_) {
    const Aabb& box = bounds_[static_cast<std::size_t>(id)];
    if (box.empty() || may_intersect(frustum, box)) {
      out.push_back(id);
    }
  }
  for (const ShapeId id : compact_) {
    if (may_intersect(frustum, bounds_[static_cast<std::size_t>(id)])) {
      out.push_back(id);
    }
  }
}

Hit Scene::cast(const Ray& ray, std::span<const ShapeId> candidates) const {
  Hit best;
  best.t = ray.t_max;
  const Eigen::Vector3d inv_direction = safe_inverse_direction(ray.direction);
  for (const ShapeId id : candidates) {
    // The slab test is several times cheaper than an exact capsule or box test, and most rays of
    // a tile miss most of its compact candidates; large shapes are hit too often to gain from it.
    const auto index = static_cast<std::size_t>(id);
    if (!is_large_[index] && slab_entry(bounds_[index], ray.origin, inv_direction, ray.t_min,
                                        best.t) == std::numeric_limits<double>::infinity()) {
      continue;
    }
    consider(id, ray, best);
  }
  return best;
}

Hit Scene::cast_brute_force(const Ray& ray) const {
  Hit best;
  best.t = ray.t_max;
  for (std::size_t i = 0; i < shapes_.size(); ++i) {
    consider(static_cast<ShapeId>(i), ray, best);
  }
  return best;
}

}  // namespace sc::sim
