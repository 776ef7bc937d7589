// Occupancy with free space: every point casts a ray from the sensor's origin (the device's pose
// translation); the voxel it ends in gets a hit, every voxel the ray crosses before it a miss,
// with the voxel traversal OctoMap's insertPointCloud uses. Combine with LogOddsOccupancy on the
// same field: within one cycle a hit wins over misses, and each voxel is updated once.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "sensorclouds/core/contract.hpp"
#include "sensorclouds/core/module.hpp"

namespace sc {

struct OccupancyRays {
  static constexpr std::string_view name = "occupancy_rays";
  static constexpr bool casts_rays = true;
  using contract = Contract<DataIn<"x", float>, DataIn<"y", float>, DataIn<"z", float>,
                            ModelOut<"occupancy", std::uint8_t>>;

  std::string occupancy_field = "occupancy";
  /// Points farther than this from the sensor are ignored (as OctoMap's maxrange); < 0: no limit.
  double max_range_m = -1.0;
  std::uint8_t hit = 1;
  std::uint8_t miss = 0;
  /// A ray ends once it has crossed this many voxels in a row that earlier rays of the same
  /// frame cleared (0: every ray walks to the sensor, OctoMap's traversal exactly). Rays from
  /// one sensor converge near it, so most of a ray's voxels are cleared already; the voxels a
  /// ray would have cleared alone past that run are left unknown (about 4 in 10^4 at 16 on the
  /// benchmark camera). The rays of a frame are split between the threads in fixed parts, each
  /// part seeing only its own earlier rays, so the result depends on the thread count. Rays
  /// that see earlier ones walk one at a time: on grids of up to 512^3, where exact rays walk
  /// eight at a time, 0 is the faster setting; on larger grids this one saves work.
  int stop_after_cleared = 0;

  Bindings bindings() const { return {{"occupancy", occupancy_field}}; }
};

}  // namespace sc
