#include "sensorclouds/cli/status_line.hpp"

#include <fmt/core.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <map>
#include <numbers>
#include <optional>

#include "sensorclouds/app/embedded_cell.hpp"
#include "sensorclouds/cli/commands.hpp"
#include "sensorclouds/io/world_file.hpp"

namespace sc::cli {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_stop_signal(int) {
  g_stop.store(true);
}

void install_stop_handler() {
  g_stop.store(false);
  std::signal(SIGINT, on_stop_signal);
  std::signal(SIGTERM, on_stop_signal);
}

// Prints status lines: rewritten in place on a terminal, one per line otherwise.
class StatusPrinter {
 public:
  StatusPrinter() : tty_(isatty(fileno(stderr)) != 0) {}
  void print(const std::string& line) {
    if (tty_) {
      fmt::print(stderr, "\r{}\x1b[K", line);
    } else {
      fmt::print(stderr, "{}\n", line);
    }
    std::fflush(stderr);
    printed_ = true;
  }
  void finish() {
    if (tty_ && printed_) fmt::print(stderr, "\n");
    printed_ = false;
  }
  // A line that stays (a state change), printed above the status line.
  void event(const std::string& line) {
    if (tty_ && printed_) fmt::print(stderr, "\r\x1b[K");
    fmt::print("{}\n", line);
    std::fflush(stdout);
  }

 private:
  bool tty_;
  bool printed_ = false;
};

// "frames rgbd 30 laser 25 thermal 9" over the last second.
class FrameRates {
 public:
  std::string text(const app::CycleReport& report) {
    std::string s = "frames";
    for (const app::DeviceCycle& d : report.devices()) {
      s.append(fmt::format(" {} {}", d.name, d.frames_total - last_[d.name]));
      last_[d.name] = d.frames_total;
    }
    return s;
  }

 private:
  std::map<std::string, std::uint64_t> last_;
};

// What the processors found, the most of each over the cycles since the last status line (a
// mask of projected data, like "human", is set only in cycles that took a new image).
class FoundPeaks {
 public:
  void add(const app::CycleReport& report) {
    if (peaks_.size() != report.found().size()) peaks_ = report.found();
    for (std::size_t i = 0; i < peaks_.size(); ++i)
      peaks_[i].second = std::max(peaks_[i].second, report.found()[i].second);
  }
  std::string take() {
    std::string s;
    for (auto& [name, n] : peaks_) {
      if (!s.empty()) s.append(", ");
      s.append(fmt::format("{} {} voxels", name, n));
      n = 0;
    }
    return s.empty() ? "no processor output" : s;
  }

 private:
  std::vector<std::pair<std::string, std::uint64_t>> peaks_;
};

void print_summary(const app::Application& a, const app::RunSummary& s) {
  const Pipeline& p = a.pipeline();
  const DurationSummary cyc = p.timing(StageId::cycle).summary();
  const DurationSummary ins = p.timing(StageId::insert).summary();
  const DurationSummary agg = p.timing(StageId::aggregate).summary();
  const DurationSummary pro = p.timing(StageId::process).summary();
  std::string frames;
  for (const auto& [name, n] : s.frames) frames.append(fmt::format(" {} {}", name, n));
  fmt::print(
      "{} cycles in {:.2f} s ({:.1f} Hz), {} started late; frames taken:{}\n"
      "full cycle (newest frames of all devices -> processors done) over the last {} cycles: "
      "p50 {:.0f} us, p99 {:.0f} us, max {:.0f} us\n"
      "  insert p50/p99 {:.0f}/{:.0f} us, aggregate {:.0f}/{:.0f} us, process {:.0f}/{:.0f} us\n",
      s.cycles, s.wall_s, s.wall_s > 0 ? static_cast<double>(s.cycles) / s.wall_s : 0.0,
      s.late_cycles, frames, cyc.samples, cyc.p50_us, cyc.p99_us, cyc.max_us, ins.p50_us,
      ins.p99_us, agg.p50_us, agg.p99_us, pro.p50_us, pro.p99_us);
}

std::string format_eta(double s) {
  const auto total = static_cast<long long>(s + 0.5);
  return fmt::format("{}:{:02}", total / 60, total % 60);
}

}  // namespace

