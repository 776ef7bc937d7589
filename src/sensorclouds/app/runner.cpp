#include "sensorclouds/app/runner.hpp"

#include <fmt/core.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <exception>
#include <memory>
#include <mutex>
#include <optional>
#include <thread>

#include "sensorclouds/app/model_snapshot.hpp"
#include "sensorclouds/app/recorder.hpp"

namespace sc::app {
namespace {

// Simulated sensors render their frames on the CPU. Rendered on another core, a 640x480 frame
// reaches the cycle through that core's cache, which on a small machine costs more than the
// insert itself; so the cycle thread and the rendering threads share one core, the renderers
// at a lower priority (nice 10, per thread on Linux; lowering needs no privileges), and a
// pipeline with several threads keeps its workers on the other cores. Best effort: where the
// system refuses, threads stay as they were.
class SharedCore {
 public:
  // Pins the calling (cycle) thread to the core it runs on, and keeps the pipeline's workers
  // (with several threads) off it; restored by the destructor.
  explicit SharedCore(Pipeline& pipeline) : pipeline_(pipeline) {
    const int cpu = ::sched_getcpu();
    if (cpu < 0 || ::sched_getaffinity(0, sizeof(saved_), &saved_) != 0) return;
    CPU_ZERO(&core_);
    CPU_SET(cpu, &core_);
    pinned_ = ::sched_setaffinity(0, sizeof(core_), &core_) == 0;
    if (pinned_) pipeline_.keep_workers_off(cpu);
  }
  ~SharedCore() {
    if (!pinned_) return;
    (void)::sched_setaffinity(0, sizeof(saved_), &saved_);
    pipeline_.keep_workers_off(-1);
  }
  SharedCore(const SharedCore&) = delete;
  SharedCore& operator=(const SharedCore&) = delete;

  // From a rendering thread: onto the cycle's core, below its priority.
  void join_as_renderer() const {
    if (pinned_) (void)::sched_setaffinity(0, sizeof(core_), &core_);
    (void)::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 10);
  }

 private:
  Pipeline& pipeline_;
  cpu_set_t saved_{};
  cpu_set_t core_{};
  bool pinned_ = false;
};

using Seconds = std::chrono::duration<double>;
using SteadyClock = std::chrono::steady_clock;

SteadyClock::time_point at(SteadyClock::time_point start, double t_s) {
  return start + std::chrono::duration_cast<SteadyClock::duration>(Seconds(t_s));
}

bool stopped(const std::atomic<bool>* stop) {
  return stop != nullptr && stop->load(std::memory_order_relaxed);
}

// Sleeps until `when`, waking at least every 20 ms to look at the flags.
bool sleep_until(SteadyClock::time_point when, const std::atomic<bool>& halt,
                 const std::atomic<bool>* stop) {
  for (;;) {
    if (halt.load(std::memory_order_relaxed) || stopped(stop)) return false;
    const auto now = SteadyClock::now();
    if (now >= when) return true;
    std::this_thread::sleep_until(std::min(when, now + std::chrono::milliseconds(20)));
  }
}

// The outputs of every cycle: events, periodic exports, the recording.
class CycleOutputs {
 public:
  CycleOutputs(const Application& app, const std::filesystem::path& events_override,
               const std::filesystem::path& record_dir,
               const std::filesystem::path& state_events = {}) {
    if (!state_events.empty()) state_events_ = std::make_unique<EventsWriter>(state_events);
    const std::filesystem::path events =
        events_override.empty() ? app.outputs().events : events_override;
    if (!events.empty()) events_ = std::make_unique<EventsWriter>(events);
    if (!record_dir.empty()) recorder_ = std::make_unique<Recorder>(record_dir, app);
    next_export_.assign(app.outputs().exports.size(), 0.0);
  }

  void after_cycle(Application& app, const CycleReport& report, double wall_s) {
    if (state_events_ && app.monitor() != nullptr && app.monitor()->verdict().changed)
      state_events_->write_line(app.monitor()->event_json(report.stamp_s()));
    if (recorder_) recorder_->record(app, report, wall_s);
    if (events_) events_->write(report, app.pipeline());
    const auto& exports = app.outputs().exports;
    for (std::size_t i = 0; i < exports.size(); ++i) {
      if (report.stamp_s() + 1e-9 < next_export_[i]) continue;
      write_export(app, exports[i], report.cycle());
      next_export_[i] = report.stamp_s() + exports[i].every_s;
    }
  }

