// The CLI's subcommands. Each registers its options on the app and returns the exit code.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>

namespace sc::cli {

/// Exit codes: 0 success, 1 failure at run time, 2 bad input (arguments or files).
enum Exit : int { kOk = 0, kFailed = 1, kBadInput = 2 };

using Command = std::function<int()>;

Command add_voxelize(CLI::App& app);
Command add_demo(CLI::App& app);
/// `run CONFIG.yaml`, `replay DIR`, `describe CONFIG.yaml`: applications from YAML files.
Command add_run(CLI::App& app);
Command add_replay(CLI::App& app);
Command add_describe(CLI::App& app);
/// `scan CONFIG.yaml --out W.scw` and `monitor CONFIG.yaml --world W.scw`: the safety monitor.
Command add_scan(CLI::App& app);
Command add_monitor(CLI::App& app);
/// `validate [CONFIG.yaml] --scenarios N`: the safety monitor's validation kit.
Command add_validate(CLI::App& app);
/// `node sensor --sim rgbd` and `node monitor`: one application split over processes and
/// machines, its frames on ROS 2 topics over DDS (node_command.cpp).
Command add_node(CLI::App& app);
/// `sensorclouds bench`: our cycle against PCL and OctoMap (bench_command.cpp).
Command add_bench(CLI::App& app);
/// The DDS bench's publisher, a process `bench dds` starts (hidden).
Command add_bench_dds_peer(CLI::App& app);

}  // namespace sc::cli
