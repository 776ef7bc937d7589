#include "sensorclouds/safety/region.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "sensorclouds/safety/segment_distance.hpp"

namespace sc::safety {

std::string_view name_of(RegionKind k) {
  return k == RegionKind::warning ? "warning" : "protective";
}

namespace {

bool finite(const Eigen::Vector3d& v) {
  return v.allFinite();
}

[[noreturn]] void fail(const RegionSpec& s, const std::string& what) {
  throw std::invalid_argument("region '" + s.name + "': " + what);
}

}  // namespace

void validate(const RegionSpec& s) {
  if (s.name.empty()) throw std::invalid_argument("a region needs a name");
  if (const Box* b = std::get_if<Box>(&s.shape)) {
    if (!finite(b->min_m) || !finite(b->max_m)) fail(s, "box corners must be finite");
    if (!(b->min_m.array() < b->max_m.array()).all())
      fail(s, "box min must be below max on every axis");
  } else if (const Cylinder* c = std::get_if<Cylinder>(&s.shape)) {
    if (!c->centre_m.allFinite() || !std::isfinite(c->radius_m) || !std::isfinite(c->z_min_m) ||
        !std::isfinite(c->z_max_m))
      fail(s, "cylinder numbers must be finite");
    if (!(c->radius_m > 0.0)) fail(s, "cylinder radius must be > 0");
    if (!(c->z_min_m < c->z_max_m)) fail(s, "cylinder z_min must be below z_max");
  } else if (const Capsule* k = std::get_if<Capsule>(&s.shape)) {
    if (!finite(k->a_m) || !finite(k->b_m) || !std::isfinite(k->radius_m))
      fail(s, "capsule numbers must be finite");
    if (!(k->radius_m > 0.0)) fail(s, "capsule radius must be > 0");
  }
  if (!s.T_parent_region.matrix().allFinite()) fail(s, "pose must be finite");
  if (s.n < 1 || s.n > 64) fail(s, "n must be in [1, 64]");
  if (s.k < 1 || s.k > s.n) fail(s, "k must be in [1, n]");
  if (s.density.min_points == 0) fail(s, "min_points must be at least 1");
  if (!(s.density.cluster_m > 0.0) || !std::isfinite(s.density.cluster_m))
    fail(s, "cluster size must be > 0");
  if (s.detect_m && (!(*s.detect_m > 0.0) || !std::isfinite(*s.detect_m)))
    fail(s, "the smallest object to detect must be > 0");
  if (s.ssm) {
    const SsmParams& p = *s.ssm;
    for (double v :
         {p.human_speed_mps, p.reaction_s, p.stop_time_s, p.intrusion_m, p.sensor_uncertainty_m,
          p.robot_uncertainty_m, p.stop_distance_m.value_or(0.0)}) {
      if (!(v >= 0.0) || !std::isfinite(v)) fail(s, "SSM parameters must be finite and >= 0");
    }
  }
}

bool PlacedRegion::contains(const Eigen::Vector3d& p_world) const {
  if (shape_ == nullptr) return false;
  const Eigen::Vector3d p = T_region_world_ * p_world;
  const double g = grow_m_;
  if (const Box* b = std::get_if<Box>(shape_)) {
    // The box grown by g: the points within g of it (rounded edges, as a distance says).
    const Eigen::Vector3d outside =
        (b->min_m - p).cwiseMax(p - b->max_m).cwiseMax(Eigen::Vector3d::Zero());
    return outside.squaredNorm() <= g * g;
  }
  if (const Cylinder* c = std::get_if<Cylinder>(shape_)) {
    const double radial = std::max(0.0, (p.head<2>() - c->centre_m).norm() - c->radius_m);
    const double axial = std::max({0.0, c->z_min_m - p.z(), p.z() - c->z_max_m});
    return radial * radial + axial * axial <= g * g;
  }
  const Capsule& k = std::get<Capsule>(*shape_);
  const double r = k.radius_m + g;
  return segment_distance_squared(p, k.a_m, k.b_m) <= r * r;
}

Box PlacedRegion::bounds() const {
  Box local;
  if (shape_ == nullptr) return local;
  if (const Box* b = std::get_if<Box>(shape_)) {
    local = *b;
  } else if (const Cylinder* c = std::get_if<Cylinder>(shape_)) {
    local.min_m << c->centre_m.x() - c->radius_m, c->centre_m.y() - c->radius_m, c->z_min_m;
    local.max_m << c->centre_m.x() + c->radius_m, c->centre_m.y() + c->radius_m, c->z_max_m;
  } else {
    const Capsule& k = std::get<Capsule>(*shape_);
    local.min_m = k.a_m.cwiseMin(k.b_m).array() - k.radius_m;
    local.max_m = k.a_m.cwiseMax(k.b_m).array() + k.radius_m;
  }
  local.min_m.array() -= grow_m_;
  local.max_m.array() += grow_m_;
  const Eigen::Isometry3d T = T_world_region();
  Box out{Eigen::Vector3d::Constant(1e300), Eigen::Vector3d::Constant(-1e300)};
  for (int c = 0; c < 8; ++c) {
    const Eigen::Vector3d corner((c & 1) ? local.max_m.x() : local.min_m.x(),
                                 (c & 2) ? local.max_m.y() : local.min_m.y(),
                                 (c & 4) ? local.max_m.z() : local.min_m.z());
    const Eigen::Vector3d w = T * corner;
    out.min_m = out.min_m.cwiseMin(w);
    out.max_m = out.max_m.cwiseMax(w);
  }
  return out;
}

}  // namespace sc::safety
