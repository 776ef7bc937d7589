// The core's real-time cycle against PCL's VoxelGrid, on the project's benchmark cloud: 43,941
// points of a simulated depth camera, mean of x, y, z into 256^3 voxels at 2.5 cm, centred.
// Both run in this process on the same points; compare the medians of the repetitions:
//   build/bin/sc_core_bench --benchmark_repetitions=20 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <memory>

#include "pcl_peer.hpp"
#include "sensorclouds/core/sensor_cloud.hpp"
#include "sensorclouds/modules/log_odds.hpp"
#include "sensorclouds/modules/mean.hpp"
#include "sensorclouds/modules/occupancy_rays.hpp"
#include "sensorclouds/modules/points_inserter.hpp"
#include "sensorclouds/modules/range_filter.hpp"
#include "sensorclouds/sim/bench_scene.hpp"

namespace {

const sc::sim::BenchCloud& bench_cloud() {
  static const sc::sim::BenchCloud cloud = sc::sim::make_bench_cloud();
  return cloud;
}

// The insert-small application: one camera, mean over x, y, z, and a range filter so the
// processor pass can be timed on the same cycle.
struct InsertSmall {
  std::vector<sc::FrameColumn> columns;
  sc::Device camera;
  std::unique_ptr<sc::SensorCloud> cloud;
  std::uint64_t sequence = 0;

