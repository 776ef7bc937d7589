// sensorclouds validate APP.yaml --scenarios N --seed S: the validation kit (app/validate.hpp)
// with progress and an ETA, a table of misses, false stops, response times and faults, and
// the same as JSON.
#include <fmt/core.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <system_error>
#include <unistd.h>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/embedded_cell.hpp"
#include "sensorclouds/app/validate.hpp"
#include "sensorclouds/cli/commands.hpp"
#include "sensorclouds/cli/status_line.hpp"
#include "sensorclouds/cli/validate_report.hpp"

namespace sc::cli {

Command add_validate(CLI::App& app) {
  struct Options {
    std::string config, world, json;
    std::size_t scenarios = 100;
    std::optional<std::size_t> faults;
    std::uint64_t seed = 1;
    unsigned jobs = 0;
    std::optional<std::size_t> only;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "validate", "Validate a safety monitor in the simulated cell: randomized approaches and "
                  "injected faults against the cell's ground truth (misses, false stops, "
                  "response times, faults that reached STOP in time)");
  sub->add_option("config", o->config,
                  "application file on the simulated cell with a safety: section (default: the "
                  "built-in configs/monitor.yaml)");
  sub->add_option("--scenarios", o->scenarios, "randomized approaches")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--faults", o->faults, "fault injections (default: scenarios / 10, at least 1)");
  sub->add_option("--seed", o->seed, "draws every scenario (the same seed, the same scenarios)")
      ->capture_default_str();
  sub->add_option("--world", o->world,
                  "static world from `sensorclouds scan` (default: scanned first, into a "
                  "temporary file)");
  sub->add_option("--jobs", o->jobs, "scenarios run in parallel (default: one per core)");
  sub->add_option("--only", o->only,
                  "run only this scenario (its index in the JSON report) of those the seed and "
                  "counts draw");
  sub->add_option("--json", o->json, "also write the report, every scenario included, as JSON");
  sub->footer(
      "Approaches at 0.5 to 2.0 m/s: walk in, start unseen by a sensor, along the camera's axis, "
      "stand still inside, a 70 mm leg only the laser sees, pass by; faults: a safety sensor's "
      "frames dropped, frozen, repeated, reordered, delayed, a masked camera, NaN joints. Exit "
      "code 0 when every limit holds, 1 otherwise.\nExamples:\n"
      "  sensorclouds validate --scenarios 100\n"
      "  sensorclouds validate configs/monitor.yaml --scenarios 1000 --seed 7 --json v.json\n"
      "  sensorclouds validate --scenarios 1000 --seed 7 --only 424   # one of those again");
  return [o] {
    const app::AppLoader load = monitor_app_loader(o->config);
    const WorldForMonitor world(o->world, load, {}, "scanning the empty cell's static world");
    app::ValidateOptions v;
    v.approaches = o->scenarios;
    v.faults = o->faults.value_or(std::max<std::size_t>(1, o->scenarios / 10));
    v.seed = o->seed;
    v.jobs = o->jobs;
    v.only = o->only;
    v.world = world.path();
    const app::ValidateRun run = validate_live(load, v);
    const ValidateSummary s = summarize(run);
    fmt::print("{}", validation_table(run, s));
    if (!o->json.empty()) {
      std::ofstream f(o->json);
      f << validation_json(run, s, o->seed) << '\n';
      if (!f) throw io::FileError(o->json, "cannot write the report");
    }
    return s.passed && run.results.size() == run.scenarios.size() ? kOk : kFailed;
  };
}

}  // namespace sc::cli
