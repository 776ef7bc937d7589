// The `icp` workload of `sensorclouds bench`: our point-to-plane ICP (the static world's scan)
// and PCL's IterativeClosestPointWithNormals on the same clouds of the simulated cell: the
// RGB-D camera's frame at t = 0.5 s registered against the world of its frame at t = 0 and the
// laser's scan, from starts 10 cm and 5 degrees off its true pose in random directions.
#pragma once

#include <vector>

#include "sensorclouds/cli/bench_progress.hpp"
#include "sensorclouds/cli/bench_report.hpp"

namespace sc::cli {

/// Estimated seconds of one start (ours and PCL's), for the ETA.
inline constexpr double kIcpStartEstimateS = 2.0;

/// `reps` starts (a fixed seed), each aligned once by us and by PCL with the same target points
/// and normals, source, starts, iterations and correspondence distances; median times, median
/// and max errors against the camera's true pose. Adds the accuracy targets. Throws
/// std::runtime_error in a build without PCL: the race cannot run.
WorkloadResult icp_workload(int reps, Progress& progress, std::vector<TargetCheck>& targets);

}  // namespace sc::cli
