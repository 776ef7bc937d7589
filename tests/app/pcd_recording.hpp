// A recording of the simulated cell as a user brings one: a depth camera's frames as PCD files
// (organized, x y z in the camera's optical frame, NaN where the pixel has no return; VIEWPOINT
// the camera's true pose) and, optionally, a stamps.csv beside them. The frames are the cell's
// noiseless renders at each stamp; the arm runs its programme at full speed.
#pragma once

#include <fmt/core.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <numbers>
#include <string>
#include <vector>

#include "sensorclouds/io/pcd.hpp"
#include "sensorclouds/sim/cell.hpp"
#include "sensorclouds/sim/cell_rgbd_camera.hpp"

namespace sc::app::test {

/// A pinhole camera of `width` x `height` pixels (60 degrees across) at `p_world`, looking along
/// heading `yaw_deg` pitched `pitch_deg` below the horizon, every pixel returning.
inline sim::DepthCamera recording_camera(int width, int height, const Eigen::Vector3d& p_world,
                                         double yaw_deg, double pitch_deg) {
  constexpr double kDeg = std::numbers::pi / 180.0;
  sim::DepthCamera c;
  const double fx = 0.5 * width / std::tan(30.0 * kDeg);
  c.intrinsics = {width, height, fx, fx, 0.5 * width - 0.5, 0.5 * height - 0.5};
  c.T_world_sensor = sim::optical_pose_yaw_pitch(p_world, yaw_deg * kDeg, pitch_deg * kDeg);
  c.invalid.min_depth_m = 0.3;
  c.invalid.max_depth_m = 8.0;
  return c;
}

/// PCL's VIEWPOINT of a pose: tx ty tz qw qx qy qz.
inline io::PcdCloud::Viewpoint viewpoint_of(const Eigen::Isometry3d& T) {
  const Eigen::Quaterniond q(T.rotation());
  const Eigen::Vector3d t = T.translation();
  return {t.x(), t.y(), t.z(), q.w(), q.x(), q.y(), q.z()};
}

/// The cell's frame of `camera` at t as an organized PCD cloud in the camera's frame, its
/// VIEWPOINT the camera's pose.
inline io::PcdCloud render_cloud(const sim::RobotCell& cell, const sim::RgbdCamera& camera,
                                 double t_s) {
  const std::vector<sim::Shape> moving = cell.moving_shapes(t_s);
  const sim::RgbdFrame frame =
      camera.render_noiseless({cell.first_arm_id(), moving}, cell.surfaces());
  const sim::PinholeIntrinsics& k = camera.intrinsics();
  const std::size_t n = frame.depth.depth_m.size();
  std::vector<float> x(n), y(n), z(n);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (int v = 0; v < frame.height(); ++v) {
    for (int u = 0; u < frame.width(); ++u) {
      const std::size_t i = frame.depth.index(u, v);
      const double d = frame.depth.depth_m[i];
      const bool ok = std::isfinite(d);
      x[i] = ok ? static_cast<float>((u - k.cx) * d / k.fx) : nan;
      y[i] = ok ? static_cast<float>((v - k.cy) * d / k.fy) : nan;
      z[i] = ok ? static_cast<float>(d) : nan;
    }
  }
  io::PcdCloud cloud = io::PcdCloud::from_xyz(x, y, z);
  cloud.reshape(static_cast<std::size_t>(frame.width()), static_cast<std::size_t>(frame.height()));
  cloud.set_viewpoint(viewpoint_of(camera.T_world_sensor()));
  return cloud;
}

/// Writes one PCD file per stamp into `dir` (names[i], or frame_0000.pcd, ... when empty) and,
/// unless `csv` is empty, the stamps CSV there. Returns the files written.
inline std::vector<std::filesystem::path> write_recording(
    const std::filesystem::path& dir, const sim::RobotCell& cell, const sim::DepthCamera& camera,
    const std::vector<double>& stamps_s, const std::string& csv = "stamps.csv",
    const std::vector<std::string>& names = {}) {
  std::filesystem::create_directories(dir);
  const sim::RgbdCamera rgbd(camera, 30.0, cell.static_scene());
  std::vector<std::filesystem::path> files;
  std::string rows = "file,stamp_s\n";
  for (std::size_t i = 0; i < stamps_s.size(); ++i) {
    const std::string name = names.empty() ? fmt::format("frame_{:04}.pcd", i) : names[i];
    files.push_back(dir / name);
    io::write_pcd(files.back(), render_cloud(cell, rgbd, stamps_s[i]), io::PcdEncoding::kBinary);
    rows += fmt::format("{},{}\n", name, stamps_s[i]);
  }
  if (!csv.empty()) std::ofstream(dir / csv) << rows;
  return files;
}

}  // namespace sc::app::test
