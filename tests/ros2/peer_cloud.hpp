// The transport tests' cloud: point i of message m has x = i * 0.001, y = m, z = -(i % 977),
// intensity = (i * 7 + m) % 256 (u8), so a reader checks every value without the sender.
#pragma once

#include <cstdint>
#include <vector>

#include "sensorclouds/ros2/point_cloud2.hpp"

namespace sc::test {

struct PeerCloud {
  explicit PeerCloud(std::size_t points) : x(points), y(points), z(points), intensity(points) {}
  void fill(std::uint32_t m) {
    for (std::size_t i = 0; i < x.size(); ++i) {
      x[i] = static_cast<float>(static_cast<double>(i) * 0.001);
      y[i] = static_cast<float>(m);
      z[i] = -static_cast<float>(i % 977);
      intensity[i] = static_cast<std::uint8_t>((i * 7 + m) % 256);
    }
    const FrameColumn cols[] = {{"x", FieldType::f32, x.data()},
                                {"y", FieldType::f32, y.data()},
                                {"z", FieldType::f32, z.data()},
                                {"intensity", FieldType::u8, intensity.data()}};
    msg = {};
    ros2::pack(cols, x.size(), buffer, msg);
    msg.header.stamp = {static_cast<std::int32_t>(m), 0};
    msg.header.frame_id = const_cast<char*>("peer");
  }
  /// Whether a frame holds message m's points exactly.
  static bool matches(const OwnedFrame& f, std::uint32_t m) {
    const auto* fx = reinterpret_cast<const float*>(f.data("x"));
    const auto* fy = reinterpret_cast<const float*>(f.data("y"));
    const auto* fz = reinterpret_cast<const float*>(f.data("z"));
    const auto* fi = reinterpret_cast<const std::uint8_t*>(f.data("intensity"));
    if (fx == nullptr || fy == nullptr || fz == nullptr || fi == nullptr) return false;
    for (std::size_t i = 0; i < f.count(); ++i) {
      if (fx[i] != static_cast<float>(static_cast<double>(i) * 0.001) ||
          fy[i] != static_cast<float>(m) || fz[i] != -static_cast<float>(i % 977) ||
          fi[i] != (i * 7 + m) % 256)
        return false;
    }
    return true;
  }
  std::vector<float> x, y, z;
  std::vector<std::uint8_t> intensity;
  ros2::CloudBuffer buffer;
  ros2::PointCloud2 msg{};
};

}  // namespace sc::test
