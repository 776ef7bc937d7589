// After build and one warm-up cycle, a pipeline cycle allocates nothing: every operator new and
// every malloc in this process is counted while 100 cycles run.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <random>

#include "fixtures/test_modules.hpp"
#include "sensorclouds/app/cell_devices.hpp"
#include "sensorclouds/cli/alloc_counter.hpp"
#include "sensorclouds/core/sensor_cloud.hpp"
#include "sensorclouds/modules/count.hpp"
#include "sensorclouds/modules/export.hpp"
#include "sensorclouds/modules/extremum.hpp"
#include "sensorclouds/modules/log_odds.hpp"
#include "sensorclouds/modules/mean.hpp"
#include "sensorclouds/modules/occupancy_rays.hpp"
#include "sensorclouds/modules/points_inserter.hpp"
#include "sensorclouds/modules/range_filter.hpp"

// The allocation counter (src/sensorclouds/cli/alloc_counter.hpp) replaces every allocation
// path of the process: the C++ operators, the C allocator, mmap/mremap/sbrk and oneTBB's
// allocators.
namespace sc {
namespace {

// A cloud with surfaces, NaN, Inf and points outside the grid.
test::XyzFrame make_cloud(unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-1.5f, 1.5f);
  test::XyzFrame f;
  for (int i = 0; i < 20000; ++i)
    f.add(u(rng), u(rng), 0.3f * std::sin(3.0f * static_cast<float>(i)));
  for (int i = 0; i < 200; ++i) f.add(std::nanf(""), 0.0f, 0.0f);
  for (int i = 0; i < 200; ++i) f.add(INFINITY, 0.0f, 0.0f);
  for (int i = 0; i < 200; ++i) f.add(50.0f, 0.0f, 0.0f);
  return f;
}

class NoAllocation : public ::testing::TestWithParam<int> {};

// Cycles of one device's pipeline on two frames in turn (so that blocks come and go).
struct Alternating {
  Device& camera;
  SensorCloud& cloud;
  PointFrame a, b;
  void cycle(std::uint64_t i) {
    PointFrame f = (i % 2 == 0) ? a : b;
    f.sequence = i;
    camera.submit(f);
    cloud.execute_pipeline();
  }
  /// The allocations of cycles [from, to).
  std::uint64_t allocations(std::uint64_t from, std::uint64_t to) {
    cli::alloc_counter_start();
    for (std::uint64_t i = from; i < to; ++i) cycle(i);
    return cli::alloc_counter_stop();
  }
};

TEST_P(NoAllocation, HundredCyclesAfterWarmUpAllocateNothing) {
  test::XyzFrame a = make_cloud(1), b = make_cloud(2);
  Device camera("camera", xyz_fields()), laser("laser", xyz_fields());
  camera.register_inserter<PointsInserter>().register_inserter(HitsInserter{});
  laser.register_inserter<PointsInserter>();
  ExportBuffer out(50000);
  SensorCloud cloud(128, 0.025, Origin::center(), PipelineOptions{.threads = GetParam()});
  cloud.add_devices(camera, laser)
      .register_aggregator<Mean>({"x", "y"})
      .register_aggregator<Max>({"z"})
      .register_aggregator<LogOddsOccupancy>({"occupancy"})
      .register_processor(RangeFilter{.field = "z", .lo = 0.0f, .hi = 1.0f, .mask = "upper"})
      .register_processor(test::Scale{.in = "x", .out = "x2"})
      .register_processor(
          Export{.mask = "upper", .fields = {"x", "y", "z", "occupancy"}, .out = &out});
  cloud.build_pipeline();
  const PointFrame fa = a.frame(), fb = b.frame();
  camera.reserve_frames(std::max(fa.count, fb.count));
  laser.reserve_frames(fb.count);

  const auto cycle = [&](std::uint64_t i) {
    PointFrame f = (i % 2 == 0) ? fa : fb;  // alternate clouds so blocks come and go
    f.sequence = i;
    camera.submit(f);
    laser.submit(fb);
    cloud.execute_pipeline();
  };
  cycle(0);  // warm-up: the thread pool starts its workers
  cli::alloc_counter_start();
  for (std::uint64_t i = 1; i <= 100; ++i) cycle(i);
  const std::uint64_t allocations = cli::alloc_counter_stop();

  EXPECT_EQ(allocations, 0u);
  // The cycles did real work, so the count above is not vacuous.
  EXPECT_GT(cloud.pipeline().active_voxels(), 10000u);
  EXPECT_GT(out.size(), 1000u);
  EXPECT_EQ(cloud.pipeline().cycles(), 101u);
}

void* volatile g_sink = nullptr;  // keeps the compiler from eliding the control's allocations

// The executor's parallel loops themselves: a thousand jobs on 2 and 3 threads, counted.
TEST(ExecutorAllocation, AThousandParallelLoopsAllocateNothing) {
  for (const int threads : {2, 3}) {
    Executor ex(threads);
    std::vector<std::atomic<std::uint32_t>> sums(static_cast<std::size_t>(threads));
    const auto job = [&] {
      ex.parallel_for(10000, 64, [&](std::size_t b, std::size_t e) {
        sums[static_cast<std::size_t>(ex.thread_index())].fetch_add(
            static_cast<std::uint32_t>(e - b), std::memory_order_relaxed);
      });
    };
    job();
    cli::alloc_counter_start();
    for (int i = 0; i < 1000; ++i) job();
    EXPECT_EQ(cli::alloc_counter_stop(), 0u) << threads << " threads";
    std::uint64_t total = 0;
    for (const auto& s : sums) total += s.load();
    EXPECT_EQ(total, 1001u * 10000u);
  }
}

// The counter is live in this binary, so the zeros above are not vacuous.
TEST(AllocationCounter, CountsAllocations) {
  cli::alloc_counter_start();
  auto* v = new std::vector<int>(100);
  g_sink = v;
  g_sink = std::malloc(64);
  const std::uint64_t allocations = cli::alloc_counter_stop();
  std::free(g_sink);
  delete v;
  EXPECT_GE(allocations, 3u);
}

// A 1024^3 grid (the hashed block index), OccupancyRays casting a ray per point into a log-odds
// map: 20 cycles counted over every allocation path, the kernel's and oneTBB's included.
TEST_P(NoAllocation, TheHashedIndexAndTheRaysAllocateNothing) {
  test::XyzFrame a = make_cloud(3), b = make_cloud(4);
  Device camera("camera", xyz_fields(),
                Eigen::Isometry3d(Eigen::Translation3d(0.0, 0.0, 2.0)));
  camera.register_inserter(OccupancyRays{});
  SensorCloud cloud(1024, 0.01, Origin::center(),
                    PipelineOptions{.block_capacity = 65536, .active_capacity = 1 << 21,
                                    .threads = GetParam()});
  cloud.add_devices(camera).register_aggregator<LogOddsOccupancy>({"occupancy"});
  cloud.build_pipeline();
  ASSERT_FALSE(cloud.pipeline().store().has_direct_index()) << "a grid past 256^3 is hashed";
  Alternating run{camera, cloud, a.frame(), b.frame()};
  camera.reserve_frames(std::max(run.a.count, run.b.count));
  run.cycle(0);
  run.cycle(1);
  EXPECT_EQ(run.allocations(2, 22), 0u);
  // The rays cleared far more voxels than the points hit.
  EXPECT_GT(cloud.pipeline().active_voxels(), 200000u);
}

// Blocks handed back to a pool too small for both of two clouds in turn (reclaim, a model
// without persistent fields): every cycle reclaims, and allocates nothing.
TEST_P(NoAllocation, ThePoolsReclaimAllocatesNothing) {
  const auto patch = [](float x0) {
    test::XyzFrame f;
    std::mt19937 rng(5);
    std::uniform_real_distribution<float> u(0.0f, 1.2f);
    for (int i = 0; i < 5000; ++i) f.add(x0 + u(rng), u(rng) - 0.6f, 0.0125f);
    return f;
  };
  test::XyzFrame a = patch(-2.5f), b = patch(1.3f);
  Device camera("camera", xyz_fields());
  camera.register_inserter<PointsInserter>();
  SensorCloud cloud(256, 0.025, Origin::center(),
                    PipelineOptions{.block_capacity = 200, .active_capacity = 65536,
                                    .threads = GetParam()});
  cloud.add_devices(camera).register_aggregator<Mean>({"x", "y", "z"});
  cloud.build_pipeline();
  Alternating run{camera, cloud, a.frame(), b.frame()};
  camera.reserve_frames(run.a.count);
  run.cycle(0);
  run.cycle(1);
  const std::uint64_t reclaims = cloud.pipeline().store().reclaims();
  const std::size_t voxels = cloud.pipeline().active_voxels();
  EXPECT_EQ(run.allocations(2, 102), 0u);
  EXPECT_GE(cloud.pipeline().store().reclaims() - reclaims, 100u) << "every cycle reclaimed";
  EXPECT_EQ(cloud.pipeline().active_voxels(), voxels) << "and lost no voxel for it";
  EXPECT_GT(voxels, 1500u);
}

INSTANTIATE_TEST_SUITE_P(Threads, NoAllocation, ::testing::Values(1, 2));

// The simulated cell's application: depth image, laser and colour inserters, the voxel-driven
// thermal projection and the density-gated ThermalFilter. Frames are rendered outside the
// counted span; the cycles must allocate nothing.
TEST_P(NoAllocation, TheCellsCyclesAllocateNothing) {
  const sim::RobotCell cell;
  app::CellDevices devices(cell, 3);
  app::register_default_inserters(devices);
  for (Device* d : devices.all()) {
    const std::size_t n = d->intrinsics() ? d->intrinsics()->pixel_count() : d->laser()->beams;
    d->reserve_frames(n);
  }
  SensorCloud cloud(
      256, 0.025, Origin::center(),
      PipelineOptions{.block_capacity = 16384, .active_capacity = 262144, .threads = GetParam()});
  cloud.add_devices(devices.rgbd(), devices.laser(), devices.thermal())
      .register_aggregator<Mean>({"x", "y", "z"})
      .register_aggregator<Mean>({"color"})
      .register_aggregator<Count>({"points"})
      .register_processor(dense_thermal_filter());
  cloud.build_pipeline();
  const double t0 = cell.person().arrive_s();
  for (int k = 0; k < 4; ++k) {  // warm-up: every device has delivered frames
    devices.publish_due(t0 + k / 30.0);
    cloud.execute_pipeline();
  }
  std::uint64_t allocations = 0;
  std::size_t thermal_cycles = 0;
  for (int k = 4; k < 40; ++k) {
    devices.publish_due(t0 + k / 30.0);
    cli::alloc_counter_start();
    cloud.execute_pipeline();
    allocations += cli::alloc_counter_stop();
    thermal_cycles +=
        static_cast<const ProjectionNode&>(*devices.thermal().projections()[0]).counts().frames;
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_GT(cloud.pipeline().active_voxels(), 10000u);
  EXPECT_GT(thermal_cycles, 5u);
}

}  // namespace
}  // namespace sc
