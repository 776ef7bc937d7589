// The workloads of `sensorclouds bench`: our pipeline and the peer libraries on the same points,
// in one process, each repeated after a warm-up.
#pragma once

#include <cstdio>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "sensorclouds/cli/bench_report.hpp"

namespace sc::cli {

struct BenchOptions {
  std::vector<std::string> workloads;  // names from bench_workload_names(); empty: all
  std::string cloud_path;              // a PCD file for the insert workloads; empty: simulated
  int reps = 0;                        // repetitions of every measurement; 0: each one's default
  int slow_reps = 0;                   // repetitions of OctoMap ray casting; 0: 5
  int threads = 1;                     // worker threads of our pipelines (scale runs 1 and 2)
};

/// The workloads, in the order they run.
std::span<const std::string_view> bench_workload_names();

/// Whether this build races PCL / OctoMap (they are optional at build time).
bool bench_has_pcl();
bool bench_has_octomap();

/// Runs the chosen workloads; progress goes to `progress` (null: silent). Throws
/// std::invalid_argument for an unknown workload, sc::io::FileError for a bad --cloud file.
BenchReport run_bench(const BenchOptions& options, std::FILE* progress);

}  // namespace sc::cli
