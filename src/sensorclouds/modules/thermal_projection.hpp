// The paper's multi-modal example: a thermal image projected onto the voxels the geometric
// sensors built. Each voxel visible from the thermal camera gets the temperature of the pixel
// it projects to; voxels hidden behind nearer ones (or outside the image) get none (NaN).
#pragma once

#include <string_view>

#include "sensorclouds/core/contract.hpp"
#include "sensorclouds/core/intrinsics.hpp"
#include "sensorclouds/core/module.hpp"
#include "sensorclouds/core/projection_node.hpp"

namespace sc {

struct ThermalProjection {
  static constexpr std::string_view name = "thermal_projection";
  using contract = Contract<DataIn<"temperature", float>, ModelIn<"x", float>, ModelIn<"y", float>,
                            ModelIn<"z", float>, ModelOut<"temperature", float>>;

  PinholeIntrinsics intrinsics;
  /// A voxel farther than the nearest voxel at its pixel by more than this is hidden.
  float occlusion_margin_m = 0.05f;
  template <class View, class Pixel>
  void operator()(View& v, const Pixel& px) const {
    v.template write<"temperature">(px.template read<"temperature">());
  }
};

}  // namespace sc
