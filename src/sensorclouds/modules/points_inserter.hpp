// Inserts xyz points: each point, moved into the world by the device's pose, lands in its voxel
// and hands its world coordinates to the aggregators of the x, y and z fields.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <string_view>

#include "sensorclouds/core/contract.hpp"
#include "sensorclouds/core/module.hpp"
#include "sensorclouds/core/view.hpp"

namespace sc {

struct PointsInserter {
  static constexpr std::string_view name = "points";
  using contract = Contract<DataIn<"x", float>, DataIn<"y", float>, DataIn<"z", float>,
                            ModelOut<"x", float>, ModelOut<"y", float>, ModelOut<"z", float>>;

  template <class In, class Out>
  void operator()(const In& in, Out& out, const InsertContext& ctx) const {
    const Eigen::Vector3f p_sensor(in.template read<"x">(), in.template read<"y">(),
                                   in.template read<"z">());
    const Eigen::Vector3f p_world = ctx.R_world_sensor * p_sensor + ctx.t_world_sensor;
    out.place(p_world);
    out.template write<"x">(p_world.x());
    out.template write<"y">(p_world.y());
    out.template write<"z">(p_world.z());
  }
};

/// Like PointsInserter, and also a 1 into "points" (bound to e.g. "points_cam0"): a Count
/// aggregator there gives this device's own points per voxel, as a safety sensor needs.
struct CountedPointsInserter {
  static constexpr std::string_view name = "points";
  using contract = Contract<DataIn<"x", float>, DataIn<"y", float>, DataIn<"z", float>,
                            ModelOut<"x", float>, ModelOut<"y", float>, ModelOut<"z", float>,
                            ModelOut<"points", std::uint8_t>>;

  std::string points_field = "points";
  Bindings bindings() const { return {{"points", points_field}}; }

  template <class In, class Out>
  void operator()(const In& in, Out& out, const InsertContext& ctx) const {
    PointsInserter{}(in, out, ctx);
    out.template write<"points">(std::uint8_t{1});
  }
};

/// Like PointsInserter, and also writes a hit (1) into an occupancy field, for a log-odds or
/// count aggregator.
struct HitsInserter {
  static constexpr std::string_view name = "hits";
  using contract = Contract<DataIn<"x", float>, DataIn<"y", float>, DataIn<"z", float>,
                            ModelOut<"occupancy", std::uint8_t>>;

  std::string occupancy_field = "occupancy";
  Bindings bindings() const { return {{"occupancy", occupancy_field}}; }

  template <class In, class Out>
  void operator()(const In& in, Out& out, const InsertContext& ctx) const {
    const Eigen::Vector3f p_sensor(in.template read<"x">(), in.template read<"y">(),
                                   in.template read<"z">());
    out.place(ctx.R_world_sensor * p_sensor + ctx.t_world_sensor);
    out.template write<"occupancy">(std::uint8_t{1});
  }
};

}  // namespace sc
