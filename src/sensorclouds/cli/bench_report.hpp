// What `sensorclouds bench` measured, and how it is written: a JSON document (one object per
// workload) and a human table.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "sensorclouds/cli/bench_stats.hpp"

namespace sc::cli {

/// A peer library measured on the same points in the same process.
struct PeerResult {
  std::string key;    // JSON key, e.g. "pcl_voxelgrid"
  std::string label;  // for the table, e.g. "PCL VoxelGrid"
  Summary us;         // microseconds per run
  std::size_t voxels = 0;
  std::string note;          // what the voxel count means, when not obvious
  double baseline_us = 0.0;  // our median it compares with; 0: the workload's cycle median
};

/// A stage of our cycle, in microseconds.
struct PhaseResult {
  std::string name;  // "insert", "aggregate", "reset", "process", "cycle"
  Summary us;
};

struct WorkloadResult {
  std::string workload;  // "insert-small", ...
  std::string label;     // one line for the table
  std::size_t points = 0;
  std::size_t voxels = 0;
  std::vector<PhaseResult> phases;
  Summary cycle_us;
  std::size_t model_bytes = 0;
  std::size_t peak_rss_bytes = 0;
  std::uint64_t timed_allocations = 0;  // heap allocations counted inside the timed cycles
  std::vector<PeerResult> peers;
  std::vector<std::pair<std::string, double>> numbers;       // extra figures, JSON numbers
  std::vector<std::pair<std::string, std::string>> strings;  // extra facts, JSON strings
};

/// One of the project's performance targets, checked against the figures measured.
struct TargetCheck {
  std::string what;      // e.g. "insert-small cycle / PCL VoxelGrid"
  double value = 0.0;    // the measured figure
  std::string relation;  // "<=" or ">="
  double limit = 0.0;
  std::string unit;  // "x", "%", ...
  bool met() const { return relation == "<=" ? value <= limit : value >= limit; }
};

struct MachineInfo {
  std::string cpu;       // /proc/cpuinfo "model name"
  int logical_cpus = 0;  // as nproc counts them
  double mhz = 0.0;      // /proc/cpuinfo "cpu MHz" of the first CPU
  std::string simd;      // widest vector extension the CPU reports
  std::string os;        // PRETTY_NAME of /etc/os-release
  std::string compiler;  // the compiler that built this binary
};

struct BenchReport {
  MachineInfo machine;
  std::string date_utc;
  int threads = 1;
  std::string cloud;  // the --cloud file, or "simulated benchmark camera"
  std::vector<WorkloadResult> workloads;
  std::vector<TargetCheck> targets;
};

/// The machine this process runs on, from /proc/cpuinfo, nproc and /etc/os-release.
MachineInfo read_machine_info();

/// The report as JSON: {"machine": {...}, "date_utc", "threads", "cloud", "workloads": [ one
/// object per workload: "workload", "points", "voxels", "phases": {"insert": {"median_us",
/// "p99_us", "max_us"}, ...}, "cycle_us": {"median", "p99", "max"}, "model_bytes",
/// "peak_rss_bytes", "timed_allocations", "peers": {"pcl_voxelgrid": {"median_us", "p99_us",
/// "voxels"}, ...}, extra numbers and strings ], "targets": [{"what", "value", "relation",
/// "limit", "unit", "met"}]}.
std::string to_json(const BenchReport& report);

/// The human table: per workload our median, p99, max and each peer with the ratio to ours.
std::string human_table(const BenchReport& report);

/// JSON string literal with quotes and escapes.
std::string json_string(const std::string& s);

}  // namespace sc::cli