  explicit InsertSmall(int threads)
      : camera("camera", sc::xyz_fields(), bench_cloud().T_world_sensor) {
    const auto& c = bench_cloud();
    columns = {{"x", sc::FieldType::f32, c.x.data()},
               {"y", sc::FieldType::f32, c.y.data()},
               {"z", sc::FieldType::f32, c.z.data()}};
    camera.register_inserter<sc::PointsInserter>();
    cloud = std::make_unique<sc::SensorCloud>(
        sc::GridConfig{256, 0.025, sc::Origin::center()},
        sc::PipelineOptions{.block_capacity = 8192, .active_capacity = 65536, .threads = threads});
    cloud->add_devices(camera)
        .complete_device_registration()
        .register_aggregator<sc::Mean>({"x", "y", "z"})
        .register_processor(sc::RangeFilter{.field = "z", .lo = 0.9f, .hi = 1.8f, .mask = "band"})
        .build_pipeline();
  }
  void cycle() {
    camera.submit({static_cast<double>(sequence) / 30.0, sequence, bench_cloud().size(), columns});
    ++sequence;
    cloud->execute_pipeline();
  }
};

double stage_seconds(const sc::Pipeline& p, sc::StageId s) {
  return static_cast<double>(p.timing(s).last_ns()) * 1e-9;
}

// Cycle = reset of the previous frame + insert + aggregate (the processor pass excluded).
void BM_SensorClouds_Cycle(benchmark::State& state) {
  InsertSmall app(static_cast<int>(state.range(0)));
  app.cycle();
  const sc::Pipeline& p = app.cloud->pipeline();
  for (auto _ : state) {
    app.cycle();
    state.SetIterationTime(stage_seconds(p, sc::StageId::cycle) -
                           stage_seconds(p, sc::StageId::process));
  }
  for (auto [name, id] : {std::pair{"insert_us", sc::StageId::insert},
                          std::pair{"aggregate_us", sc::StageId::aggregate},
                          std::pair{"reset_us", sc::StageId::reset}}) {
    state.counters[name] = p.timing(id).summary().p50_us;
  }
  state.counters["voxels"] = static_cast<double>(p.active_voxels());
  state.counters["blocks"] = static_cast<double>(p.store().live_blocks().size());
  state.counters["model_MiB"] = static_cast<double>(p.model_bytes()) / (1024.0 * 1024.0);
  state.counters["dropped"] = static_cast<double>(p.inserter_stats()[0].cycle.dropped());
}
BENCHMARK(BM_SensorClouds_Cycle)
    ->Arg(1)
    ->Arg(2)
    ->UseManualTime()
    ->Iterations(1000)
    ->Unit(benchmark::kMicrosecond);

// The processor pass over the active voxels of that cycle.
void BM_SensorClouds_ProcessActive(benchmark::State& state) {
  InsertSmall app(static_cast<int>(state.range(0)));
  app.cycle();
  const sc::Pipeline& p = app.cloud->pipeline();
  for (auto _ : state) {
    app.cycle();
    state.SetIterationTime(stage_seconds(p, sc::StageId::process));
  }
  state.counters["voxels"] = static_cast<double>(p.active_voxels());
}
BENCHMARK(BM_SensorClouds_ProcessActive)
    ->Arg(1)
    ->Arg(2)
    ->UseManualTime()
    ->Unit(benchmark::kMicrosecond);

// Log-odds occupancy with free space: a ray from the camera to every point (OctoMap's
// insertPointCloud semantics); the model persists, so each cycle updates the same voxels.
void BM_SensorClouds_OccupancyRays(benchmark::State& state) {
  const auto& c = bench_cloud();
  std::vector<sc::FrameColumn> columns = {{"x", sc::FieldType::f32, c.x.data()},
                                          {"y", sc::FieldType::f32, c.y.data()},
                                          {"z", sc::FieldType::f32, c.z.data()}};
  sc::Device camera("camera", sc::xyz_fields(), c.T_world_sensor);
  camera.register_inserter(sc::OccupancyRays{});
  sc::SensorCloud cloud(sc::GridConfig{256, 0.025, sc::Origin::center()},
                        sc::PipelineOptions{.block_capacity = 1 << 17,
                                            .active_capacity = 1 << 23,
                                            .threads = static_cast<int>(state.range(0))});
  cloud.add_devices(camera)
      .complete_device_registration()
      .register_aggregator<sc::LogOddsOccupancy>({"occupancy"})
      .build_pipeline();
  std::uint64_t seq = 0;
  const auto cycle = [&] {
    camera.submit({static_cast<double>(seq) / 30.0, seq, c.size(), columns});
    ++seq;
    cloud.execute_pipeline();
  };
  cycle();
  const sc::Pipeline& p = cloud.pipeline();
  for (auto _ : state) {
    cycle();
    state.SetIterationTime(stage_seconds(p, sc::StageId::cycle));
  }
  state.counters["insert_us"] = p.timing(sc::StageId::insert).summary().p50_us;
  state.counters["aggregate_us"] = p.timing(sc::StageId::aggregate).summary().p50_us;
  state.counters["reset_us"] = p.timing(sc::StageId::reset).summary().p50_us;
  state.counters["voxels"] = static_cast<double>(p.active_voxels());
  state.counters["blocks"] = static_cast<double>(p.store().live_blocks().size());
  state.counters["model_MiB"] = static_cast<double>(p.model_bytes()) / (1024.0 * 1024.0);
}
BENCHMARK(BM_SensorClouds_OccupancyRays)
    ->Arg(1)
    ->Arg(2)
    ->ArgName("threads")
    ->UseManualTime()
    ->Iterations(20)
    ->Unit(benchmark::kMillisecond);

void BM_PCL_VoxelGrid(benchmark::State& state) {
  const sc::sim::PointsSoA world = sc::sim::to_world(bench_cloud());
  sc::bench::PclVoxelGrid grid(world.x, world.y, world.z, 0.025f,
                               state.range(0) == 0
                                   ? sc::bench::PclVoxelGrid::Kind::voxel_grid
                                   : sc::bench::PclVoxelGrid::Kind::approximate_voxel_grid);
  std::size_t voxels = 0;
  for (auto _ : state) voxels = grid.run();
  state.counters["voxels"] = static_cast<double>(voxels);
}
BENCHMARK(BM_PCL_VoxelGrid)->Arg(0)->ArgName("approximate")->Unit(benchmark::kMicrosecond);
BENCHMARK(BM_PCL_VoxelGrid)->Arg(1)->ArgName("approximate")->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
