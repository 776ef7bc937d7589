// sensorclouds demo: the paper's Listing 1 cell (configs/cell.yaml, compiled in) on the
// simulated robot cell's RGB-D camera, laser scanner and thermal camera, in real time.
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
      "Run the simulated robot cell (RGB-D + laser + thermal, the thermal filter marking skin) "
      "until Ctrl-C (or --duration)");
  add_live_options(*sub, *o);
  sub->footer(
      "The application is configs/cell.yaml, compiled in; `sensorclouds run` takes any such "
      "file.\nExamples:\n  sensorclouds demo --duration 10\n"
      "  sensorclouds demo --duration 5 --events events.jsonl --record cell_log\n"
      "  sensorclouds replay cell_log --fast");
  return [o] {
    const auto application = app::Application::load_text(
        std::string(app::embedded_cell_yaml()), "cell.yaml (built in)", ".", load_options(*o));
    fmt::print("{}", application->describe());
    return run_live(*application, *o);
  };
}

}  // namespace sc::cli
