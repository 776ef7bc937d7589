#include "sensorclouds/sim/cell_caster.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <utility>

namespace sc::sim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// Inclusive pixel rectangle; empty when u0 > u1 or v0 > v1.
struct PixelRect {
  int u0 = 0, v0 = 0, u1 = -1, v1 = -1;

  bool empty() const { return u0 > u1 || v0 > v1; }
  bool contains(int u, int v) const { return u >= u0 && u <= u1 && v >= v0 && v <= v1; }
  bool overlaps(const PixelRect& o) const {
    return u0 <= o.u1 && o.u0 <= u1 && v0 <= o.v1 && o.v0 <= v1;
  }
};

// A moving shape with the pixels and the box a ray must pass to hit it.
struct Candidate {
  PixelRect rect;
  Aabb box;
  bool bounded = true;  // false: no box to cull with (a plane), test every ray
  std::uint32_t index = 0;
};

// The pixels whose centre rays can hit a box. Perspective projection maps segments in front of
// the camera to segments, so the image of the (convex) box is the convex hull of its projected
// corners, and the image of anything inside it lies in their bounding rectangle; one pixel of
// margin absorbs rounding. A box that crosses the camera plane may project anywhere (full image);
// one wholly behind it projects nowhere.
PixelRect screen_rect(const Aabb& box, const RayBundle::Pinhole& camera) {
  const PinholeIntrinsics& k = camera.intrinsics;
  const PixelRect full{0, 0, k.width - 1, k.height - 1};
  const Eigen::Matrix3d R_sensor_world = camera.T_world_sensor.linear().transpose();
  const Eigen::Vector3d o = camera.T_world_sensor.translation();
  constexpr double kMinZ = 1e-6;
  double u_lo = kInf, u_hi = -kInf, v_lo = kInf, v_hi = -kInf;
  int behind = 0;
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner((c & 1) ? box.hi.x() : box.lo.x(),
                                 (c & 2) ? box.hi.y() : box.lo.y(),
                                 (c & 4) ? box.hi.z() : box.lo.z());
    const Eigen::Vector3d p = R_sensor_world * (corner - o);
    if (p.z() < kMinZ) {
      ++behind;
      continue;
    }
    const double u = k.fx * p.x() / p.z() + k.cx;
    const double v = k.fy * p.y() / p.z() + k.cy;
    u_lo = std::min(u_lo, u);
    u_hi = std::max(u_hi, u);
    v_lo = std::min(v_lo, v);
    v_hi = std::max(v_hi, v);
  }
  if (behind == 8) {
    return {};
  }
  if (behind > 0) {
    return full;
  }
  // Clamp in double before converting: a box just in front of the camera projects far outside.
  const auto to_px = [](double x, int lo, int hi) {
    return static_cast<int>(std::clamp(x, static_cast<double>(lo), static_cast<double>(hi)));
  };
  return {to_px(std::floor(u_lo) - 1.0, 0, k.width), to_px(std::floor(v_lo) - 1.0, 0, k.height),
          to_px(std::ceil(u_hi) + 1.0, -1, k.width - 1),
          to_px(std::ceil(v_hi) + 1.0, -1, k.height - 1)};
}

// Scene::consider for one moving shape: the hit replaces `best` only when strictly nearer.
void consider(const Shape& shape, ShapeId id, const Ray& ray, const Eigen::Vector3d& inv_direction,
              const Candidate& candidate, Hit& best) {
  if (candidate.bounded &&
      slab_entry(candidate.box, ray.origin, inv_direction, ray.t_min, best.t) == kInf) {
    return;
  }
  Ray clipped = ray;
  clipped.t_max = best.t;
  if (const auto hit = intersect(shape, clipped)) {
    best = {hit->t, hit->normal, shape.label, id};
  }
}

constexpr int kTilePx = 16;

}  // namespace

