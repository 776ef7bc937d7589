// The `cell-cycle` workload of `sensorclouds bench`: full cycles of the simulated robot cell
// (RGB-D + laser + thermal, the built-in cell.yaml), from every device's newest frame to the
// processors' results.
#pragma once

#include "sensorclouds/cli/bench_progress.hpp"
#include "sensorclouds/cli/bench_report.hpp"

namespace sc::cli {

/// Estimated seconds of one cell cycle with its rendering, for the ETA.
inline constexpr double kCellCycleEstimateS = 0.02;

/// Steps the cell at its rate: before each cycle the frames due are rendered and handed over
/// (untimed), then one pipeline cycle runs, timed by the pipeline's own stage timers, its heap
/// allocations counted. `warmup` cycles run first, untimed.
WorkloadResult cell_cycle_workload(int threads, int warmup, int reps, Progress& progress);

}  // namespace sc::cli
