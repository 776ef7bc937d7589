// sensorclouds run CONFIG.yaml: any application file, in real time or stepped.
#include <fmt/core.h>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/cli/commands.hpp"
#include "sensorclouds/cli/status_line.hpp"

namespace sc::cli {

Command add_run(CLI::App& app) {
  struct Options {
    std::string config;
    LiveOptions live;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand("run", "Run an application described in a YAML file");
  sub->add_option("config", o->config, "application file (YAML)")->required();
  add_live_options(*sub, o->live);
  sub->footer(
      "Examples:\n  sensorclouds run configs/cell.yaml --duration 10\n"
      "  sensorclouds run configs/cell.yaml --as-fast-as-possible --cycles 300 --events "
      "events.jsonl\n  sensorclouds run my_cell.yaml --record log && sensorclouds replay log\n"
      "  sensorclouds run configs/cell.yaml --view 0.0.0.0:8765   # the viewer, for the network");
  return [o] {
    const auto application = app::Application::load_file(o->config, load_options(o->live));
    fmt::print("{}", application->describe());
    return run_live(*application, o->live);
  };
}

}  // namespace sc::cli
