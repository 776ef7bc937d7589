// sensorclouds describe CONFIG.yaml: the application and its built pipeline: devices, stages in
// order, modules, fields with types and lifetimes, memory.
#include <fmt/core.h>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/cli/commands.hpp"

namespace sc::cli {

Command add_describe(CLI::App& app) {
  auto config = std::make_shared<std::string>();
  CLI::App* sub = app.add_subcommand(
      "describe", "Build an application file's pipeline and describe it (nothing runs)");
  sub->add_option("config", *config, "application file (YAML)")->required();
  sub->footer("Example:\n  sensorclouds describe configs/cell.yaml");
  return [config] {
    fmt::print("{}", app::Application::load_file(*config)->describe());
    return kOk;
  };
}

}  // namespace sc::cli
