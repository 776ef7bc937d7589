#include "sensorclouds/sim/bench_scene.hpp"

#include <numbers>
#include <random>

#include "sensorclouds/sim/back_projection.hpp"
#include "sensorclouds/sim/props.hpp"

namespace sc::sim {
namespace {

constexpr double kDegToRad = std::numbers::pi / 180.0;

Eigen::Isometry3d planar_pose(double x_m, double y_m, double yaw_rad) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(x_m, y_m, 0.0);
  T.linear() = Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

// Renders one frame and back-projects every valid pixel.
BenchCloud render_full(std::uint64_t seed) {
  const Scene scene = make_bench_scene();
  const DepthCamera camera = make_bench_camera();
  std::mt19937_64 rng(seed);
  const DepthImage image = camera.render(scene, rng);
  PointsSoA p_sensor;
  BenchCloud cloud;
  back_project(image, camera.intrinsics, p_sensor, cloud.label);
  cloud.x = std::move(p_sensor.x);
  cloud.y = std::move(p_sensor.y);
  cloud.z = std::move(p_sensor.z);
  cloud.T_world_sensor = camera.T_world_sensor;
  return cloud;
}

}  // namespace

Scene make_bench_scene() {
  Scene scene(make_cell(CellSpec{}));
  // Table a little beyond the cell centre along the line of sight, turned so its edges are not
  // aligned with the image axes (exercises the oriented box).
  scene.add(make_table(planar_pose(0.35, 0.25, 20.0 * kDegToRad), TableSpec{}));
  // Person to the right of the line of sight, near enough (about 2.2 m) that the whole body,
  // head included, is inside the 49-degree vertical field of view; facing the table.
  scene.add(make_standing_person(planar_pose(-0.55, -1.45, 100.0 * kDegToRad), PersonSpec{}));
  return scene;
}

DepthCamera make_bench_camera() {
  DepthCamera camera;
  camera.intrinsics = {640, 480, 525.0, 525.0, 319.5, 239.5};
  camera.T_world_sensor =
      optical_pose_yaw_pitch({-2.6, -2.6, 2.0}, 45.0 * kDegToRad, 30.0 * kDegToRad);
  camera.noise.axial_sigma_coeff_per_m = 1.5e-3;
  camera.noise.truncation_sigmas = 3.0;
  camera.invalid.border_px = 4;
  camera.invalid.dropout_probability = 0.02;
  camera.invalid.min_depth_m = 0.3;
  // The far corner of the cell is 7.85 m deep, where sigma is 92 mm. Beyond 7.5 m (the last
  // 2.5 % of pixels) noise of up to 3.04 sigma along the ray could carry a wall point out of the
  // [-3.2, 3.2] m cube the benchmark promises; within it the worst case stays at 3.19 m.
  camera.invalid.max_depth_m = 7.5;
  camera.invalid.max_incidence_rad = 85.0 * kDegToRad;
  return camera;
}

BenchCloud make_bench_cloud(std::size_t points, std::uint64_t seed) {
  BenchCloud full = render_full(seed);
  const std::vector<std::size_t> keep = regular_stride_indices(full.size(), points);
  BenchCloud cloud;
  cloud.x = gather(full.x, keep);
  cloud.y = gather(full.y, keep);
  cloud.z = gather(full.z, keep);
  cloud.label = gather(full.label, keep);
  cloud.T_world_sensor = full.T_world_sensor;
  return cloud;
}

BenchCloud make_bench_cloud_full(std::uint64_t seed) {
  return render_full(seed);
}

PointsSoA to_world(const BenchCloud& cloud) {
  return transform_points(cloud.T_world_sensor, PointsSoA{cloud.x, cloud.y, cloud.z});
}

}  // namespace sc::sim
