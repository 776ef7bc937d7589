// Marks the voxels whose field lies in [lo, hi]: the paper's ThermalFilter (36.1-37.2 degC on a
// temperature field) is one instance.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "sensorclouds/core/module.hpp"

namespace sc {

struct RangeFilter {
  static constexpr std::string_view name = "range_filter";
  using contract = Contract<ModelIn<"value", float>, ModelOut<"mask", std::uint8_t>>;

  std::string field = "temperature";  // the f32 field tested
  float lo = 36.1f;
  float hi = 37.2f;
  std::string mask = "mask";  // the u8 field written: 1 inside [lo, hi], else 0

  Bindings bindings() const { return {{"value", field}, {"mask", mask}}; }

  template <class View>
  void operator()(View& v) const {
    const float x = v.template read<"value">();
    v.template write<"mask">(static_cast<std::uint8_t>(x >= lo && x <= hi));  // NaN -> 0
  }
};

/// A RangeFilter that trusts only voxels holding at least `min_points` points this cycle (a
/// Count aggregator's output): with depth noise growing as z^2, voxels a few points strayed
/// into lie off the surface, and the image projected onto them belongs to a nearer one.
struct DenseRangeFilter {
  static constexpr std::string_view name = "dense_range_filter";
  using contract = Contract<ModelIn<"value", float>, ModelIn<"points", std::uint32_t>,
                            ModelOut<"mask", std::uint8_t>>;

  std::string field = "temperature";
  std::string points = "points";
  float lo = 36.1f;
  float hi = 37.2f;
  std::uint32_t min_points = 8;
  std::string mask = "mask";

  Bindings bindings() const { return {{"value", field}, {"points", points}, {"mask", mask}}; }

  template <class View>
  void operator()(View& v) const {
    const float x = v.template read<"value">();
    const std::uint32_t n = v.template read<"points">();
    v.template write<"mask">(static_cast<std::uint8_t>(x >= lo && x <= hi && n >= min_points));
  }
};

/// The paper's ThermalFilter: skin temperature on the "temperature" field, into "human".
inline RangeFilter thermal_filter(float lo_degc = 36.1f, float hi_degc = 37.2f) {
  return RangeFilter{.field = "temperature", .lo = lo_degc, .hi = hi_degc, .mask = "human"};
}
/// The ThermalFilter over voxels with at least `min_points` points (field "points").
inline DenseRangeFilter dense_thermal_filter(float lo_degc = 36.1f, float hi_degc = 37.2f,
                                             std::uint32_t min_points = 8) {
  return DenseRangeFilter{.field = "temperature",
                          .points = "points",
                          .lo = lo_degc,
                          .hi = hi_degc,
                          .min_points = min_points,
                          .mask = "human"};
}

}  // namespace sc
