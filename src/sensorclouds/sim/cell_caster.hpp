#pragma once
// Nearest hits of a fixed sensor's rays in a scene whose static part never changes.
//
// A sensor that does not move sees the static shapes the same way in every frame, so their hits
// are cast once, at construction. Per frame only the moving shapes (robot links, the person) are
// tested, and only on the rays that can reach them: for a pinhole camera, the pixels inside the
// screen-space rectangle of each shape's projected bounding box; otherwise the rays whose slab
// test enters the box. A moving shape replaces the static hit of a ray only when it lies strictly
// nearer, with the same intersection code Scene::cast uses, so the result equals a full cast of
// the combined scene (up to exact ties in t between two shapes, which have measure zero).

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <span>
#include <vector>

#include "sensorclouds/sim/depth_image.hpp"
#include "sensorclouds/sim/scene.hpp"

namespace sc::sim {

// The shapes that move, as one frame sees them: shapes[i] has id first_id + i in the full scene,
// whose ids [0, first_id) are the static scene's.
struct MovingShapes {
  ShapeId first_id = 0;
  std::span<const Shape> shapes;
};

// All rays of one sensor: a common origin, t range and a unit direction per ray.
struct RayBundle {
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double t_min = 0.0;
  double t_max = std::numeric_limits<double>::infinity();
  std::vector<Eigen::Vector3d> directions;
  // For a pinhole camera: its intrinsics and pose, with directions in raster order (index
  // v * width + u). Enables the screen-space culling.
  struct Pinhole {
    PinholeIntrinsics intrinsics;
    Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
  };
  std::optional<Pinhole> pinhole;

  Ray ray(std::size_t i) const { return {origin, directions[i], t_min, t_max}; }
};

// A ray whose nearest hit is a moving shape.
struct MovingHit {
  std::uint32_t ray = 0;
  Hit hit;
};

class FixedRayCaster {
 public:
  // Casts every ray against static_scene once. Throws std::invalid_argument when a pinhole
  // bundle's direction count is not width * height.
  FixedRayCaster(const Scene& static_scene, RayBundle rays);

  const RayBundle& rays() const { return rays_; }
  std::size_t ray_count() const { return rays_.directions.size(); }
  // Nearest static hit of ray i (miss: shape_id -1, t = t_max).
  const std::vector<Hit>& static_hits() const { return static_hits_; }

  // The rays on which a moving shape lies nearer than the static hit, each with that nearest
  // moving hit, in increasing ray order; replaces `out`. Ids are first_id + i.
  void cast_moving(const MovingShapes& moving, std::vector<MovingHit>& out) const;

 private:
  void cast_moving_pinhole(const MovingShapes& moving, std::vector<MovingHit>& out) const;
  void cast_moving_all_rays(const MovingShapes& moving, std::vector<MovingHit>& out) const;

  RayBundle rays_;
  std::vector<Hit> static_hits_;
};

}  // namespace sc::sim
