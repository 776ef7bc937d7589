// The other sensor messages and frames: laser scans, depth and thermal images with their
// camera info, joint states, transforms. Each checks that the message agrees with itself and
// throws MessageError saying where it does not.
#pragma once

#include <Eigen/Geometry>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "sensorclouds/core/frame_buffer.hpp"
#include "sensorclouds/core/intrinsics.hpp"
#include "sensorclouds/ros2/messages.hpp"
#include "sensorclouds/ros2/point_cloud2.hpp"

namespace sc::ros2 {

/// The scan's geometry (beam i at angle_min + i * angle_increment).
LaserGeometry laser_geometry(const LaserScan& scan);
/// A laser_scan frame: "range" (f32, m), NaN where the range is not finite or outside
/// [range_min, range_max] (ROS's "no return").
void to_frame(const LaserScan& scan, OwnedFrame& frame);

/// How an image's pixel values become a field: value * scale + offset. Depth images: 16UC1 and
/// mono16 in millimetres (scale 0.001), 32FC1 in metres; 0 and non-finite values are "no
/// depth" (NaN). Thermal images: mono16 (often centikelvin: scale 0.01, offset -273.15) or
/// 32FC1 in degrees Celsius.
struct ImageScale {
  double scale = 1.0;
  double offset = 0.0;
  bool zero_is_invalid = false;  // depth: 0 means no measurement
};
/// The scale ROS's conventions give a depth image of this encoding (REP 118).
ImageScale depth_scale(std::string_view encoding);
/// An image frame with one f32 field (`field`), width x height, row-major.
void to_frame(const Image& image, std::string_view field, const ImageScale& scale,
              OwnedFrame& frame);

/// Pinhole intrinsics from K (fx, fy, cx, cy) and the image size.
PinholeIntrinsics intrinsics(const CameraInfo& info);

/// The positions of `joints` (in their order) from a joint state that names them in any order;
/// MessageError names a missing joint or a position count that is not the name count.
std::vector<double> joint_positions(const JointState& state, std::span<const std::string> joints);

/// A transform as an isometry (the quaternion normalised; MessageError if it is zero or not
/// finite).
Eigen::Isometry3d to_isometry(const geometry_msgs_msg_dds__Transform_& t);
geometry_msgs_msg_dds__Transform_ to_transform(const Eigen::Isometry3d& pose);
/// The transform from `parent` to `child` in a TFMessage, if it holds one.
std::optional<Eigen::Isometry3d> find_transform(const TFMessage& tf, std::string_view parent,
                                                std::string_view child);

}  // namespace sc::ros2
