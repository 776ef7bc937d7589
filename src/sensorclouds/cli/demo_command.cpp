// sensorclouds demo: the safety monitor's whole story in the simulated robot cell
// (configs/monitor.yaml, compiled in): the empty cell's static world is scanned over one arm
// programme, then, in real time, the person walks in, the arm slows and stops, the person
// leaves and the arm resumes.
#include <fmt/core.h>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/embedded_cell.hpp"
#include "sensorclouds/cli/commands.hpp"
#include "sensorclouds/cli/status_line.hpp"

namespace sc::cli {

Command add_demo(CLI::App& app) {
  auto o = std::make_shared<LiveOptions>();
  CLI::App* sub = app.add_subcommand(
      "demo",
      "The HRC safety monitor in the simulated robot cell (RGB-D + laser + thermal, a UR5 on "
      "its controller): scan the static world, then watch a person walk in and out until Ctrl-C "
      "(or --duration)");
  add_live_options(*sub, *o);
  sub->footer(
      "The application is configs/monitor.yaml, compiled in; the person enters at 2 s, stands "
      "by the arm from about 5.5 s to 10.5 s and is gone by 14 s (every 30 s). The world is "
      "scanned into a temporary file first (about 9 s of data, as fast as possible).\n"
      "Examples:\n  sensorclouds demo --duration 30\n"
      "  sensorclouds demo --view        # and open http://127.0.0.1:8765/ in a browser\n"
      "  sensorclouds demo --duration 30 --events events.jsonl\n"
      "  sensorclouds demo --as-fast-as-possible --duration 30\n"
      "Step by step with files: sensorclouds scan / sensorclouds monitor (see their --help).");
  return [o] {
    const app::AppLoader load = monitor_app_loader("");
    const WorldForMonitor world("", load, load_options(*o),
                                "1. scanning the empty cell's static world over one arm programme");
    app::LoadOptions l = load_options(*o);
    l.world = world.path();
    const auto application = load(l);
    fmt::print("2. monitoring: every change of state below, the live state on the status line\n");
    return run_live(*application, *o);
  };
}

}  // namespace sc::cli
