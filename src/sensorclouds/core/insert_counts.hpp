// What happened to the points one inserter was given.
#pragma once

#include <cstdint>

namespace sc {

/// What happened to the points of one (device, inserter) pair.
struct InsertCounts {
  std::uint64_t frames = 0;
  std::uint64_t frames_rejected = 0;  // a frame lacking a column the inserter reads
  std::uint64_t points = 0;
  std::uint64_t inserted = 0;
  std::uint64_t non_finite = 0;
  std::uint64_t out_of_grid = 0;
  std::uint64_t not_placed = 0;  // the kernel did not place the point
  std::uint64_t overflow = 0;    // the block pool was full
  std::uint64_t dropped() const { return non_finite + out_of_grid + not_placed + overflow; }
  InsertCounts& operator+=(const InsertCounts& o);
};

}  // namespace sc
