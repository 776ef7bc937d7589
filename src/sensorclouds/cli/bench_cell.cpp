#include "sensorclouds/cli/bench_cell.hpp"

#include <fmt/core.h>

#include <cstdint>
#include <string>
#include <vector>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/embedded_cell.hpp"
#include "sensorclouds/cli/alloc_counter.hpp"
#include "sensorclouds/cli/bench_stages.hpp"
#include "sensorclouds/cli/bench_stats.hpp"

namespace sc::cli {

WorkloadResult cell_cycle_workload(int threads, int warmup, int reps, Progress& progress) {
  progress.task(fmt::format("cell-cycle: the simulated cell, {} thread{}", threads,
                            threads == 1 ? "" : "s"));
  app::LoadOptions load;
  load.threads = threads;
  const auto application = app::Application::load_text(
      std::string(app::embedded_cell_yaml()), "cell.yaml (built in)", ".", load);
  Pipeline& pipeline = application->pipeline();
  const double rate = application->rate_hz();

  StageSamples stages(static_cast<std::size_t>(reps));
  std::uint64_t allocations = 0, points = 0, thermal_cycles = 0;
  double active = 0.0;
  for (int k = 0; k < warmup + reps; ++k) {
    const double t = static_cast<double>(k) / rate;
    for (app::AppDevice& d : application->devices()) d.source->publish_due(*d.device, t);
    alloc_counter_start();
    pipeline.execute();
    const std::uint64_t allocated = alloc_counter_stop();
    if (k < warmup) continue;
    allocations += allocated;
    stages.take(pipeline);
    for (const InserterStats& s : pipeline.inserter_stats()) points += s.cycle.points;
    active += static_cast<double>(pipeline.active_voxels());
    for (const app::AppDevice& d : application->devices()) {
      if (d.device->name() == "thermal" && !d.device->projections().empty() &&
          d.device->projections()[0]->counts().frames > 0)
        ++thermal_cycles;
    }
    progress.advance(kCellCycleEstimateS);
  }

  WorkloadResult r;
  r.workload = "cell-cycle";
  r.label = fmt::format(
      "the simulated cell (RGB-D 640x480 30 Hz, laser 541 beams 25 Hz, thermal 160x120 9 Hz), "
      "{} thread{}, {} cycles from t = 0",
      threads, threads == 1 ? "" : "s", reps);
  const double n = reps > 0 ? static_cast<double>(reps) : 1.0;
  r.points = static_cast<std::size_t>(static_cast<double>(points) / n);
  r.voxels = static_cast<std::size_t>(active / n);
  stages.append_phases(r);
  finish_pipeline_result(r, pipeline, summarize(stages.of(StageId::cycle)), allocations, threads);
  r.numbers.push_back({"thermal_cycles", static_cast<double>(thermal_cycles)});
  return r;
}

}  // namespace sc::cli
