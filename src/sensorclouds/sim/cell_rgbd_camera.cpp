#include "sensorclouds/sim/cell_rgbd_camera.hpp"

#include <cmath>
#include <stdexcept>

namespace sc::sim {
namespace {

RayBundle pixel_rays(const DepthCamera& camera) {
  camera.validate();
  const PinholeIntrinsics& k = camera.intrinsics;
  RayBundle rays;
  rays.origin = camera.T_world_sensor.translation();
  rays.pinhole = RayBundle::Pinhole{k, camera.T_world_sensor};
  rays.directions.reserve(k.pixel_count());
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      rays.directions.push_back(camera.pixel_ray_world(u, v).direction);
    }
  }
  return rays;
}

// Labels of every shape id of the full scene.
void fill_labels(const std::vector<Label>& static_labels, const MovingShapes& moving,
                 std::size_t surface_count, std::vector<Label>& labels) {
  const std::size_t total = static_cast<std::size_t>(moving.first_id) + moving.shapes.size();
  if (static_cast<std::size_t>(moving.first_id) != static_labels.size() || surface_count < total) {
    throw std::invalid_argument(
        "sc::sim::RgbdCamera: moving ids must follow the static scene's, with one surface per "
        "shape id");
  }
  labels.assign(static_labels.begin(), static_labels.end());
  for (const Shape& s : moving.shapes) {
    labels.push_back(s.label);
  }
}

}  // namespace

RgbdCamera::RgbdCamera(const DepthCamera& camera, double rate_hz, const Scene& static_scene)
    : camera_(camera),
      rate_hz_(rate_hz),
      min_cos_incidence_(std::cos(camera.invalid.max_incidence_rad)),
      caster_(static_scene, pixel_rays(camera)) {
  const PinholeIntrinsics& k = camera_.intrinsics;
  static_depth_m_.resize(k.pixel_count());
  static_shape_id_.resize(k.pixel_count());
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const std::size_t i = static_cast<std::size_t>(v) * static_cast<std::size_t>(k.width) + u;
      double z_per_t = 0.0;
      const Ray ray = camera_.pixel_ray_world(u, v, &z_per_t);
      const Hit& hit = caster_.static_hits()[i];
      static_depth_m_[i] = static_cast<float>(
          true_depth_or_nan(camera_, hit, ray, z_per_t, u, v, min_cos_incidence_));
      static_shape_id_[i] = hit.shape_id;
    }
  }
  for (const Shape& s : static_scene.shapes()) {
    static_labels_.push_back(s.label);
  }
}

RgbdFrame RgbdCamera::render_noiseless(const MovingShapes& moving,
                                       std::span<const Surface> surfaces) const {
  RgbdFrame frame;
  render_noiseless(moving, surfaces, frame);
  return frame;
}

RgbdFrame RgbdCamera::render(const MovingShapes& moving, std::span<const Surface> surfaces,
                             std::mt19937_64& rng) const {
  RgbdFrame frame;
  render(moving, surfaces, rng, frame);
  return frame;
}

void RgbdCamera::render(const MovingShapes& moving, std::span<const Surface> surfaces,
                        std::mt19937_64& rng, RgbdFrame& out) const {
  render_noiseless(moving, surfaces, out);
  apply_noise_and_dropout(camera_, rng, out.depth);
}

void RgbdCamera::render_noiseless(const MovingShapes& moving, std::span<const Surface> surfaces,
                                  RgbdFrame& frame) const {
  fill_labels(static_labels_, moving, surfaces.size(), labels_);
  const std::vector<Label>& labels = labels_;
  const PinholeIntrinsics& k = camera_.intrinsics;
  frame.depth.width = k.width;
  frame.depth.height = k.height;
  frame.depth.depth_m.assign(static_depth_m_.begin(), static_depth_m_.end());
  frame.shape_id.assign(static_shape_id_.begin(), static_shape_id_.end());
  std::vector<MovingHit>& moved = moved_;
  caster_.cast_moving(moving, moved);
  for (const MovingHit& m : moved) {
    const int u = static_cast<int>(m.ray % static_cast<std::uint32_t>(k.width));
    const int v = static_cast<int>(m.ray / static_cast<std::uint32_t>(k.width));
    double z_per_t = 0.0;
    const Ray ray = camera_.pixel_ray_world(u, v, &z_per_t);
    frame.depth.depth_m[m.ray] = static_cast<float>(
        true_depth_or_nan(camera_, m.hit, ray, z_per_t, u, v, min_cos_incidence_));
    frame.shape_id[m.ray] = m.hit.shape_id;
  }
  const std::size_t n = k.pixel_count();
  frame.depth.label.resize(n);
  frame.rgb.resize(3 * n);
  for (std::size_t i = 0; i < n; ++i) {
    const ShapeId id = frame.shape_id[i];
    if (id < 0) {
      frame.depth.label[i] = Label::none;
      frame.rgb[3 * i] = frame.rgb[3 * i + 1] = frame.rgb[3 * i + 2] = 0.0f;
      continue;
    }
    const auto s = static_cast<std::size_t>(id);
    frame.depth.label[i] = labels[s];
    const std::array<float, 3>& rgb = surfaces[s].rgb;
    frame.rgb[3 * i] = rgb[0];
    frame.rgb[3 * i + 1] = rgb[1];
    frame.rgb[3 * i + 2] = rgb[2];
  }
}

}  // namespace sc::sim
