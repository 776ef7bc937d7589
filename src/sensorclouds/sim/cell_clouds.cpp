#include "sensorclouds/sim/cell_clouds.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <random>

#include "sensorclouds/sim/back_projection.hpp"

namespace sc::sim {

std::vector<Eigen::Vector3f> camera_points(const RobotCell& cell, double t, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  const RgbdFrame frame = cell.render_rgbd(t, rng);
  PointsSoA p;
  back_project(frame.depth, cell.rgbd_camera().intrinsics(), p);
  std::vector<Eigen::Vector3f> out(p.size());
  for (std::size_t i = 0; i < p.size(); ++i) out[i] = {p.x[i], p.y[i], p.z[i]};
  return out;
}

std::vector<Eigen::Vector3f> start_world_points(const RobotCell& cell) {
  const Eigen::Isometry3d T = cell.rgbd_camera().T_world_sensor();
  std::vector<Eigen::Vector3f> world;
  for (const Eigen::Vector3f& p : camera_points(cell, 0.0, 1))
    world.push_back((T * p.cast<double>()).cast<float>());
  std::mt19937_64 rng(2);
  const LaserScan scan = cell.render_laser(0.0, rng);
  for (std::size_t i = 0; i < scan.size(); ++i) {
    if (!std::isfinite(scan.range_m[i])) continue;
    const Ray ray = cell.laser_scanner().beam_ray_world(static_cast<int>(i));
    world.push_back((ray.origin + ray.direction * scan.range_m[i]).cast<float>());
  }
  return world;
}

Eigen::Vector3d random_unit(std::mt19937_64& rng) {
  std::normal_distribution<double> n;
  Eigen::Vector3d v;
  do {
    v = {n(rng), n(rng), n(rng)};
  } while (v.norm() < 1e-6);
  return v.normalized();
}

}  // namespace sc::sim