FixedRayCaster::FixedRayCaster(const Scene& static_scene, RayBundle rays) : rays_(std::move(rays)) {
  if (rays_.pinhole && rays_.directions.size() != rays_.pinhole->intrinsics.pixel_count()) {
    throw std::invalid_argument(
        "sc::sim::FixedRayCaster: a pinhole bundle needs one direction per pixel");
  }
  static_hits_.reserve(rays_.directions.size());
  for (std::size_t i = 0; i < rays_.directions.size(); ++i) {
    static_hits_.push_back(static_scene.cast(rays_.ray(i)));
  }
}

void FixedRayCaster::cast_moving(const MovingShapes& moving, std::vector<MovingHit>& out) const {
  out.clear();
  if (rays_.pinhole) {
    cast_moving_pinhole(moving, out);
  } else {
    cast_moving_all_rays(moving, out);
  }
}

void FixedRayCaster::cast_moving_pinhole(const MovingShapes& moving,
                                         std::vector<MovingHit>& out) const {
  const PinholeIntrinsics& k = rays_.pinhole->intrinsics;
  std::vector<Candidate> candidates;
  candidates.reserve(moving.shapes.size());
  for (std::size_t s = 0; s < moving.shapes.size(); ++s) {
    Candidate c;
    c.index = static_cast<std::uint32_t>(s);
    if (const auto box = bounds(moving.shapes[s])) {
      c.box = *box;
      c.rect = screen_rect(*box, *rays_.pinhole);
    } else {
      c.bounded = false;
      c.rect = {0, 0, k.width - 1, k.height - 1};
    }
    if (!c.rect.empty()) {
      candidates.push_back(c);
    }
  }
  std::vector<const Candidate*> in_tile;
  for (int v0 = 0; v0 < k.height; v0 += kTilePx) {
    for (int u0 = 0; u0 < k.width; u0 += kTilePx) {
      const PixelRect tile{u0, v0, std::min(u0 + kTilePx, k.width) - 1,
                           std::min(v0 + kTilePx, k.height) - 1};
      in_tile.clear();
      for (const Candidate& c : candidates) {
        if (c.rect.overlaps(tile)) {
          in_tile.push_back(&c);
        }
      }
      if (in_tile.empty()) {
        continue;
      }
      for (int v = tile.v0; v <= tile.v1; ++v) {
        for (int u = tile.u0; u <= tile.u1; ++u) {
          const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(k.width) + u;
          const Ray ray = rays_.ray(i);
          Eigen::Vector3d inv = Eigen::Vector3d::Zero();
          bool have_inv = false;
          Hit best;
          best.t = static_hits_[i].t;
          for (const Candidate* c : in_tile) {
            if (!c->rect.contains(u, v)) {
              continue;
            }
            if (!have_inv) {
              inv = safe_inverse_direction(ray.direction);
              have_inv = true;
            }
            consider(moving.shapes[c->index], moving.first_id + static_cast<ShapeId>(c->index), ray,
                     inv, *c, best);
          }
          if (best.hit()) {
            out.push_back({static_cast<std::uint32_t>(i), best});
          }
        }
      }
    }
  }
}

void FixedRayCaster::cast_moving_all_rays(const MovingShapes& moving,
                                          std::vector<MovingHit>& out) const {
  std::vector<Candidate> candidates(moving.shapes.size());
  for (std::size_t s = 0; s < moving.shapes.size(); ++s) {
    candidates[s].index = static_cast<std::uint32_t>(s);
    if (const auto box = bounds(moving.shapes[s])) {
      candidates[s].box = *box;
    } else {
      candidates[s].bounded = false;
    }
  }
  for (std::size_t i = 0; i < rays_.directions.size(); ++i) {
    const Ray ray = rays_.ray(i);
    const Eigen::Vector3d inv = safe_inverse_direction(ray.direction);
    Hit best;
    best.t = static_hits_[i].t;
    for (const Candidate& c : candidates) {
      consider(moving.shapes[c.index], moving.first_id + static_cast<ShapeId>(c.index), ray, inv, c,
               best);
    }
    if (best.hit()) {
      out.push_back({static_cast<std::uint32_t>(i), best});
    }
  }
}

}  // namespace sc::sim
