#include "sensorclouds/sim/depth_camera.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <span>
#include <stdexcept>
#include <vector>

#include "sensorclouds/sim/frustum.hpp"
#include "sensorclouds/sim/random.hpp"

namespace sc::sim {
namespace {

constexpr float kInvalid = std::numeric_limits<float>::quiet_NaN();

bool in_border(const PinholeIntrinsics& k, int border_px, int u, int v) {
  return u < border_px || v < border_px || u >= k.width - border_px || v >= k.height - border_px;
}

// The deterministic part of the sensor model for one pixel, traced with the scene's candidates.
double cast_true_depth_or_nan(const DepthCamera& camera, const Scene& scene,
                              std::span<const ShapeId> candidates, int u, int v,
                              double min_cos_incidence, Label& label_out) {
  double z_per_t = 0.0;
  const Ray ray = camera.pixel_ray_world(u, v, &z_per_t);
  const Hit hit = scene.cast(ray, candidates);
  label_out = hit.label;
  return true_depth_or_nan(camera, hit, ray, z_per_t, u, v, min_cos_incidence);
}

// Pixels are ray-cast in square tiles: camera rays are coherent, so culling the scene once
// against each tile's pyramid of rays leaves only a handful of candidate shapes per pixel.
constexpr int kTilePx = 16;

// World-frame pyramid of the rays through the centres of pixels [u0, u1] x [v0, v1].
Frustum tile_frustum(const DepthCamera& camera, int u0, int v0, int u1, int v1) {
  const PinholeIntrinsics& k = camera.intrinsics;
  const auto corner = [&](int u, int v) -> Eigen::Vector3d {
    return camera.T_world_sensor.linear() *
           Eigen::Vector3d((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
  };
  return frustum_through(camera.T_world_sensor.translation(),
                         {corner(u0, v0), corner(u1, v0), corner(u1, v1), corner(u0, v1)});
}

// Deterministic pass: true depth (or NaN) and label of every pixel.
void cast_all_pixels(const DepthCamera& camera, const Scene& scene, DepthImage& image) {
  const PinholeIntrinsics& k = camera.intrinsics;
  const double min_cos_incidence = std::cos(camera.invalid.max_incidence_rad);
  std::vector<ShapeId> candidates;
  for (int v0 = 0; v0 < k.height; v0 += kTilePx) {
    const int v1 = std::min(v0 + kTilePx, k.height) - 1;
    for (int u0 = 0; u0 < k.width; u0 += kTilePx) {
      const int u1 = std::min(u0 + kTilePx, k.width) - 1;
      scene.collect_candidates(tile_frustum(camera, u0, v0, u1, v1), candidates);
      for (int v = v0; v <= v1; ++v) {
        for (int u = u0; u <= u1; ++u) {
          const std::size_t i = image.index(u, v);
          image.depth_m[i] = static_cast<float>(cast_true_depth_or_nan(
              camera, scene, candidates, u, v, min_cos_incidence, image.label[i]));
        }
      }
    }
  }
}

DepthImage blank_image(const PinholeIntrinsics& k) {
  DepthImage image;
  image.width = k.width;
  image.height = k.height;
  image.depth_m.assign(k.pixel_count(), kInvalid);
  image.label.assign(k.pixel_count(), Label::none);
  return image;
}

}  // namespace

double true_depth_or_nan(const DepthCamera& camera, const Hit& hit, const Ray& ray, double z_per_t,
                         int u, int v, double min_cos_incidence) {
  const InvalidPixels& rules = camera.invalid;
  if (!hit || in_border(camera.intrinsics, rules.border_px, u, v)) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  const double z_m = hit.t * z_per_t;
  const double cos_incidence = std::abs(hit.normal.dot(ray.direction));
  if (z_m < rules.min_depth_m || z_m > rules.max_depth_m || cos_incidence < min_cos_incidence) {
    return std::numeric_limits<double>::quiet_NaN();
  }
  return z_m;
}

// Draws happen whether or not a pixel is valid, so pixel i's noise never depends on which other
// pixels returned.
void apply_noise_and_dropout(const DepthCamera& camera, std::mt19937_64& rng, DepthImage& image) {
  const double dropout = camera.invalid.dropout_probability;
  const double truncation = camera.noise.truncation_sigmas;
  // sigma_coeff / sd of the truncated unit normal: restores the requested standard deviation.
  const double scale = camera.noise.axial_sigma_coeff_per_m / truncated_normal_sd(truncation);
  // The truncated normal by inversion: a uniform mapped into [Phi(-k), Phi(k)], then Phi^-1.
  const double p_lo = std::isfinite(truncation) ? 0.5 * std::erfc(truncation / std::sqrt(2.0))
                                                : 0.0;
  const double p_span = 1.0 - 2.0 * p_lo;
  // Dropout when the word's top 32 bits fall below p * 2^32 (p = 1 drops every pixel).
  const double drop_threshold = dropout * 0x1.0p32;
  const std::uint64_t seed = rng();
  const std::size_t n = image.depth_m.size();
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint64_t word = mix64(seed + (i + 1) * kGoldenGamma);
    const bool dropped = static_cast<double>(word >> 32) < drop_threshold;
    // The low 32 bits as a uniform in (0, 1), never 0 or 1.
    const double u = (static_cast<double>(word & 0xffffffffu) + 0.5) * 0x1.0p-32;
    const double z_m = image.depth_m[i];  // NaN stays NaN
    const double noise = normal_quantile(p_lo + u * p_span);
    image.depth_m[i] = dropped ? kInvalid : static_cast<float>(z_m + scale * z_m * z_m * noise);
  }
}

Ray DepthCamera::pixel_ray_world(double u, double v, double* z_per_t) const {
  // Inverse pinhole: the pixel's ray in the sensor frame is ((u - cx)/fx, (v - cy)/fy, 1).
  const Eigen::Vector3d d_sensor((u - intrinsics.cx) / intrinsics.fx,
                                 (v - intrinsics.cy) / intrinsics.fy, 1.0);
  const double norm = d_sensor.norm();
  if (z_per_t) {
    *z_per_t = 1.0 / norm;  // z component of the unit direction
  }
  Ray ray;
  ray.origin = T_world_sensor.translation();
  ray.direction = T_world_sensor.linear() * (d_sensor / norm);
  return ray;
}

// Parameters that would make rendering meaningless or, for the truncation, loop forever.
void DepthCamera::validate() const {
  const DepthCamera& camera = *this;
  const PinholeIntrinsics& k = camera.intrinsics;
  if (k.width <= 0 || k.height <= 0 || !(k.fx > 0.0) || !(k.fy > 0.0)) {
    throw std::invalid_argument("sc::sim::DepthCamera: image size and focal lengths must be > 0");
  }
  if (!(camera.noise.truncation_sigmas > 0.0) || !(camera.noise.axial_sigma_coeff_per_m >= 0.0)) {
    throw std::invalid_argument(
        "sc::sim::DepthCamera: noise needs truncation_sigmas > 0 and a sigma coefficient >= 0");
  }
  const double p = camera.invalid.dropout_probability;
  if (!(p >= 0.0 && p <= 1.0)) {
    throw std::invalid_argument("sc::sim::DepthCamera: dropout_probability must be in [0, 1]");
  }
}

DepthImage DepthCamera::render(const Scene& scene, std::mt19937_64& rng) const {
  validate();
  DepthImage image = blank_image(intrinsics);
  cast_all_pixels(*this, scene, image);
  apply_noise_and_dropout(*this, rng, image);
  return image;
}

DepthImage DepthCamera::render_noiseless(const Scene& scene) const {
  validate();
  DepthImage image = blank_image(intrinsics);
  cast_all_pixels(*this, scene, image);
  return image;
}

Eigen::Isometry3d optical_pose_yaw_pitch(const Eigen::Vector3d& p_world, double yaw_rad,
                                         double pitch_down_rad) {
  const Eigen::Vector3d up_world = Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d z_fwd(std::cos(pitch_down_rad) * std::cos(yaw_rad),
                              std::cos(pitch_down_rad) * std::sin(yaw_rad),
                              -std::sin(pitch_down_rad));
  // forward x up points right for a right-handed world; down = forward x right completes the
  // right-handed optical triad (x right, y down, z forward).
  const Eigen::Vector3d x_right = z_fwd.cross(up_world).normalized();
  const Eigen::Vector3d y_down = z_fwd.cross(x_right);
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
  T_world_sensor.linear().col(0) = x_right;
  T_world_sensor.linear().col(1) = y_down;
  T_world_sensor.linear().col(2) = z_fwd;
  T_world_sensor.translation() = p_world;
  return T_world_sensor;
}

}  // namespace sc::sim
