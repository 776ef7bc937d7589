// The robot cell's three sensor renders, one frame each, against the full ray cast they replace.
//
//   build/bin/sc_sim_bench --benchmark_repetitions=10 --benchmark_report_aggregates_only=true
//
// Frames are rendered at the middle of the person's stand next to the arm (both in view of every
// sensor), and across the cycle at each sensor's own rate.

#include <benchmark/benchmark.h>

#include <random>

#include "sensorclouds/sim/cell.hpp"

namespace {

const sc::sim::RobotCell& cell() {
  static const sc::sim::RobotCell instance;
  return instance;
}

double standing_time() {
  return 0.5 * (cell().person().arrive_s() + cell().person().leave_s());
}

void BM_RgbdFrame(benchmark::State& state) {
  std::mt19937_64 rng(1);
  const double t = standing_time();
  sc::sim::RgbdFrame frame;
  for (auto _ : state) {
    cell().render_rgbd(t, rng, frame);
    benchmark::DoNotOptimize(frame.depth.depth_m.data());
  }
}

void BM_RgbdFrameOverTheCycle(benchmark::State& state) {
  std::mt19937_64 rng(1);
  double t = 0.0;
  sc::sim::RgbdFrame frame;
  for (auto _ : state) {
    cell().render_rgbd(t, rng, frame);
    benchmark::DoNotOptimize(frame.depth.depth_m.data());
    t += 1.0 / 30.0;
  }
}

// The reference: DepthCamera::render of the whole scene at t (the BVH and tile-frustum caster).
void BM_RgbdFullRayCast(benchmark::State& state) {
  std::mt19937_64 rng(1);
  const double t = standing_time();
  const sc::sim::Scene scene = cell().scene_at(t);
  for (auto _ : state) {
    benchmark::DoNotOptimize(cell().rgbd_camera().camera().render(scene, rng));
  }
}

void BM_ThermalFrame(benchmark::State& state) {
  std::mt19937_64 rng(1);
  const double t = standing_time();
  for (auto _ : state) {
    benchmark::DoNotOptimize(cell().render_thermal(t, rng));
  }
}

void BM_LaserScan(benchmark::State& state) {
  std::mt19937_64 rng(1);
  const double t = standing_time();
  for (auto _ : state) {
    benchmark::DoNotOptimize(cell().render_laser(t, rng));
  }
}

BENCHMARK(BM_RgbdFrame)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RgbdFrameOverTheCycle)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RgbdFullRayCast)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ThermalFrame)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LaserScan)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