  void close() {
    if (recorder_) recorder_->close();
    events_.reset();
    state_events_.reset();
  }

 private:
  std::unique_ptr<EventsWriter> events_;
  std::unique_ptr<Recorder> recorder_;
  std::vector<double> next_export_;
  std::unique_ptr<EventsWriter> state_events_;
};

// The safety monitor around a cycle: the robot and regions placed before, the evaluation and
// the decision after (with the frames the cycle took).
void monitor_before(Application& app, double t) {
  if (safety::Monitor* m = app.monitor()) m->before_cycle(t);
}

void monitor_after(Application& app, const CycleReport& report, double t) {
  safety::Monitor* m = app.monitor();
  if (m == nullptr) return;
  fill_monitor_frames(app, report);
  const double cycle_s = static_cast<double>(app.pipeline().timing(StageId::cycle).last_ns()) * 1e-9;
  m->after_cycle(t, app.monitor_frames(), cycle_s);
}

void fill_frames(const CycleReport& report, RunSummary& s) {
  s.frames.clear();
  for (const DeviceCycle& d : report.devices()) s.frames.emplace_back(d.name, d.frames_total);
}

}  // namespace

// How long after its time a real-time cycle starts.
constexpr double kCyclePhaseS = 0.002;

RunSummary run(Application& app, const RunOptions& options) {
  const double rate = options.rate_hz > 0.0 ? options.rate_hz : app.rate_hz();
  const bool stepped = options.stepped || options.frame_steps;
  for (const AppDevice& d : app.devices()) {
    if (stepped && d.source->live())
      throw std::invalid_argument(
          fmt::format("device '{}' is fed by {}: its frames come in real time, so a stepped or "
                      "as-fast-as-possible run would take none of them",
                      d.device->name(), d.source->describe()));
  }
  // Where the data starts (a recording's first stamp; 0 for the simulated cell): the first
  // cycle's time, and in real time the wall clock's start.
  const double t0 =
      options.start_time_s ? *options.start_time_s : app.next_frame_time().value_or(0.0);
  CycleOutputs outputs(app, options.events, options.record_dir, options.state_events);
  CycleReport report(app);
  RunSummary summary;

  std::atomic<bool> halt{false};
  std::mutex error_mutex;
  std::exception_ptr error;
  std::vector<std::thread> producers;
  std::optional<SharedCore> shared_core;
  const auto start = SteadyClock::now();
  if (!stepped) {
    for (const AppDevice& d : app.devices()) {
      if (d.source->computes_frames() && !shared_core) shared_core.emplace(app.pipeline());
    }
    for (AppDevice& d : app.devices()) {
      producers.emplace_back([&, source = d.source.get(), device = d.device] {
        if (source->computes_frames()) shared_core->join_as_renderer();
        try {
          for (;;) {
            const std::optional<double> due = source->next_time();
            if (!due ||
                !sleep_until(at(start, *due - t0 - source->lead_s()), halt, options.stop))
              return;
            source->prepare_next(*device);
            if (!sleep_until(at(start, *due - t0), halt, options.stop)) return;
            source->publish_prepared(*device);
            const double now = t0 + Seconds(SteadyClock::now() - start).count();
            if (now > *due + 0.5) source->skip_to(now);  // far behind: drop what is stale
          }
        } catch (...) {
          std::lock_guard lock(error_mutex);
          if (!error) error = std::current_exception();
          halt = true;
        }
      });
    }
  }
  const auto stop_producers = [&] {
    halt = true;
    for (std::thread& t : producers) t.join();
    producers.clear();
  };

  try {
    auto last_second = start;
    std::uint64_t cycles_at_second = 0;
    for (std::uint64_t k = 0;; ++k) {
      if (stopped(options.stop) || halt) break;
      if (options.max_cycles > 0 && summary.cycles >= options.max_cycles) break;
      double t = t0 + static_cast<double>(k) / rate;
      if (options.frame_steps) {
        const std::optional<double> next = app.next_frame_time();
        if (!next) break;  // every source ran out
        t = *next;
      }
      if (options.duration_s > 0.0 && t - t0 >= options.duration_s) break;
      if (stepped) {
        for (AppDevice& d : app.devices()) d.source->publish_due(*d.device, t);
      } else {
        // A cycle starts a little after its time, so that the frames stamped then (published
        // at their timestamps) are there to take.
        if (!sleep_until(at(start, t - t0 + kCyclePhaseS), halt, options.stop)) break;
        const double now = Seconds(SteadyClock::now() - start).count() - kCyclePhaseS;
        if (now - (t - t0) >= 1.0 / rate) {
          // A period or more late: count it, and skip the cycles that can no longer run.
          ++summary.late_cycles;
          k = static_cast<std::uint64_t>(std::floor(now * rate));
          t = t0 + static_cast<double>(k) / rate;
        }
      }
      monitor_before(app, t);
      app.pipeline().execute();
      ++summary.cycles;
      summary.sim_s = t;
      report.update(app, t);
      monitor_after(app, report, t);
      outputs.after_cycle(app, report, Seconds(SteadyClock::now() - start).count());
      if (options.on_cycle) options.on_cycle(app, report);
      const auto now = SteadyClock::now();
      if (options.on_second && now - last_second >= std::chrono::seconds(1)) {
        const double hz = static_cast<double>(summary.cycles - cycles_at_second) /
                          Seconds(now - last_second).count();
        options.on_second(app, report, hz);
        last_second = now;
        cycles_at_second = summary.cycles;
      }
    }
  } catch (...) {
    stop_producers();
    throw;
  }
  stop_producers();
  if (error) std::rethrow_exception(error);
  outputs.close();
  summary.wall_s = Seconds(SteadyClock::now() - start).count();
  fill_frames(report, summary);
  return summary;
}

