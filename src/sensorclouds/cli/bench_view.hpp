// The `view` workload of `sensorclouds bench`: what the live viewer costs the safety monitor's
// cycle. The monitored cell (monitor-cycle, 2 threads) runs in rounds without a viewer and with
// the viewer serving five connected clients that subscribe to every channel and read everything;
// then one client subscribes and stops reading for 30 s while the server's resident memory is
// sampled every second.
#pragma once

#include <vector>

#include "sensorclouds/cli/bench_progress.hpp"
#include "sensorclouds/cli/bench_report.hpp"

namespace sc::cli {

inline constexpr double kViewStallS = 30.0;

/// `rounds` rounds of `reps` cycles each way (the p99s' medians compared against the 10 %
/// target), then the stalled client for `stall_s` seconds (against a flat memory).
std::vector<WorkloadResult> view_workloads(int warmup, int reps, int rounds, double stall_s,
                                           Progress& progress, std::vector<TargetCheck>& targets);

}  // namespace sc::cli
