// sensorclouds: one command line for the SensorClouds framework.
#include <fmt/core.h>

#include <CLI/CLI.hpp>
#include <exception>
#include <map>

#include "sensorclouds/cli/commands.hpp"
#include "sensorclouds/io/pcd.hpp"

int main(int argc, char** argv) {
  CLI::App app{"SensorClouds: fuse robot sensor data into one voxel model in real time",
               "sensorclouds"};
  app.footer(
      "Examples:\n"
      "  sensorclouds demo --duration 30\n"
      "  sensorclouds scan configs/monitor.yaml --out cell.scw\n"
      "  sensorclouds monitor configs/monitor.yaml --world cell.scw --events events.jsonl\n"
      "  sensorclouds validate --scenarios 100\n"
      "  sensorclouds run configs/cell.yaml --duration 10 --events events.jsonl --record log\n"
      "  sensorclouds replay log --fast\n"
      "  sensorclouds describe configs/cell.yaml\n"
      "  sensorclouds voxelize scan.pcd --resolution 0.01 --voxels 512 --origin center --out "
      "scan_1cm.pcd\n"
      "Run 'sensorclouds COMMAND --help' for a command's options.");
  app.require_subcommand(1);
  std::map<CLI::App*, sc::cli::Command> commands;
  for (auto add :
       {sc::cli::add_demo, sc::cli::add_scan, sc::cli::add_monitor, sc::cli::add_node,
        sc::cli::add_validate, sc::cli::add_run, sc::cli::add_replay, sc::cli::add_describe,
        sc::cli::add_voxelize, sc::cli::add_bench, sc::cli::add_bench_dds_peer}) {
    CLI::App* before = app.get_subcommands({}).empty() ? nullptr : app.get_subcommands({}).back();
    sc::cli::Command run = add(app);
    CLI::App* sub = app.get_subcommands({}).back();
    if (sub != before) commands[sub] = std::move(run);
  }
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? sc::cli::kOk : sc::cli::kBadInput;
  }
  try {
    for (auto& [sub, run] : commands) {
      if (sub->parsed()) return run();
    }
  } catch (const sc::io::FileError& e) {
    fmt::print(stderr, "sensorclouds: error: {}\n", e.what());
    return sc::cli::kBadInput;
  } catch (const std::invalid_argument& e) {
    fmt::print(stderr, "sensorclouds: error: {}\n", e.what());
    return sc::cli::kBadInput;
  } catch (const std::exception& e) {
    fmt::print(stderr, "sensorclouds: error: {}\n", e.what());
    return sc::cli::kFailed;
  }
  return sc::cli::kFailed;
}
