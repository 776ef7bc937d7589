// Depth images into the model: each valid pixel back-projected with the camera's pinhole
// intrinsics (z along the optical axis), then moved into the world by the device's pose.
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <string>
#include <string_view>

#include "sensorclouds/core/contract.hpp"
#include "sensorclouds/core/intrinsics.hpp"
#include "sensorclouds/core/module.hpp"
#include "sensorclouds/core/view.hpp"

namespace sc {

/// The sensor-frame point of pixel `index` of a row-major image at depth z. The row comes from
/// a float product, exact for images below 2^24 pixels since (i + 0.5) / w never lies within
/// 0.5 / w of an integer.
struct BackProjection {
  float inv_fx = 0.0f, inv_fy = 0.0f, cx = 0.0f, cy = 0.0f, width = 1.0f, inv_width = 1.0f;

  BackProjection() = default;
  explicit BackProjection(const PinholeIntrinsics& k)
      : inv_fx(static_cast<float>(1.0 / k.fx)),
        inv_fy(static_cast<float>(1.0 / k.fy)),
        cx(static_cast<float>(k.cx)),
        cy(static_cast<float>(k.cy)),
        width(static_cast<float>(k.width)),
        inv_width(static_cast<float>(1.0 / k.width)) {}

  Eigen::Vector3f operator()(std::size_t index, float z) const {
    // Through int32 (images stay far below 2^31 pixels): int32 -> float vectorises, and size_t
    // -> float does not on baseline x86-64.
    const auto i = static_cast<float>(static_cast<std::int32_t>(index));
    // Truncation is the floor here (the product is positive), and converts without a branch.
    const auto v = static_cast<float>(static_cast<std::int32_t>((i + 0.5f) * inv_width));
    const float u = i - v * width;
    return {(u - cx) * z * inv_fx, (v - cy) * z * inv_fy, z};
  }
};

/// "depth" (f32, metres along z, NaN or <= 0 invalid) into x, y, z, and a 1 into "points" (a
/// Count aggregator there gives the points per voxel, which density filters read).
struct DepthImageInserter {
  static constexpr std::string_view name = "depth_image";
  using contract = Contract<DataIn<"depth", float>, ModelOut<"x", float>, ModelOut<"y", float>,
                            ModelOut<"z", float>, ModelOut<"points", std::uint8_t>>;

  BackProjection projection;
  float min_depth_m = 0.0f;  // pixels nearer (or invalid) are not placed
  float max_depth_m = 1e9f;
  std::string points_field = "points";  // e.g. "points_rgbd": a count of this sensor's alone

  Bindings bindings() const { return {{"points", points_field}}; }

  DepthImageInserter() = default;
  explicit DepthImageInserter(const PinholeIntrinsics& k, float min_depth = 0.0f,
                              float max_depth = 1e9f)
      : projection(k), min_depth_m(min_depth), max_depth_m(max_depth) {}

  template <class In, class Out>
  void operator()(const In& in, Out& out, const InsertContext& ctx) const {
    const float z = in.template read<"depth">();
    const Eigen::Vector3f p = ctx.R_world_sensor * projection(in.index(), z) + ctx.t_world_sensor;
    out.place(p);  // a NaN depth is dropped as not finite
    out.drop_if((z == z) & !((z > min_depth_m) & (z <= max_depth_m)));
    out.template write<"x">(p.x());
    out.template write<"y">(p.y());
    out.template write<"z">(p.z());
    out.template write<"points">(std::uint8_t{1});
  }
};

/// An RGB-D camera: depth as DepthImageInserter, and the pixel's colour ("rgb", three floats in
/// [0, 1]) into a colour field.
struct RgbdInserter : DepthImageInserter {
  static constexpr std::string_view name = "rgbd";
  using contract = Contract<DataIn<"depth", float>, DataIn<"rgb", Vec3f>, ModelOut<"x", float>,
                            ModelOut<"y", float>, ModelOut<"z", float>, ModelOut<"color", Vec3f>,
                            ModelOut<"points", std::uint8_t>>;

  using DepthImageInserter::DepthImageInserter;

  template <class In, class Out>
  void operator()(const In& in, Out& out, const InsertContext& ctx) const {
    DepthImageInserter::operator()(in, out, ctx);
    out.template write<"color">(in.template read<"rgb">());
  }
};

}  // namespace sc
