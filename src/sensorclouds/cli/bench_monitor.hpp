// The `monitor-cycle` workload of `sensorclouds bench`: the safety monitor's whole decision
// cycle on the simulated three-sensor cell (configs/monitor.yaml, built in), from every sensor's
// newest frame handed over to the command sent to the robot.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <vector>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/cycle_report.hpp"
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

/// The empty cell's world, scanned once into a temporary file (removed when done).
class ScannedWorld {
 public:
  explicit ScannedWorld(Progress& progress);
  ~ScannedWorld();
  ScannedWorld(const ScannedWorld&) = delete;
  ScannedWorld& operator=(const ScannedWorld&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::size_t voxels() const { return voxels_; }

 private:
  std::filesystem::path path_;
  std::size_t voxels_ = 0;
};

/// What runs beside the monitored cycle (the viewer): made once the application is loaded, told
/// after every cycle, outside the timed span.
class CycleObserver {
 public:
  virtual ~CycleObserver() = default;
  virtual void after_cycle(const app::Application& app, const app::CycleReport& report) = 0;
  /// With reps 0, the run goes on until this says so.
  virtual bool done() const { return false; }
  /// Adds what it measured to the workload's result.
  virtual void finish(WorkloadResult&) {}
};
using ObserverFactory = std::function<std::unique_ptr<CycleObserver>(const app::Application&)>;

/// One monitor-cycle run (see above) over `world`, with an observer when `observe` is set;
/// `paced`: each cycle starts at its data time on the wall clock (the application's rate, as a
/// live run), not as soon as the one before ended.
WorkloadResult monitor_cycle(const ScannedWorld& world, int threads, int warmup, int reps,
                             Progress& progress, const ObserverFactory& observe = {},
                             bool paced = false);

}  // namespace sc::cli
