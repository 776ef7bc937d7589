// sensorclouds demo: the embedded default application on simulated sensors, no hardware.
//
// For now the cell is the benchmark scene seen by a simulated overhead depth camera and a
// floor-level scan of the same cell; a mean aggregator fuses x, y, z and a range filter marks
// the voxels between 1.0 and 1.9 m above the floor (where a standing person's torso is).
#include <fmt/core.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <thread>

#include "sensorclouds/cli/commands.hpp"
#include "sensorclouds/cli/status_line.hpp"
#include "sensorclouds/core/sensor_cloud.hpp"
#include "sensorclouds/modules/export.hpp"
#include "sensorclouds/modules/mean.hpp"
#include "sensorclouds/modules/points_inserter.hpp"
#include "sensorclouds/modules/range_filter.hpp"
#include "sensorclouds/sim/bench_scene.hpp"

namespace sc::cli {
namespace {

std::atomic<bool> g_stop{false};
extern "C" void on_signal(int) {
  g_stop.store(true);
}

}  // namespace

Command add_demo(CLI::App& app) {
  struct Options {
    double duration_s = 0.0;
    double rate_hz = 30.0;
    int threads = 1;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub =
      app.add_subcommand("demo", "Run the simulated robot cell until Ctrl-C (or --duration)");
  sub->add_option("--duration", o->duration_s, "seconds to run; 0 runs until Ctrl-C")
      ->capture_default_str();
  sub->add_option("--rate", o->rate_hz, "cycles per second")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  sub->add_option("--threads", o->threads, "worker threads")
      ->capture_default_str()
      ->check(CLI::Range(1, 256));
  sub->footer("Example:\n  sensorclouds demo --duration 10");

  return [o] {
    std::signal(SIGINT, on_signal);
    std::signal(SIGTERM, on_signal);
    const sim::BenchCloud camera_cloud = sim::make_bench_cloud_full();
    const std::vector<FrameColumn> columns = {{"x", FieldType::f32, camera_cloud.x.data()},
                                              {"y", FieldType::f32, camera_cloud.y.data()},
                                              {"z", FieldType::f32, camera_cloud.z.data()}};
    SensorCloud cloud(
        256, 0.025, Origin::center(),
        PipelineOptions{.block_capacity = 32768, .active_capacity = 262144, .threads = o->threads});
    Device camera("rgbd", xyz_fields(), camera_cloud.T_world_sensor);
    camera.register_inserter<PointsInserter>();
    ExportBuffer band(65536);
    cloud.add_devices(camera)
        .complete_device_registration()
        .register_aggregator<Mean>({"x", "y", "z"})
        .register_processor(RangeFilter{.field = "z", .lo = 1.0f, .hi = 1.9f, .mask = "band"})
        .register_processor(Export{.mask = "band", .fields = {"x", "y", "z"}, .out = &band});
    cloud.build_pipeline();
    fmt::print("{}", cloud.pipeline().describe());

    const bool tty = isatty(fileno(stdout)) != 0;
    const auto period = std::chrono::duration<double>(1.0 / o->rate_hz);
    const auto start = std::chrono::steady_clock::now();
    auto next = start, last_print = start;
    std::uint64_t cycles_at_print = 0, seq = 0;
    while (!g_stop.load()) {
      const auto now = std::chrono::steady_clock::now();
      if (o->duration_s > 0 && now - start >= std::chrono::duration<double>(o->duration_s)) break;
      camera.submit({std::chrono::duration<double>(now - start).count(), seq++, camera_cloud.size(),
                     columns});
      cloud.execute_pipeline();
      if (now - last_print >= std::chrono::seconds(1)) {
        const double hz = static_cast<double>(cloud.pipeline().cycles() - cycles_at_print) /
                          std::chrono::duration<double>(now - last_print).count();
        const std::string line =
            status_line(cloud.pipeline(), hz, fmt::format("band {} voxels", band.size()));
        if (tty) {
          fmt::print("\r{}\x1b[K", line);
        } else {
          fmt::print("{}\n", line);
        }
        std::fflush(stdout);
        last_print = now;
        cycles_at_print = cloud.pipeline().cycles();
      }
      next += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
      std::this_thread::sleep_until(next);
    }
    const std::string line =
        status_line(cloud.pipeline(), 0.0, fmt::format("band {} voxels", band.size()));
    fmt::print("{}{}\n", tty ? "\r" : "", line);
    return kOk;
  };
}

}  // namespace sc::cli
