// sensorclouds bench: our cycle against PCL and OctoMap on the same points, in one process.
#include <fmt/core.h>

#include <cstdio>
#include <fstream>

#include "sensorclouds/cli/alloc_counter.hpp"
#include "sensorclouds/cli/bench_dds.hpp"
#include "sensorclouds/cli/bench_report.hpp"
#include "sensorclouds/cli/bench_workloads.hpp"
#include "sensorclouds/cli/commands.hpp"

namespace sc::cli {

Command add_bench(CLI::App& app) {
  auto o = std::make_shared<BenchOptions>();
  auto json = std::make_shared<std::string>();
  std::vector<std::string> names;
  for (std::string_view n : bench_workload_names()) names.emplace_back(n);
  std::string all;
  for (const std::string& n : names) {
    all.append(all.empty() ? "" : ", ");
    all.append(n);
  }
  CLI::App* sub = app.add_subcommand(
      "bench", "Race our cycle against PCL and OctoMap on the same points, in one process");
  sub->add_option("workloads", o->workloads, "workloads to run (default: all): " + all)
      ->check(CLI::IsMember(names));
  sub->add_option("--cloud", o->cloud_path,
                  "PCD file for the insert workloads instead of the simulated camera (its finite "
                  "points, as world coordinates); insert-small and insert-full then run once, as "
                  "insert-cloud")
      ->check(CLI::ExistingFile);
  sub->add_option("--reps", o->reps,
                  "timed repetitions of every measurement (default: 200 for the fast ones, 100 "
                  "for insert-full, 20 for occupancy, process-dense, scale and icp)")
      ->check(CLI::Range(1, 1000000));
  sub->add_option("--slow-reps", o->slow_reps,
                  "timed repetitions of OctoMap's ray casting (default 5; about 1.5 s each)")
      ->check(CLI::Range(1, 1000000));
  sub->add_option("--threads", o->threads, "worker threads of our pipelines (scale runs 1 and 2)")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  sub->add_option("--json", *json, "also write the results as JSON to this file");
  sub->footer(
      "Every measurement runs after a warm-up and reports median, p99 and max; the peers run on\n"
      "the same points in this process. A timed cycle that allocates makes the bench fail.\n"
      "Examples:\n"
      "  sensorclouds bench --json results.json\n"
      "  sensorclouds bench insert-small occupancy --reps 50\n"
      "  sensorclouds bench insert-small --cloud scan.pcd");

  return [o, json]() -> int {
    const BenchReport report = run_bench(*o, stderr);
    fmt::print("{}", human_table(report));
    std::fflush(stdout);
    if (!json->empty()) {
      std::ofstream out(*json);
      out << to_json(report);
      out.close();
      if (!out) {
        fmt::print(stderr, "sensorclouds: error: {}: cannot write the JSON results\n", *json);
        return kFailed;
      }
    }
    if (!alloc_counter_active()) {
      fmt::print(stderr,
                 "sensorclouds bench: warning: this build does not count allocations (sanitizer "
                 "build); the no-allocation check did not run\n");
    }
    int status = kOk;
    for (const WorkloadResult& w : report.workloads) {
      if (w.timed_allocations != 0) {
        fmt::print(stderr,
                   "sensorclouds bench: error: {} ({}): {} heap allocations inside timed cycles\n",
                   w.workload, w.label, w.timed_allocations);
        status = kFailed;
      }
    }
    return status;
  };
}

Command add_bench_dds_peer(CLI::App& app) {
  auto args = std::make_shared<std::vector<std::string>>();
  CLI::App* sub = app.add_subcommand("bench-dds-peer", "the DDS bench's publisher process");
  sub->group("");  // hidden: `bench dds` starts it
  sub->add_option("args", *args)->required();
  return [args] { return run_dds_peer(*args); };
}

}  // namespace sc::cli
