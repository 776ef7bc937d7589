// 2D laser scans into the model: beam i at angle_min + i * increment in the sensor's xy plane,
// moved into the world by the device's pose.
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

/// "range" (f32, metres; NaN = no return) into x, y, z, and a 1 into "points". Ranges outside
/// [range_min, range_max] are not placed.
struct LaserScanInserter {
  static constexpr std::string_view name = "laser_scan";
  using contract = Contract<DataIn<"range", float>, ModelOut<"x", float>, ModelOut<"y", float>,
                            ModelOut<"z", float>, ModelOut<"points", std::uint8_t>>;

  double angle_min_rad = 0.0;
  double angle_increment_rad = 0.0;
  float range_min_m = 0.0f;
  float range_max_m = 1e9f;
  std::string points_field = "points";  // e.g. "points_laser": a count of this sensor's alone

  Bindings bindings() const { return {{"points", points_field}}; }

  LaserScanInserter() = default;
  explicit LaserScanInserter(const LaserGeometry& g)
      : angle_min_rad(g.angle_min_rad),
        angle_increment_rad(g.angle_increment_rad),
        range_min_m(static_cast<float>(g.range_min_m)),
        range_max_m(g.range_max_m > 0.0 ? static_cast<float>(g.range_max_m) : 1e9f) {}

  template <class In, class Out>
  void operator()(const In& in, Out& out, const InsertContext& ctx) const {
    const float r = in.template read<"range">();
    // The angle in double: float loses a few microradians by beam 500.
    const double a = angle_min_rad + static_cast<double>(in.index()) * angle_increment_rad;
    const Eigen::Vector3f p_sensor(r * static_cast<float>(std::cos(a)),
                                   r * static_cast<float>(std::sin(a)), 0.0f);
    const Eigen::Vector3f p = ctx.R_world_sensor * p_sensor + ctx.t_world_sensor;
    out.place(p);
    out.drop_if((r == r) & !((r >= range_min_m) & (r <= range_max_m)));
    out.template write<"x">(p.x());
    out.template write<"y">(p.y());
    out.template write<"z">(p.z());
    out.template write<"points">(std::uint8_t{1});
  }
};

}  // namespace sc
