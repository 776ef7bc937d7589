#pragma once
// A pinhole depth camera that ray-casts a Scene, with a depth-noise and invalid-pixel model.

#include <Eigen/Geometry>
#include <numbers>
#include <random>

#include "sensorclouds/sim/depth_image.hpp"
#include "sensorclouds/sim/scene.hpp"

namespace sc::sim {

// Axial noise of structured-light / stereo depth: the disparity error is roughly constant, and
// z = f b / disparity makes the depth error grow with z^2 (Khoshelham & Elberink 2012).
// sigma_z = axial_sigma_coeff_per_m * z^2; 1.5e-3 /m gives 1.5 mm at 1 m, 6 mm at 2 m.
// The Gaussian is truncated at +-truncation_sigmas (rare far outliers would throw points
// through the walls of a closed scene) and rescaled so that its standard deviation is still
// exactly sigma_z; the bound on the noise is then truncation_sigmas / truncated_normal_sd(.)
// sigmas (3.04 for 3). Infinity: plain Gaussian.
struct DepthNoise {
  double axial_sigma_coeff_per_m = 1.5e-3;
  double truncation_sigmas = 3.0;
};

// Which pixels come back as NaN. Deterministic rules (border, range, incidence) use the true
// depth, so the set of pixels they drop does not depend on the noise draw.
struct InvalidPixels {
  int border_px = 0;                 // this many rows/columns at each image edge are invalid
  double dropout_probability = 0.0;  // each remaining pixel independently invalid
  double min_depth_m = 0.0;
  double max_depth_m = std::numeric_limits<double>::infinity();
  // Angle between the ray and the surface normal beyond which the return is lost; pi/2 = off.
  double max_incidence_rad = std::numbers::pi / 2.0;
};

struct DepthCamera {
  PinholeIntrinsics intrinsics;
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();  // optical frame
  DepthNoise noise;
  InvalidPixels invalid;

  // Renders one frame. Random effects draw from rng in raster order, whatever the scene (so the
  // same seed gives bit-identical images, and a pixel's noise does not depend on which other
  // pixels are valid): per pixel one draw for the dropout test, then one variate from a
  // NormalSource (random.hpp).
  DepthImage render(const Scene& scene, std::mt19937_64& rng) const;
  // True depth with the deterministic invalid-pixel rules only: no noise, no random dropout.
  // Both throw std::invalid_argument for an empty image, focal lengths <= 0, a truncation <= 0
  // or a dropout probability outside [0, 1].
  DepthImage render_noiseless(const Scene& scene) const;
  // The parameter checks both renders make; throws std::invalid_argument as they do.
  void validate() const;

  // World-frame ray through the centre of pixel (u, v), and the factor depth = t * z_per_t
  // that turns its length t into the sensor-frame z.
  Ray pixel_ray_world(double u, double v, double* z_per_t = nullptr) const;
};

// The deterministic invalid-pixel rules (border, range, incidence) for one pixel: the z of `hit` on
// `ray`, the ray through pixel (u, v) with depth = t * z_per_t, or NaN when the pixel does not
// return. min_cos_incidence = cos(camera.invalid.max_incidence_rad), hoisted out of pixel loops.
// render() applies exactly this to every pixel; renderers with their own ray casting reuse it.
double true_depth_or_nan(const DepthCamera& camera, const Hit& hit, const Ray& ray, double z_per_t,
                         int u, int v, double min_cos_incidence);

// The random pass of render(), in place on a noiseless image: one draw from `rng` seeds a
// counter-based stream (mix64 of seed + pixel * golden gamma) that gives each pixel its dropout
// test and its truncated normal variate (by inversion); NaN pixels stay NaN. Expects the
// parameters render() validates.
void apply_noise_and_dropout(const DepthCamera& camera, std::mt19937_64& rng, DepthImage& image);

// Optical-frame pose (x right, y down, z forward) of a camera at p_world whose forward axis has
// heading yaw_rad (about world z, from +x) and is pitched pitch_down_rad below the horizon.
// The image x axis stays horizontal (no roll). World z is up. Undefined for a pitch of +-90 deg
// (looking straight down or up), where "horizontal" has no direction.
Eigen::Isometry3d optical_pose_yaw_pitch(const Eigen::Vector3d& p_world, double yaw_rad,
                                         double pitch_down_rad);

}  // namespace sc::sim
