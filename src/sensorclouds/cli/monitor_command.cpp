// sensorclouds scan APP.yaml --out world.scw: the static world over the first seconds of data.
// sensorclouds monitor APP.yaml --world world.scw: the safety monitor, live or stepped.
#include <fmt/core.h>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/cli/commands.hpp"
#include "sensorclouds/cli/status_line.hpp"

namespace sc::cli {

Command add_scan(CLI::App& app) {
  struct Options {
    std::string config, out;
    app::ScanOptions scan;
    std::uint64_t seed = 0;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "scan", "Build the static world a safety monitor compares against, from an application's "
              "sensors over its first seconds of data (the robot left out)");
  sub->add_option("config", o->config, "application file with a safety: section")->required();
  sub->add_option("--out", o->out, "world file to write (.scw), atomically")->required();
  sub->add_option("--until", o->scan.until_s,
                  "seconds of data to scan, from the first frame (a recording's first stamp)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--min-fraction", o->scan.min_fraction,
                  "a voxel is static when seen in at least this fraction of the cycles")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 1.0));
  sub->add_option("--seed", o->seed, "the simulated cell's noise seed (default: the file's)");
  sub->footer(
      "The sensors are the file's safety.sensors; frames are taken in data time, as fast as "
      "possible. Scan over the robot's whole programme, so that what its links hide at one pose "
      "is seen at another; the simulated cell is scanned without its person. A recording is "
      "scanned at the file's options.rate (give the recording's).\nExamples:\n"
      "  sensorclouds scan configs/monitor.yaml --out cell.scw\n"
      "  sensorclouds monitor configs/monitor.yaml --world cell.scw --duration 30\n"
      "  sensorclouds scan configs/recording.yaml --out rec.scw --until 1.0");
  return [o] {
    app::LoadOptions l;
    if (o->seed != 0) l.seed = o->seed;
    l.empty_cell = true;  // a cell is scanned empty; the simulated one without its person
    const auto application = app::Application::load_file(o->config, l);
    if (application->monitor() == nullptr) {
      throw std::invalid_argument(
          fmt::format("{}: scan needs a safety: section (its sensors and its robot)", o->config));
    }
    if (application->monitor()->has_world()) {
      throw std::invalid_argument(fmt::format(
          "{}: safety.world is set; scan builds the world, so leave it out here", o->config));
    }
    scan_live(*application, o->scan, o->out);
    return kOk;
  };
}

Command add_monitor(CLI::App& app) {
  struct Options {
    std::string config, world;
    LiveOptions live;
    bool empty_cell = false;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "monitor", "Run the HRC safety monitor of an application: RUN / SLOW / STOP with its "
                 "reason, commands to the robot, one JSON line per change of state");
  sub->add_option("config", o->config, "application file with a safety: section")->required();
  sub->add_option("--world", o->world,
                  "static world from `sensorclouds scan` (default: the file's safety.world; "
                  "without one the monitor stays in STOP)");
  add_live_options(*sub, o->live);
  sub->add_flag("--empty-cell", o->empty_cell,
                "the simulated cell without its person (every STOP or SLOW is then a false one)");
  sub->footer(
      "Examples:\n  sensorclouds scan configs/monitor.yaml --out cell.scw\n"
      "  sensorclouds monitor configs/monitor.yaml --world cell.scw --duration 30 --events "
      "events.jsonl\n"
      "  sensorclouds monitor configs/monitor.yaml --world cell.scw --as-fast-as-possible "
      "--duration 30\n"
      "  sensorclouds monitor configs/monitor.yaml --world cell.scw --view   # and open "
      "http://127.0.0.1:8765/\n"
      "  sensorclouds monitor configs/monitor.yaml --world cell.scw --empty-cell "
      "--as-fast-as-possible --duration 600\n"
      "  sensorclouds monitor configs/recording.yaml --world rec.scw --fast --events "
      "events.jsonl   # a recording, every frame in timestamp order; t is data time");
  return [o] {
    app::LoadOptions l = load_options(o->live);
    l.world = o->world;
    l.empty_cell = o->empty_cell;
    const auto application = app::Application::load_file(o->config, l);
    if (application->monitor() == nullptr) {
      throw std::invalid_argument(
          fmt::format("{}: the file has no safety: section to monitor", o->config));
    }
    if (!application->monitor()->has_world()) {
      fmt::print(stderr,
                 "sensorclouds: warning: no static world (--world): the monitor stays in STOP\n");
    }
    fmt::print("{}", application->describe());
    return run_live(*application, o->live);
  };
}

}  // namespace sc::cli
