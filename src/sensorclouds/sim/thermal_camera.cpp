#include "sensorclouds/sim/thermal_camera.hpp"

#include <stdexcept>

#include "sensorclouds/sim/depth_camera.hpp"
#include "sensorclouds/sim/random.hpp"

namespace sc::sim {
namespace {

RayBundle pixel_rays(const ThermalCameraSpec& spec) {
  const PinholeIntrinsics& k = spec.intrinsics;
  if (k.width <= 0 || k.height <= 0 || !(k.fx > 0.0) || !(k.fy > 0.0)) {
    throw std::invalid_argument("sc::sim::ThermalCamera: image size and focal lengths must be > 0");
  }
  if (!(spec.noise_sigma_c >= 0.0) || !(spec.noise_truncation_sigmas > 0.0)) {
    throw std::invalid_argument(
        "sc::sim::ThermalCamera: noise needs sigma >= 0 and truncation_sigmas > 0");
  }
  // The same pinhole rays as the depth camera's.
  DepthCamera pinhole;
  pinhole.intrinsics = k;
  pinhole.T_world_sensor = spec.T_world_sensor;
  RayBundle rays;
  rays.origin = spec.T_world_sensor.translation();
  rays.pinhole = RayBundle::Pinhole{k, spec.T_world_sensor};
  rays.directions.reserve(k.pixel_count());
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      rays.directions.push_back(pinhole.pixel_ray_world(u, v).direction);
    }
  }
  return rays;
}

}  // namespace

ThermalCamera::ThermalCamera(const ThermalCameraSpec& spec, const Scene& static_scene)
    : spec_(spec), caster_(static_scene, pixel_rays(spec)) {
  for (const Shape& s : static_scene.shapes()) {
    static_labels_.push_back(s.label);
  }
}

ThermalImage ThermalCamera::render_noiseless(const MovingShapes& moving,
                                             std::span<const Surface> surfaces) const {
  const std::size_t total = static_cast<std::size_t>(moving.first_id) + moving.shapes.size();
  if (static_cast<std::size_t>(moving.first_id) != static_labels_.size() ||
      surfaces.size() < total) {
    throw std::invalid_argument(
        "sc::sim::ThermalCamera: moving ids must follow the static scene's, with one surface per "
        "shape id");
  }
  const std::size_t n = spec_.intrinsics.pixel_count();
  ThermalImage image;
  image.width = spec_.intrinsics.width;
  image.height = spec_.intrinsics.height;
  image.shape_id.resize(n);
  const std::vector<Hit>& hits = caster_.static_hits();
  for (std::size_t i = 0; i < n; ++i) {
    image.shape_id[i] = hits[i].shape_id;
  }
  std::vector<MovingHit> moved;
  caster_.cast_moving(moving, moved);
  for (const MovingHit& m : moved) {
    image.shape_id[m.ray] = m.hit.shape_id;
  }
  image.temperature_c.resize(n);
  image.label.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const ShapeId id = image.shape_id[i];
    if (id < 0) {
      image.temperature_c[i] = spec_.ambient_c;
      image.label[i] = Label::none;
      continue;
    }
    const auto s = static_cast<std::size_t>(id);
    image.temperature_c[i] = surfaces[s].temperature_c;
    image.label[i] = s < static_labels_.size() ? static_labels_[s]
                                               : moving.shapes[s - static_labels_.size()].label;
  }
  return image;
}

ThermalImage ThermalCamera::render(const MovingShapes& moving, std::span<const Surface> surfaces,
                                   std::mt19937_64& rng) const {
  ThermalImage image = render_noiseless(moving, surfaces);
  const double truncation = spec_.noise_truncation_sigmas;
  const double scale = spec_.noise_sigma_c / truncated_normal_sd(truncation);
  NormalSource normal(truncation);
  for (float& c : image.temperature_c) {
    c = static_cast<float>(c + scale * normal(rng));
  }
  return image;
}

}  // namespace sc::sim
