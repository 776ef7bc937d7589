#include "sensorclouds/sim/back_projection.hpp"

#include <cmath>
#include <stdexcept>

namespace sc::sim {
namespace {

void check_sizes(const DepthImage& image, const PinholeIntrinsics& intrinsics) {
  if (image.width != intrinsics.width || image.height != intrinsics.height ||
      image.depth_m.size() != intrinsics.pixel_count()) {
    throw std::invalid_argument("sc::sim::back_project: image and intrinsics sizes differ");
  }
}

// Shared loop; labels_or_null receives labels when given.
void back_project_impl(const DepthImage& image, const PinholeIntrinsics& intrinsics,
                       PointsSoA& out_sensor, std::vector<Label>* labels_or_null) {
  check_sizes(image, intrinsics);
  out_sensor.clear();
  out_sensor.reserve(image.valid_count());
  if (labels_or_null) {
    labels_or_null->clear();
  }
  const double inv_fx = 1.0 / intrinsics.fx;
  const double inv_fy = 1.0 / intrinsics.fy;
  for (int v = 0; v < image.height; ++v) {
    const double y_per_z = (v - intrinsics.cy) * inv_fy;
    for (int u = 0; u < image.width; ++u) {
      const std::size_t i = image.index(u, v);
      const float z = image.depth_m[i];
      if (!std::isfinite(z)) {
        continue;
      }
      const double x_per_z = (u - intrinsics.cx) * inv_fx;
      out_sensor.push_back(static_cast<float>(x_per_z * z), static_cast<float>(y_per_z * z), z);
      if (labels_or_null) {
        labels_or_null->push_back(image.label[i]);
      }
    }
  }
}

}  // namespace

void back_project(const DepthImage& image, const PinholeIntrinsics& intrinsics,
                  PointsSoA& out_sensor) {
  back_project_impl(image, intrinsics, out_sensor, nullptr);
}

void back_project(const DepthImage& image, const PinholeIntrinsics& intrinsics,
                  PointsSoA& out_sensor, std::vector<Label>& out_labels) {
  back_project_impl(image, intrinsics, out_sensor, &out_labels);
}

}  // namespace sc::sim
