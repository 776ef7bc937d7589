#include "sensorclouds/cli/bench_monitor.hpp"

#include <fmt/core.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/cycle_report.hpp"
#include "sensorclouds/app/embedded_cell.hpp"
#include "sensorclouds/app/scan.hpp"
#include "sensorclouds/cli/alloc_counter.hpp"
#include "sensorclouds/cli/bench_stages.hpp"
#include "sensorclouds/cli/bench_stats.hpp"
#include "sensorclouds/io/world_file.hpp"

namespace sc::cli {
namespace {

using Clock = std::chrono::steady_clock;

double us_between(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double, std::micro>(b - a).count();
}

}  // namespace

ScannedWorld::ScannedWorld(Progress& progress)
    : path_(std::filesystem::temp_directory_path() /
            fmt::format("sc_bench_monitor_{}.scw", ::getpid())) {
  progress.task("monitor-cycle: scanning the empty cell's static world (9 s of data)");
  app::LoadOptions o;
  o.empty_cell = true;
  auto scanning = app::Application::load_text(std::string(app::embedded_monitor_yaml()),
                                              "monitor.yaml (built in)", ".", o);
  app::ScanOptions s;
  s.until_s = 9.0;
  const app::ScanResult r = app::scan(*scanning, s);
  voxels_ = r.world.voxels.size();
  io::write_world(path_, r.world);
  progress.advance(kMonitorScanEstimateS);
}

ScannedWorld::~ScannedWorld() {
  std::error_code ec;
  std::filesystem::remove(path_, ec);
}

WorkloadResult monitor_cycle(const ScannedWorld& world, int threads, int warmup, int reps,
                             Progress& progress, const ObserverFactory& observe, bool paced) {
  progress.task(fmt::format("monitor-cycle: the monitored cell, {} thread{}{}", threads,
                            threads == 1 ? "" : "s", observe ? ", observed" : ""));
  app::LoadOptions load;
  load.threads = threads;
  load.world = world.path();
  const auto application = app::Application::load_text(
      std::string(app::embedded_monitor_yaml()), "monitor.yaml (built in)", ".", load);
  Pipeline& pipeline = application->pipeline();
  safety::Monitor& monitor = *application->monitor();
  app::CycleReport report(*application);
  const double rate = application->rate_hz();
  const std::unique_ptr<CycleObserver> observer = observe ? observe(*application) : nullptr;

  std::vector<double> before, execute, after, cycle;
  for (auto* v : {&before, &execute, &after, &cycle}) v->reserve(static_cast<std::size_t>(reps));
  StageSamples stages(static_cast<std::size_t>(reps));
  std::uint64_t allocations = 0, changes = 0, stop_cycles = 0, slow_cycles = 0;
  const Clock::time_point start = Clock::now();
  for (int k = 0; reps > 0 ? k < warmup + reps : !(observer && observer->done()); ++k) {
    const double t = static_cast<double>(k) / rate;
    if (paced)
      std::this_thread::sleep_until(
          start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(t)));
    for (app::AppDevice& d : application->devices()) d.source->publish_due(*d.device, t);
    alloc_counter_start();
    const Clock::time_point t0 = Clock::now();
    monitor.before_cycle(t);
    const Clock::time_point t1 = Clock::now();
    pipeline.execute();
    const Clock::time_point t2 = Clock::now();
    report.update(*application, t);
    app::fill_monitor_frames(*application, report);
    const double cycle_s = static_cast<double>(pipeline.timing(StageId::cycle).last_ns()) * 1e-9;
    const safety::Verdict& v = monitor.after_cycle(t, application->monitor_frames(), cycle_s);
    const Clock::time_point t3 = Clock::now();
    const std::uint64_t allocated = alloc_counter_stop();
    if (observer) observer->after_cycle(*application, report);  // untimed
    if (k < warmup) {
      progress.advance(kMonitorCycleEstimateS);
      continue;
    }
    allocations += allocated;
    before.push_back(us_between(t0, t1));
    execute.push_back(us_between(t1, t2));
    stages.take(pipeline);
    after.push_back(us_between(t2, t3));
    cycle.push_back(us_between(t0, t3));
    changes += v.changed ? 1 : 0;
    stop_cycles += v.state == safety::SafetyState::stop ? 1 : 0;
    slow_cycles += v.state == safety::SafetyState::slow ? 1 : 0;
    progress.advance(kMonitorCycleEstimateS);
  }

  WorkloadResult r;
  r.workload = "monitor-cycle";
  r.label = fmt::format(
      "the monitored cell (RGB-D 30 Hz + laser 25 Hz evaluated, thermal 9 Hz), newest frames "
      "to the command, {} thread{}, {} cycles from t = {:g} s through the story",
      threads, threads == 1 ? "" : "s", reps, warmup / rate);
  r.voxels = static_cast<std::size_t>(pipeline.active_voxels());
  r.phases.push_back({"place robot and regions", summarize(before)});
  r.phases.push_back({"pipeline", summarize(execute)});
  stages.append_phases(r, "pipeline: ");
  r.phases.push_back({"evaluate, decide, command", summarize(after)});
  // An observer's threads (the viewer's) allocate beside the cycle; the counter counts every
  // thread, so its runs do not count (the cycle's own allocations are counted in the others).
  finish_pipeline_result(r, pipeline, summarize(cycle), observer ? 0 : allocations, threads);
  if (observer) {
    r.strings.push_back({"allocations", "not counted: the observer's threads allocate beside"});
    observer->finish(r);
  }
  r.numbers.push_back({"world_voxels", static_cast<double>(world.voxels())});
  r.numbers.push_back({"state_changes", static_cast<double>(changes)});
  r.numbers.push_back({"stop_cycles", static_cast<double>(stop_cycles)});
  r.numbers.push_back({"slow_cycles", static_cast<double>(slow_cycles)});
  return r;
}

std::vector<WorkloadResult> monitor_cycle_workloads(std::span<const int> threads, int warmup,
                                                    int reps, Progress& progress) {
  const ScannedWorld world(progress);
  std::vector<WorkloadResult> results;
  for (const int n : threads) results.push_back(monitor_cycle(world, n, warmup, reps, progress));
  return results;
}

}  // namespace sc::cli
