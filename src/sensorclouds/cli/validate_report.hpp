// What `sensorclouds validate` reports: per scenario kind the misses, false stops and response
// times (median, p99, max), per fault whether it reached STOP in time and held it, the verdict
// against the acceptance limits, as a table and as JSON.
#pragma once

#include <cstddef>
#include <string>
#include <vector>

#include "sensorclouds/app/validate.hpp"
#include "sensorclouds/cli/bench_stats.hpp"

namespace sc::cli {

struct ValidateSummary {
  struct Approaches {
    std::string name;
    std::size_t runs = 0, entered = 0, misses = 0, false_stops = 0, not_ready = 0;
    Summary response_ms;   // over the runs that entered and were stopped
    Summary detection_ms;  // from entering the watched zone (region + margin) to STOP
    double longest_unstopped_ms = 0.0;
  };
  struct Faults {
    std::string sensor, fault;
    std::size_t runs = 0, in_time = 0, held = 0, false_stops = 0;
    bool persistent = false;  // the fault lasts: STOP must hold to the end
    double max_latency_ms = 0.0;
    double limit_ms = 0.0;
  };
  std::vector<Approaches> kinds;  // per kind that ran, then "all"
  std::vector<Faults> faults;
  double allowed_ms = 0.0;
  /// 0 misses, 0 false stops, every run ready, response p99 within the allowed time, every
  /// fault in time (and held where it lasts).
  bool passed = false;
};

ValidateSummary summarize(const app::ValidateRun& run);
std::string validation_table(const app::ValidateRun& run, const ValidateSummary& s);
std::string validation_json(const app::ValidateRun& run, const ValidateSummary& s,
                            std::uint64_t seed);

}  // namespace sc::cli
