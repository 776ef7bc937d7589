// The pipeline's own stage timings, sampled cycle by cycle and summarized as bench phases.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "sensorclouds/cli/bench_report.hpp"
#include "sensorclouds/cli/bench_stats.hpp"
#include "sensorclouds/core/pipeline.hpp"

namespace sc::cli {

class StageSamples {
 public:
  explicit StageSamples(std::size_t reps) {
    for (auto& v : us_) v.reserve(reps);
  }
  /// Takes the last cycle's reset, insert, aggregate, process and whole-cycle times.
  void take(const Pipeline& p) {
    for (std::size_t s = 0; s < us_.size(); ++s)
      us_[s].push_back(static_cast<double>(p.timing(static_cast<StageId>(s)).last_ns()) * 1e-3);
  }
  /// Appends insert, aggregate, process and reset (named prefix + stage) to r's phases.
  void append_phases(WorkloadResult& r, const std::string& prefix = "") const {
    for (const StageId s : {StageId::insert, StageId::aggregate, StageId::process, StageId::reset})
      r.phases.push_back({prefix + std::string(name_of(s)), summarize(of(s))});
  }
  const std::vector<double>& of(StageId s) const { return us_[static_cast<std::size_t>(s)]; }

  static std::string_view name_of(StageId s) {
    switch (s) {
      case StageId::reset: return "reset";
      case StageId::insert: return "insert";
      case StageId::aggregate: return "aggregate";
      case StageId::process: return "process";
      default: return "cycle";
    }
  }

 private:
  std::array<std::vector<double>, static_cast<std::size_t>(StageId::count)> us_;
};

/// What every pipeline workload ends with: the whole cycle (also as the phase "cycle"), the
/// allocations counted in its timed cycles, the model's memory, the process's peak, the threads.
inline void finish_pipeline_result(WorkloadResult& r, const Pipeline& p, const Summary& cycle,
                                   std::uint64_t allocations, int threads) {
  r.cycle_us = cycle;
  r.phases.push_back({"cycle", cycle});
  r.timed_allocations = allocations;
  r.model_bytes = p.model_bytes();
  r.peak_rss_bytes = peak_rss_bytes();
  r.numbers.push_back({"threads", threads});
}

}  // namespace sc::cli