std::unique_ptr<Application> load_recording(const std::filesystem::path& dir,
                                            const LoadOptions& options) {
  LoadOptions o = options;
  o.replay_dir = dir;
  return Application::load_file(dir / "app.yaml", o);
}

RunSummary replay(Application& app, const std::filesystem::path& dir,
                  const ReplayOptions& options) {
  const std::vector<RecordedCycle> cycles = read_cycles(dir);
  std::map<std::string, std::pair<ReplaySource*, Device*>> devices;
  for (AppDevice& d : app.devices()) {
    auto* source = dynamic_cast<ReplaySource*>(d.source.get());
    if (source == nullptr)
      throw std::invalid_argument("replay needs an application loaded with load_recording()");
    devices[d.device->name()] = {source, d.device};
  }
  CycleOutputs outputs(app, options.events, {}, options.state_events);
  CycleReport report(app);
  RunSummary summary;
  const std::atomic<bool> never{false};
  const auto start = SteadyClock::now();
  auto last_second = start;
  std::uint64_t cycles_at_second = 0;
  for (const RecordedCycle& c : cycles) {
    if (stopped(options.stop)) break;
    if (!options.fast && !sleep_until(at(start, c.wall_s), never, options.stop)) break;
    for (const auto& [name, sequence] : c.frames) {
      const auto it = devices.find(name);
      if (it == devices.end()) {
        throw io::FileError(dir / "cycles.csv",
                            fmt::format("cycle {} took a frame of device '{}', which the "
                                        "application does not have",
                                        c.cycle, name));
      }
      it->second.first->publish_sequence(*it->second.second, sequence);
    }
    monitor_before(app, c.stamp_s);
    app.pipeline().execute();
    ++summary.cycles;
    summary.sim_s = c.stamp_s;
    report.update(app, c.stamp_s);
    monitor_after(app, report, c.stamp_s);
    outputs.after_cycle(app, report, Seconds(SteadyClock::now() - start).count());
    if (options.on_cycle) options.on_cycle(app, report);
    const auto now = SteadyClock::now();
    if (options.on_progress &&
        (now - last_second >= std::chrono::seconds(1) || summary.cycles == cycles.size())) {
      const double hz = static_cast<double>(summary.cycles - cycles_at_second) /
                        std::max(1e-9, Seconds(now - last_second).count());
      options.on_progress(app, report, summary.cycles, cycles.size(), hz);
      last_second = now;
      cycles_at_second = summary.cycles;
    }
  }
  outputs.close();
  summary.wall_s = Seconds(SteadyClock::now() - start).count();
  fill_frames(report, summary);
  return summary;
}

}  // namespace sc::app