std::string status_line(const Pipeline& p, double cycles_per_s, const std::string& found) {
  const auto t = [&](StageId s) { return p.timing(s).summary(); };
  const DurationSummary ins = t(StageId::insert), agg = t(StageId::aggregate),
                        pro = t(StageId::process), cyc = t(StageId::cycle);
  std::uint64_t points = 0, dropped = 0;
  for (const InserterStats& s : p.inserter_stats()) {
    points += s.cycle.points;
    dropped += s.cycle.dropped();
  }
  return fmt::format(
      "cycle {} | {:.1f} Hz | cycle p50 {:.0f} p99 {:.0f} us | insert {:.0f}/{:.0f} aggregate "
      "{:.0f}/{:.0f} "
      "process {:.0f}/{:.0f} us | points {} | voxels {} | dropped {} | {}",
      p.cycles(), cycles_per_s, cyc.p50_us, cyc.p99_us, ins.p50_us, ins.p99_us, agg.p50_us,
      agg.p99_us, pro.p50_us, pro.p99_us, points, p.active_voxels(), dropped, found);
}

void add_live_options(CLI::App& sub, LiveOptions& o) {
  sub.add_option("--duration", o.duration_s, "seconds to run; 0 runs until Ctrl-C")
      ->capture_default_str()
      ->check(CLI::NonNegativeNumber);
  CLI::Option* rate =
      sub.add_option("--rate", o.rate_hz,
                     "cycles per second (default: the file's options.rate, 30)")
          ->check(CLI::PositiveNumber);
  sub.add_option("--threads", o.threads, "worker threads (default: the file's options.threads)")
      ->check(CLI::Range(1, 256));
  sub.add_option("--cycles", o.cycles, "stop after this many cycles");
  CLI::Option* steps =
      sub.add_flag("--as-fast-as-possible", o.as_fast_as_possible,
                   "step data time by 1/rate per cycle, without threads or waiting "
                   "(deterministic); a cycle takes the newest frame each device has by then");
  sub.add_flag("--fast", o.fast,
               "step data time frame by frame, without threads or waiting (deterministic): a "
               "cycle at each frame's timestamp, so every frame of every device is taken, in "
               "timestamp order (frames due at the same time share a cycle); stops when every "
               "source ran out. For recordings; --duration counts from the first frame")
      ->excludes(steps)
      ->excludes(rate);
  sub.add_option("--events", o.events,
                 "write one JSON line per cycle to this file (with a safety monitor: one per "
                 "change of its state)");
  sub.add_option("--record", o.record,
                 "record every frame the cycles took into this folder (for `replay`)");
  add_view_options(sub, o.view);
}

app::LoadOptions load_options(const LiveOptions& o) {
  app::LoadOptions l;
  if (o.threads > 0) l.threads = o.threads;
  return l;
}

// The monitor's part of the status line and of the summary: its state, why, the arm's speed,
// and how long each state lasted.
class MonitorTrack {
 public:
  void add(const safety::Monitor& m, double t_s) {
    if (last_t_s_ >= 0.0) seconds_[static_cast<int>(state_)] += t_s - last_t_s_;
    last_t_s_ = t_s;
    state_ = m.state();
    if (m.verdict().changed) ++changes_;
  }
  static std::string line(const safety::Monitor& m) {
    const safety::Verdict& v = m.verdict();
    return fmt::format("{}{}{} | arm {:.2f} m/s", safety::name_of(v.state),
                       v.reason.empty() ? "" : ": ", v.reason, m.robot_speed_mps());
  }
  std::string summary() const {
    return fmt::format("safety: {} state changes; RUN {:.1f} s, SLOW {:.1f} s, STOP {:.1f} s\n",
                       changes_, seconds_[0], seconds_[1], seconds_[2]);
  }

 private:
  double seconds_[3] = {0.0, 0.0, 0.0};
  double last_t_s_ = -1.0;
  safety::SafetyState state_ = safety::SafetyState::stop;
  std::uint64_t changes_ = 0;
};

