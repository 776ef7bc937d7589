#include "sensorclouds/ros2/convert.hpp"

#include <fmt/format.h>

#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

namespace sc::ros2 {

namespace {
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
std::string_view text(const char* s) {
  return s != nullptr ? s : "";
}
}  // namespace

LaserGeometry laser_geometry(const LaserScan& scan) {
  if (!std::isfinite(scan.angle_min) || !std::isfinite(scan.angle_increment) ||
      scan.angle_increment == 0.0f)
    throw MessageError(
        fmt::format("LaserScan: angle_min {} and angle_increment {} do not "
                    "place its beams",
                    scan.angle_min, scan.angle_increment));
  if (!(scan.range_min >= 0.0f) || !(scan.range_max > scan.range_min))
    throw MessageError(fmt::format("LaserScan: range_min {} and range_max {} are no range",
                                   scan.range_min, scan.range_max));
  if (scan.intensities._length != 0 && scan.intensities._length != scan.ranges._length)
    throw MessageError(fmt::format("LaserScan: {} intensities for {} ranges",
                                   scan.intensities._length, scan.ranges._length));
  return {scan.angle_min, scan.angle_increment, scan.ranges._length, scan.range_min,
          scan.range_max};
}

void to_frame(const LaserScan& scan, OwnedFrame& frame) {
  laser_geometry(scan);
  static const FieldDecl kRange[] = {{"range", FieldType::f32}};
  frame.reshape(kRange, scan.ranges._length);
  float* out = frame.column<float>("range");
  for (std::uint32_t i = 0; i < scan.ranges._length; ++i) {
    const float r = scan.ranges._buffer[i];
    out[i] = std::isfinite(r) && r >= scan.range_min && r <= scan.range_max ? r : kNaN;
  }
  frame.width = scan.ranges._length;
  frame.height = 1;
  frame.stamp_s = seconds(scan.header.stamp);
}

ImageScale depth_scale(std::string_view encoding) {
  if (encoding == "16UC1" || encoding == "mono16") return {0.001, 0.0, true};
  if (encoding == "32FC1") return {1.0, 0.0, true};
  throw MessageError(fmt::format(
      "Image: a depth image's encoding is 16UC1, mono16 (mm) or 32FC1 (m), not '{}'", encoding));
}

void to_frame(const Image& image, std::string_view field, const ImageScale& scale,
              OwnedFrame& frame) {
  const std::string_view encoding = text(image.encoding);
  std::size_t bytes = 0;
  if (encoding == "16UC1" || encoding == "mono16") {
    bytes = 2;
  } else if (encoding == "32FC1") {
    bytes = 4;
  } else {
    throw MessageError(fmt::format(
        "Image: encoding '{}' is not one SensorClouds reads (16UC1, mono16, 32FC1)", encoding));
  }
  if (image.step < std::uint64_t{image.width} * bytes)
    throw MessageError(fmt::format("Image: step {} is less than width {} x {} bytes", image.step,
                                   image.width, bytes));
  const std::uint64_t needed = std::uint64_t{image.step} * image.height;
  if (image.data._length != needed)
    throw MessageError(fmt::format("Image: {} bytes of data, but height {} x step {} is {}",
                                   image.data._length, image.height, image.step, needed));
  if (image.is_bigendian > 1)
    throw MessageError(fmt::format("Image: is_bigendian is {}", image.is_bigendian));
  const bool swap = (image.is_bigendian != 0) == (std::endian::native == std::endian::little);
  const FieldDecl decl[] = {{std::string(field), FieldType::f32}};
  frame.reshape(decl, std::size_t{image.width} * image.height);
  float* out = reinterpret_cast<float*>(frame.data(field));
  for (std::uint32_t r = 0; r < image.height; ++r) {
    const std::uint8_t* row = image.data._buffer + std::size_t{r} * image.step;
    for (std::uint32_t c = 0; c < image.width; ++c) {
      double v = 0.0;
      if (bytes == 2) {
        std::uint16_t u;
        std::memcpy(&u, row + 2 * std::size_t{c}, 2);
        if (swap) u = byte_swapped(u);
        v = u;
      } else {
        std::uint32_t u;
        std::memcpy(&u, row + 4 * std::size_t{c}, 4);
        if (swap) u = byte_swapped(u);
        v = std::bit_cast<float>(u);
      }
      const bool invalid = !std::isfinite(v) || (scale.zero_is_invalid && v == 0.0);
      out[std::size_t{r} * image.width + c] =
          invalid ? kNaN : static_cast<float>(v * scale.scale + scale.offset);
    }
  }
  frame.width = image.width;
  frame.height = image.height;
  frame.stamp_s = seconds(image.header.stamp);
}

PinholeIntrinsics intrinsics(const CameraInfo& info) {
  PinholeIntrinsics k{info.width, info.height, info.k[0], info.k[4], info.k[2], info.k[5]};
  if (!k.valid() || !std::isfinite(k.cx) || !std::isfinite(k.cy))
    throw MessageError(
        fmt::format("CameraInfo: {} x {} with fx {} fy {} (K[0], K[4]) is no pinhole camera",
                    info.width, info.height, info.k[0], info.k[4]));
  return k;
}

std::vector<double> joint_positions(const JointState& state, std::span<const std::string> joints) {
  if (state.position._length != state.name._length)
    throw MessageError(fmt::format("JointState: {} positions for {} names", state.position._length,
                                   state.name._length));
  std::vector<double> q;
  q.reserve(joints.size());
  for (const std::string& j : joints) {
    std::uint32_t i = 0;
    while (i < state.name._length && text(state.name._buffer[i]) != j) ++i;
    if (i == state.name._length) throw MessageError(fmt::format("JointState: no joint '{}'", j));
    q.push_back(state.position._buffer[i]);
  }
  return q;
}

Eigen::Isometry3d to_isometry(const geometry_msgs_msg_dds__Transform_& t) {
  const Eigen::Quaterniond q(t.rotation.w, t.rotation.x, t.rotation.y, t.rotation.z);
  const Eigen::Vector3d p(t.translation.x, t.translation.y, t.translation.z);
  if (!p.allFinite() || !q.coeffs().allFinite() || q.norm() < 1e-6)
    throw MessageError(
        "Transform: a translation or rotation that is not finite, or a zero "
        "quaternion");
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = q.normalized().toRotationMatrix();
  pose.translation() = p;
  return pose;
}

geometry_msgs_msg_dds__Transform_ to_transform(const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(pose.linear());
  const Eigen::Vector3d p = pose.translation();
  return {{p.x(), p.y(), p.z()}, {q.x(), q.y(), q.z(), q.w()}};
}

std::optional<Eigen::Isometry3d> find_transform(const TFMessage& tf, std::string_view parent,
                                                std::string_view child) {
  for (std::uint32_t i = 0; i < tf.transforms._length; ++i) {
    const TransformStamped& t = tf.transforms._buffer[i];
    if (text(t.header.frame_id) == parent && text(t.child_frame_id) == child)
      return to_isometry(t.transform);
  }
  return std::nullopt;
}

}  // namespace sc::ros2
