// Modules the benchmark needs besides the built-in ones: a temperature writer for the thermal
// filter workloads, and the thermal filter over every voxel of the model.
#pragma once

#include <Eigen/Core>
#include <string_view>

#include "sensorclouds/core/contract.hpp"
#include "sensorclouds/core/module.hpp"
#include "sensorclouds/core/view.hpp"
#include "sensorclouds/modules/range_filter.hpp"

namespace sc::cli {

/// Places each point (moved into the world by the device's pose) and hands its "temperature"
/// column to the aggregator of the "temperature" field.
struct TemperatureInserter {
  static constexpr std::string_view name = "temperature_points";
  using contract = Contract<DataIn<"x", float>, DataIn<"y", float>, DataIn<"z", float>,
                            DataIn<"temperature", float>, ModelOut<"temperature", float>>;

  template <class In, class Out>
  void operator()(const In& in, Out& out, const InsertContext& ctx) const {
    const Eigen::Vector3f p_sensor(in.template read<"x">(), in.template read<"y">(),
                                   in.template read<"z">());
    out.place(ctx.R_world_sensor * p_sensor + ctx.t_world_sensor);
    out.template write<"temperature">(in.template read<"temperature">());
  }
};

/// The thermal filter visiting every voxel of every allocated block (ProcessorScope::all), not
/// only those the cycle touched: the dense-grid way of running it.
struct DenseThermalFilter : RangeFilter {
  static constexpr std::string_view name = "thermal_filter_all_voxels";
  static constexpr ProcessorScope scope = ProcessorScope::all;
  DenseThermalFilter() : RangeFilter(thermal_filter()) {}
};

}  // namespace sc::cli
