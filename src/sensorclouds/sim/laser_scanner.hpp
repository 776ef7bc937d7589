#pragma once
// A fixed 2-D laser scanner: ranges along a fan of beams in the sensor's xy-plane.
//
// Sensor frame: x forward, y left, z up; beam i points at angle angle_min_rad + i *
// angle_increment_rad about z from x (counter-clockwise seen from above). A beam returns the
// distance to the first surface it meets when that lies within [range_min_m, range_max_m], plus
// Gaussian noise of sigma range_sigma_m (truncated at +-noise_truncation_sigmas, rescaled to
// keep that sigma); otherwise NaN. Ray casting goes through a FixedRayCaster.

#include <Eigen/Geometry>
#include <numbers>
#include <random>
#include <vector>

#include "sensorclouds/sim/cell_caster.hpp"

namespace sc::sim {

struct LaserScannerSpec {
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
  // 270 degrees in 0.5 degree steps: 541 beams, from -135 to +135 degrees.
  double angle_min_rad = -0.75 * std::numbers::pi;
  double angle_increment_rad = std::numbers::pi / 360.0;
  int beam_count = 541;
  double range_min_m = 0.05;
  double range_max_m = 10.0;
  double range_sigma_m = 0.01;
  double noise_truncation_sigmas = 3.0;
  double rate_hz = 25.0;
};

struct LaserScan {
  double angle_min_rad = 0.0;
  double angle_increment_rad = 0.0;
  std::vector<float> range_m;     // NaN: no return
  std::vector<ShapeId> shape_id;  // surface the beam meets, even out of range; -1 for none
  std::vector<Label> label;

  std::size_t size() const { return range_m.size(); }
};

class LaserScanner {
 public:
  // Throws std::invalid_argument for no beams, an increment <= 0, range limits out of order, a
  // negative sigma or a truncation <= 0.
  LaserScanner(const LaserScannerSpec& spec, const Scene& static_scene);

  const LaserScannerSpec& spec() const { return spec_; }
  const Eigen::Isometry3d& T_world_sensor() const { return spec_.T_world_sensor; }
  double rate_hz() const { return spec_.rate_hz; }
  // World-frame ray of beam i (t = distance along the beam).
  Ray beam_ray_world(int i) const { return caster_.rays().ray(static_cast<std::size_t>(i)); }

  // Moving ids must follow the static scene's (std::invalid_argument otherwise). Noise: one
  // NormalSource variate per beam, in beam order, whether or not the beam returns.
  LaserScan render(const MovingShapes& moving, std::mt19937_64& rng) const;
  LaserScan render_noiseless(const MovingShapes& moving) const;

 private:
  LaserScannerSpec spec_;
  FixedRayCaster caster_;
  std::vector<Label> static_labels_;
};

}  // namespace sc::sim
