#pragma once
// A fixed thermal camera: the temperature of the surface under each pixel, plus sensor noise.
//
// A pinhole camera (rays as DepthCamera's) reading the surface temperature of the shape hit, or
// the ambient temperature where a ray leaves the scene, plus Gaussian noise of sigma
// noise_sigma_c, truncated at +-noise_truncation_sigmas and rescaled to keep that sigma (as
// DepthNoise is). Ray casting goes through a FixedRayCaster: the static scene is cast once.

#include <Eigen/Geometry>
#include <numbers>
#include <random>
#include <span>
#include <vector>

#include "sensorclouds/sim/cell_caster.hpp"
#include "sensorclouds/sim/cell_surface.hpp"
#include "sensorclouds/sim/depth_image.hpp"

namespace sc::sim {

struct ThermalCameraSpec {
  // 160 x 120 with a 57 degree horizontal field of view: fx = 80 / tan(28.5 deg).
  PinholeIntrinsics intrinsics{160, 120, 147.34, 147.34, 79.5, 59.5};
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();  // optical frame
  double rate_hz = 9.0;
  double noise_sigma_c = 0.1;
  double noise_truncation_sigmas = 3.0;  // infinity: plain Gaussian
  float ambient_c = 22.0f;               // read where a ray hits nothing
};

// Row-major, index = v * width + u.
struct ThermalImage {
  int width = 0;
  int height = 0;
  std::vector<float> temperature_c;
  std::vector<ShapeId> shape_id;  // -1 where nothing is hit
  std::vector<Label> label;

  std::size_t index(int u, int v) const {
    return static_cast<std::size_t>(v) * static_cast<std::size_t>(width) +
           static_cast<std::size_t>(u);
  }
};

class ThermalCamera {
 public:
  // Throws std::invalid_argument for an empty image, focal lengths <= 0, a negative sigma or a
  // truncation <= 0.
  ThermalCamera(const ThermalCameraSpec& spec, const Scene& static_scene);

  const ThermalCameraSpec& spec() const { return spec_; }
  const PinholeIntrinsics& intrinsics() const { return spec_.intrinsics; }
  const Eigen::Isometry3d& T_world_sensor() const { return spec_.T_world_sensor; }
  double rate_hz() const { return spec_.rate_hz; }
  Ray pixel_ray_world(int u, int v) const { return caster_.rays().ray(index(u, v)); }

  // `surfaces`: one per shape id of the full scene (static, then moving); throws
  // std::invalid_argument when shorter. Noise: one NormalSource variate per pixel, raster order.
  ThermalImage render(const MovingShapes& moving, std::span<const Surface> surfaces,
                      std::mt19937_64& rng) const;
  ThermalImage render_noiseless(const MovingShapes& moving,
                                std::span<const Surface> surfaces) const;

 private:
  std::size_t index(int u, int v) const {
    return static_cast<std::size_t>(v) * static_cast<std::size_t>(spec_.intrinsics.width) +
           static_cast<std::size_t>(u);
  }

  ThermalCameraSpec spec_;
  FixedRayCaster caster_;
  std::vector<Label> static_labels_;
};

}  // namespace sc::sim