int run_live(app::Application& a, const LiveOptions& o) {
  install_stop_handler();
  StatusPrinter printer;
  FrameRates rates;
  app::RunOptions r;
  r.rate_hz = o.rate_hz;
  r.duration_s = o.duration_s;
  r.max_cycles = o.cycles;
  r.stepped = o.as_fast_as_possible;
  r.frame_steps = o.fast;
  r.start_time_s = o.start_time_s;
  // With a monitor the events are its state changes; without, one line per cycle.
  (a.monitor() != nullptr ? r.state_events : r.events) = o.events;
  r.record_dir = o.record;
  r.stop = &g_stop;
  FoundPeaks found;
  MonitorTrack track;
  std::optional<LiveView> view;
  if (o.view.enabled()) view.emplace(a, o.view);
  r.on_cycle = [&](const app::Application& ap, const app::CycleReport& report) {
    if (view) view->on_cycle(ap, report);
    if (o.on_cycle) o.on_cycle(ap, report);
    found.add(report);
    if (const safety::Monitor* m = ap.monitor()) {
      track.add(*m, report.stamp_s());
      if (m->verdict().changed) {
        printer.event(fmt::format("t {:7.3f} s  {}", report.stamp_s(), MonitorTrack::line(*m)));
      }
    }
  };
  r.on_second = [&](const app::Application& ap, const app::CycleReport& report, double hz) {
    const std::string status =
        status_line(ap.pipeline(), hz, fmt::format("{} | {}", found.take(), rates.text(report)));
    if (const safety::Monitor* m = ap.monitor()) {
      printer.print(fmt::format("t {:.1f} s | {} | {}", report.stamp_s(), MonitorTrack::line(*m),
                                status));
    } else {
      printer.print(status);
    }
  };
  const app::RunSummary s = app::run(a, r);
  printer.finish();
  print_summary(a, s);
  if (a.monitor() != nullptr) fmt::print("{}", track.summary());
  return kOk;
}

int replay_live(const std::string& dir, bool fast, const std::string& events,
                const ViewOptions& view_options) {
  install_stop_handler();
  const std::unique_ptr<app::Application> a = app::load_recording(dir);
  StatusPrinter printer;
  app::ReplayOptions r;
  r.fast = fast;
  r.events = events;
  r.stop = &g_stop;
  std::optional<LiveView> view;
  if (view_options.enabled()) view.emplace(*a, view_options);
  if (view)
    r.on_cycle = [&](const app::Application& ap, const app::CycleReport& report) {
      view->on_cycle(ap, report);
    };
  const auto start = std::chrono::steady_clock::now();
  r.on_progress = [&](const app::Application& ap, const app::CycleReport& report,
                      std::uint64_t done, std::uint64_t total, double hz) {
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double eta =
        done == 0 ? 0.0 : elapsed / static_cast<double>(done) * static_cast<double>(total - done);
    printer.print(fmt::format(
        "replay {}/{} cycles ({:.0f} %), ETA {} | {}", done, total,
        100.0 * static_cast<double>(done) / static_cast<double>(std::max<std::uint64_t>(total, 1)),
        format_eta(eta), status_line(ap.pipeline(), hz, report.found_text())));
  };
  const app::RunSummary s = app::replay(*a, dir, r);
  printer.finish();
  print_summary(*a, s);
  return kOk;
}

