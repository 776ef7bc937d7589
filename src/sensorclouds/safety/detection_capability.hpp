// From "the smallest object to detect" to a point count per sensor: how many points a sensor
// puts on an object of a given size at a given distance, after the thesis' point density
// (eq. 3.1), for a camera
//
//   density = resolution / (4 d^2 tan(hfov / 2) tan(vfov / 2))        [points per m^2]
//
// and for a laser scanner, one row of beams: width / (d * angle_increment) points across.
#pragma once

#include <cstdint>

namespace sc::safety {

/// Points per square metre on a surface facing the camera at distance d (eq. 3.1).
double camera_point_density_per_m2(double pixels, double hfov_rad, double vfov_rad,
                                   double distance_m);

struct CameraGeometry {
  double width_px = 0.0, height_px = 0.0;
  double hfov_rad = 0.0, vfov_rad = 0.0;
};

/// Points a camera puts on a square object of edge `object_m` that lies within one cluster
/// window (edge cluster_m), at the distance: density * min(object, cluster)^2.
double camera_points_on_object(const CameraGeometry& cam, double object_m, double cluster_m,
                               double distance_m);
/// Beams of a laser scanner (increment in rad) that hit an object of width `object_m`.
double laser_points_on_object(double angle_increment_rad, double object_m, double cluster_m,
                              double distance_m);

/// The fewest points a cluster may have: a camera's noise and dropout put single pixels off
/// surfaces, so three; a laser's beams are few and their ranges steady, so two adjacent beams
/// (as a safety laser scanner counts a leg).
inline constexpr std::uint32_t kCameraMinPoints = 3;
inline constexpr std::uint32_t kLaserMinPoints = 2;

/// The threshold a sensor must reach: `fraction` of the expected points (the rest may be lost
/// to dropout, noise and the object's curvature), at least `floor`; 0 expected points give
/// `floor` too (the object is too small to see at that distance: the caller reports it).
std::uint32_t min_points_for(double expected_points, double fraction = 0.5,
                             std::uint32_t floor = 3);

}  // namespace sc::safety
