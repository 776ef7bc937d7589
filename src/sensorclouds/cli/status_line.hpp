// The live status line of real-time runs: cycle rate, per-stage p50/p99, points, voxels, drops,
// and the shared driver of the commands that run an application (demo, run, replay).
#pragma once

#include <CLI/CLI.hpp>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/cycle_report.hpp"
#include "sensorclouds/app/runner.hpp"
#include "sensorclouds/app/scan.hpp"
#include "sensorclouds/app/validate.hpp"
#include "sensorclouds/cli/view_option.hpp"
#include "sensorclouds/core/pipeline.hpp"

namespace sc::cli {

/// One line summarising the pipeline's recent cycles; `found` describes what the processors
/// found (e.g. "band 1,204 voxels").
std::string status_line(const Pipeline& pipeline, double cycles_per_s, const std::string& found);

/// The options `demo` and `run` share.
struct LiveOptions {
  double duration_s = 0.0;
  double rate_hz = 0.0;  // 0: the application's
  int threads = 0;       // 0: the application's
  std::uint64_t cycles = 0;
  bool as_fast_as_possible = false;
  bool fast = false;  // frame by frame in timestamp order (app::RunOptions::frame_steps)
  std::string events;
  std::string record;
  ViewOptions view;  // --view
  /// The first cycle's data time (app::RunOptions::start_time_s): a node fed by topics.
  std::optional<double> start_time_s;
  /// Also after every cycle (outputs of the caller's own, like a node's DDS outputs).
  std::function<void(const app::Application&, const app::CycleReport&)> on_cycle;
};
void add_live_options(CLI::App& sub, LiveOptions& options);
/// What the live options change in loading (threads).
app::LoadOptions load_options(const LiveOptions& options);

/// Runs an application with a live status line on stderr (a plain line every second when
/// stderr is not a terminal) until the duration or Ctrl-C, then prints a summary on stdout
/// with the full-cycle p50/p99/max. Returns the exit code.
int run_live(app::Application& application, const LiveOptions& options);
/// Scans the static world with progress and ETA on stderr, writes it to `out` and prints what it
/// holds.
io::WorldFile scan_live(app::Application& application, app::ScanOptions options,
                        const std::filesystem::path& out);
/// The built-in monitor application (configs/monitor.yaml) when `config` is empty, else the file.
app::AppLoader monitor_app_loader(const std::string& config);

/// The static world a monitor compares against: `given`, or, when that is empty, the cell of
/// `load` scanned now (empty: without its person) into a temporary file the destructor removes.
class WorldForMonitor {
 public:
  WorldForMonitor(std::filesystem::path given, const app::AppLoader& load,
                  app::LoadOptions scan_options, std::string_view heading);
  ~WorldForMonitor();
  WorldForMonitor(const WorldForMonitor&) = delete;
  WorldForMonitor& operator=(const WorldForMonitor&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  bool temporary_ = false;
};

/// Runs the validation kit with progress and ETA on stderr (Ctrl-C stops after the running
/// scenarios).
app::ValidateRun validate_live(const app::AppLoader& load, app::ValidateOptions options);
/// Replays a recording with progress and ETA on stderr (and the viewer when view.enabled()).
int replay_live(const std::string& dir, bool fast, const std::string& events,
                const ViewOptions& view);

}  // namespace sc::cli