io::WorldFile scan_live(app::Application& a, app::ScanOptions options,
                        const std::filesystem::path& out) {
  StatusPrinter printer;
  const auto start = std::chrono::steady_clock::now();
  auto last = start - std::chrono::seconds(1);
  options.on_progress = [&](std::uint64_t done, std::uint64_t total) {
    const auto now = std::chrono::steady_clock::now();
    if (now - last < std::chrono::milliseconds(500) && done != total) return;
    last = now;
    const double elapsed = std::chrono::duration<double>(now - start).count();
    const double eta = elapsed / static_cast<double>(done) * static_cast<double>(total - done);
    printer.print(fmt::format("scan {}/{} cycles ({:.0f} %), ETA {} | voxels this cycle {}", done,
                              total, 100.0 * static_cast<double>(done) / static_cast<double>(total),
                              format_eta(eta), a.pipeline().active_voxels()));
  };
  const app::ScanResult r = app::scan(a, options);
  printer.finish();
  io::write_world(out, r.world);
  // The data scanned: up to --until, or all of a shorter recording.
  const double scanned_s =
      r.cycles == 0 ? 0.0 : static_cast<double>(r.cycles - 1) / a.rate_hz();
  fmt::print(
      "static world: {} voxels from {} cycles ({:.2f} s of data; a voxel seen in {:.0f} % of them "
      "or more, {} lone voxels removed as outliers) -> {}\n",
      r.world.voxels.size(), r.cycles, scanned_s, 100.0 * options.min_fraction, r.outliers,
      out.string());
  for (const app::ScanRegistration& g : r.registrations) {
    if (!g.T_world_sensor) {
      fmt::print("{}: pose by ICP: none of its {} frames registered against the world, none "
                 "merged\n",
                 g.device, g.rejected);
      continue;
    }
    const Eigen::Isometry3d& T = *g.T_world_sensor;
    Eigen::Quaterniond q(T.linear());
    if (q.w() < 0.0) q.coeffs() = -q.coeffs();  // the same rotation, written with w >= 0
    const safety::PoseError moved = safety::pose_error(T, g.T_world_mount);
    fmt::print(
        "{}: pose by ICP: {} frames merged, {} rejected; registered {:.1f} mm and {:.2f} deg from "
        "the mount (frames within {:.1f} mm RMS, fitness {:.3g} m^2), kept in the world file; as a "
        "mount:\n  mount: {{position: "
        "[{:.5f}, {:.5f}, {:.5f}], quaternion: [{:.6f}, {:.6f}, {:.6f}, {:.6f}]}}\n",
        g.device, g.merged, g.rejected, moved.translation_m * 1e3,
        moved.rotation_rad * 180.0 / std::numbers::pi, g.spread_m * 1e3, g.fitness_m2,
        T.translation().x(), T.translation().y(), T.translation().z(), q.w(), q.x(), q.y(), q.z());
  }
  return r.world;
}

app::ValidateRun validate_live(const app::AppLoader& load, app::ValidateOptions options) {
  install_stop_handler();
  StatusPrinter printer;
  const auto start = std::chrono::steady_clock::now();
  auto last = start - std::chrono::seconds(1);
  options.stop = &g_stop;
  options.on_progress = [&](std::size_t done, std::size_t total) {
    const auto now = std::chrono::steady_clock::now();
    if (now - last < std::chrono::milliseconds(500) && done != total) return;
    last = now;
    const double elapsed = std::chrono::duration<double>(now - start).count();
    const std::string eta =
        done == 0 ? "-" : format_eta(elapsed / static_cast<double>(done) * static_cast<double>(total - done));
    printer.print(fmt::format("validate {}/{} scenarios ({:.0f} %), ETA {}", done, total,
                              100.0 * static_cast<double>(done) / static_cast<double>(total), eta));
  };
  app::ValidateRun run = app::validate(load, options);
  printer.finish();
  if (run.results.size() < run.scenarios.size())
    fmt::print(stderr, "stopped: {} of {} scenarios ran\n", run.results.size(), run.scenarios.size());
  return run;
}

app::AppLoader monitor_app_loader(const std::string& config) {
  if (!config.empty())
    return [config](const app::LoadOptions& l) { return app::Application::load_file(config, l); };
  return [text = std::string(app::embedded_monitor_yaml())](const app::LoadOptions& l) {
    return app::Application::load_text(text, "monitor.yaml (built in)", ".", l);
  };
}

WorldForMonitor::WorldForMonitor(std::filesystem::path given, const app::AppLoader& load,
                                 app::LoadOptions scan_options, std::string_view heading)
    : path_(std::move(given)) {
  if (!path_.empty()) return;
  path_ =
      std::filesystem::temp_directory_path() / fmt::format("sensorclouds-world-{}.scw", ::getpid());
  temporary_ = true;
  scan_options.empty_cell = true;
  const auto scanning = load(scan_options);
  fmt::print("{}\n", heading);
  scan_live(*scanning, {}, path_);
}

WorldForMonitor::~WorldForMonitor() {
  std::error_code ec;
  if (temporary_) std::filesystem::remove(path_, ec);
}

}  // namespace sc::cli
