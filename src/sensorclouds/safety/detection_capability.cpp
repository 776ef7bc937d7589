#include "sensorclouds/safety/detection_capability.hpp"

#include <algorithm>
#include <cmath>

namespace sc::safety {

double camera_point_density_per_m2(double pixels, double hfov_rad, double vfov_rad,
                                   double distance_m) {
  return pixels /
         (4.0 * distance_m * distance_m * std::tan(hfov_rad / 2.0) * std::tan(vfov_rad / 2.0));
}

double camera_points_on_object(const CameraGeometry& cam, double object_m, double cluster_m,
                               double distance_m) {
  const double side = std::min(object_m, cluster_m);
  return camera_point_density_per_m2(cam.width_px * cam.height_px, cam.hfov_rad, cam.vfov_rad,
                                     distance_m) *
         side * side;
}

double laser_points_on_object(double angle_increment_rad, double object_m, double cluster_m,
                              double distance_m) {
  return std::min(object_m, cluster_m) / (distance_m * angle_increment_rad);
}

std::uint32_t min_points_for(double expected_points, double fraction, std::uint32_t floor) {
  if (!(expected_points > 0.0) || !std::isfinite(expected_points)) return floor;
  return std::max(floor, static_cast<std::uint32_t>(std::floor(expected_points * fraction)));
}

}  // namespace sc::safety
