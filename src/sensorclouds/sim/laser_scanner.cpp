#include "sensorclouds/sim/laser_scanner.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "sensorclouds/sim/random.hpp"

namespace sc::sim {
namespace {

RayBundle beam_rays(const LaserScannerSpec& spec) {
  if (spec.beam_count <= 0 || !(spec.angle_increment_rad > 0.0) || !(spec.range_min_m >= 0.0) ||
      !(spec.range_max_m > spec.range_min_m)) {
    throw std::invalid_argument(
        "sc::sim::LaserScanner: needs beams, an increment > 0 and 0 <= range_min_m < range_max_m");
  }
  if (!(spec.range_sigma_m >= 0.0) || !(spec.noise_truncation_sigmas > 0.0)) {
    throw std::invalid_argument(
        "sc::sim::LaserScanner: noise needs sigma >= 0 and truncation_sigmas > 0");
  }
  RayBundle rays;
  rays.origin = spec.T_world_sensor.translation();
  rays.directions.reserve(static_cast<std::size_t>(spec.beam_count));
  for (int i = 0; i < spec.beam_count; ++i) {
    const double a = spec.angle_min_rad + i * spec.angle_increment_rad;
    rays.directions.push_back(spec.T_world_sensor.linear() *
                              Eigen::Vector3d(std::cos(a), std::sin(a), 0.0));
  }
  return rays;
}

}  // namespace

LaserScanner::LaserScanner(const LaserScannerSpec& spec, const Scene& static_scene)
    : spec_(spec), caster_(static_scene, beam_rays(spec)) {
  for (const Shape& s : static_scene.shapes()) {
    static_labels_.push_back(s.label);
  }
}

LaserScan LaserScanner::render_noiseless(const MovingShapes& moving) const {
  if (static_cast<std::size_t>(moving.first_id) != static_labels_.size()) {
    throw std::invalid_argument("sc::sim::LaserScanner: moving ids must follow the static scene's");
  }
  const auto n = static_cast<std::size_t>(spec_.beam_count);
  LaserScan scan;
  scan.angle_min_rad = spec_.angle_min_rad;
  scan.angle_increment_rad = spec_.angle_increment_rad;
  std::vector<Hit> hits = caster_.static_hits();
  std::vector<MovingHit> moved;
  caster_.cast_moving(moving, moved);
  for (const MovingHit& m : moved) {
    hits[m.ray] = m.hit;
  }
  scan.range_m.resize(n);
  scan.shape_id.resize(n);
  scan.label.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Hit& hit = hits[i];
    const bool returns = hit.hit() && hit.t >= spec_.range_min_m && hit.t <= spec_.range_max_m;
    scan.range_m[i] = returns ? static_cast<float>(hit.t) : std::numeric_limits<float>::quiet_NaN();
    scan.shape_id[i] = hit.shape_id;
    scan.label[i] = hit.label;
  }
  return scan;
}

LaserScan LaserScanner::render(const MovingShapes& moving, std::mt19937_64& rng) const {
  LaserScan scan = render_noiseless(moving);
  const double truncation = spec_.noise_truncation_sigmas;
  const double scale = spec_.range_sigma_m / truncated_normal_sd(truncation);
  NormalSource normal(truncation);
  for (float& r : scan.range_m) {
    const double n = normal(rng);
    const double range = r;  // NaN stays NaN
    r = static_cast<float>(range + scale * n);
  }
  return scan;
}

}  // namespace sc::sim
