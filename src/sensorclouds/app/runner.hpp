// Running an application: the sources feed the devices, the pipeline executes cycles, the
// outputs (events, exports, a recording) are written after each cycle.
//
// Real time: one producer thread per device publishes each frame when it is due (never
// blocking: the device's latest-value buffer takes it), and the calling thread executes a cycle
// every 1 / rate seconds. Stepped: no threads; cycle k runs at data time t0 + k / rate after
// every source published what is due by then, so a run is a pure function of the application
// (for tests, and as fast as the machine allows). Frame steps: stepped, one cycle at each time
// a frame is due, so every frame of every device is taken, in timestamp order (a recording as
// fast as the machine allows). t0 is where the data starts: 0 for the simulated cell, a
// recording's first stamp; a real-time run maps it to its start on the wall clock.
//
// Replay: a recording's cycles again, each with exactly the frames it took, so the model comes
// out the same bit for bit; at the recorded pace or as fast as possible.
#pragma once

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/cycle_report.hpp"

namespace sc::app {

struct RunOptions {
  double rate_hz = 0.0;          // cycles per second; 0: the application's (options.rate)
  double duration_s = 0.0;       // 0: until stopped (data time when stepped, else wall time)
  std::uint64_t max_cycles = 0;  // 0: no limit
  bool stepped = false;
  /// Stepped, a cycle at each frame's time (frames of several devices due at the same time
  /// share one), without the rate; ends when every source ran out.
  bool frame_steps = false;
  /// The first cycle's data time. Default: where the data starts (Application::
  /// next_frame_time(), else 0). A run fed by live sources (topics) gives the wall clock's
  /// time less the epoch its frames' stamps are counted from.
  std::optional<double> start_time_s;
  std::filesystem::path record_dir;         // non-empty: record into this folder
  std::filesystem::path events;             // non-empty: overrides outputs.events
  std::filesystem::path state_events;       // non-empty: the monitor's state changes, JSON lines
  const std::atomic<bool>* stop = nullptr;  // set (e.g. by SIGINT) to stop after a cycle
  /// After every cycle (the pipeline's state is that cycle's).
  std::function<void(const Application&, const CycleReport&)> on_cycle;
  /// About once a wall-clock second, with the cycle rate over that second.
  std::function<void(const Application&, const CycleReport&, double cycles_per_s)> on_second;
};

struct RunSummary {
  std::uint64_t cycles = 0;
  double wall_s = 0.0;
  double sim_s = 0.0;             // stamp of the last cycle
  std::uint64_t late_cycles = 0;  // real time: cycles that started a period or more late
  std::vector<std::pair<std::string, std::uint64_t>> frames;  // per device: frames taken
};

/// Runs until the duration, the cycle limit or the stop flag. Exceptions from sources and
/// outputs propagate (after the producers stopped).
RunSummary run(Application& app, const RunOptions& options);

struct ReplayOptions {
  bool fast = false;             // as fast as possible instead of the recorded pace
  std::filesystem::path events;  // non-empty: overrides outputs.events
  std::filesystem::path state_events;
  const std::atomic<bool>* stop = nullptr;
  std::function<void(const Application&, const CycleReport&)> on_cycle;
  /// About once a second: cycles done, cycles in all, cycle rate.
  std::function<void(const Application&, const CycleReport&, std::uint64_t done,
                     std::uint64_t total, double cycles_per_s)>
      on_progress;
};

/// Loads the recording's application with every device replaying the recording.
std::unique_ptr<Application> load_recording(const std::filesystem::path& dir,
                                            const LoadOptions& options = {});
/// Replays `dir` (recorded with RunOptions::record_dir) into an application from
/// load_recording(dir).
RunSummary replay(Application& app, const std::filesystem::path& dir, const ReplayOptions& options);

}  // namespace sc::app
