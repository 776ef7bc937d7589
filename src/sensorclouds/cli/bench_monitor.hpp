// The `monitor-cycle` workload of `sensorclouds bench`: the safety monitor's whole decision
// cycle on the simulated three-sensor cell (configs/monitor.yaml, built in), from every sensor's
// newest frame handed over to the command sent to the robot.
#pragma once

#include <span>
#include <vector>

#include "sensorclouds/cli/bench_progress.hpp"
#include "sensorclouds/cli/bench_report.hpp"

namespace sc::cli {

/// Estimated seconds of one monitored cycle with its rendering, and of the scan before, for the
/// ETA.
inline constexpr double kMonitorCycleEstimateS = 0.03;
inline constexpr double kMonitorScanEstimateS = 12.0;

/// Scans the empty cell's static world (9 s of data), then steps the monitored cell at its rate
/// through the story (the person walks in, the arm slows and stops, the person leaves, the arm
/// resumes): before each cycle the frames due are rendered and handed over (untimed), then
/// the robot and the regions are placed, the pipeline runs with its Deviation processors, the
/// cycle is read, every region is evaluated per sensor and fused, and the decision commands the
/// arm. That whole span is timed, and its heap allocations counted. `warmup` cycles run first,
/// untimed. One result per thread count, over the same scanned world.
std::vector<WorkloadResult> monitor_cycle_workloads(std::span<const int> threads, int warmup,
                                                    int reps, Progress& progress);

}  // namespace sc::cli
