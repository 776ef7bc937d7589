// The model's memory follows occupied space, and a full pool or active set is counted, never a
// crash or a silent loss.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include "fixtures/test_modules.hpp"
#include "sensorclouds/cli/alloc_counter.hpp"
#include "sensorclouds/core/block_store.hpp"
#include "sensorclouds/core/sensor_cloud.hpp"
#include "sensorclouds/modules/log_odds.hpp"
#include "sensorclouds/modules/mean.hpp"
#include "sensorclouds/modules/points_inserter.hpp"

namespace sc {
namespace {

// A plane of points, one per voxel, `side` voxels square, at z = 0.
test::XyzFrame plane(int side, float resolution_m) {
  test::XyzFrame f;
  for (int i = 0; i < side; ++i) {
    for (int j = 0; j < side; ++j) {
      f.add((static_cast<float>(i) + 0.5f) * resolution_m,
            (static_cast<float>(j) + 0.5f) * resolution_m, 0.001f);
    }
  }
  return f;
}

// What a build allocates beside the model: its nodes, names and plans (measured: 164 to 181
// KiB whatever the model's size).
constexpr std::int64_t kBookkeeping = 256 * 1024;

struct App {
  Device camera{"camera", xyz_fields()};
  SensorCloud cloud;
  App(int n, double r, PipelineOptions options)
      : cloud(GridConfig{n, r, Origin::center()}, options) {
    camera.register_inserter<PointsInserter>();
    cloud.add_devices(camera).register_aggregator<Mean>({"x", "y", "z"});
    cloud.build_pipeline();
  }
};

TEST(ModelMemory, DoesNotGrowWithTheCubeOfTheGrid) {
  // Same pool, same active set: n = 4096 reserves no more than n = 256 (whose blocks are indexed
  // directly, one 4-byte entry per block position: 1 MiB; n = 4096's by hash, nothing sized by the
  // grid).
  App small(256, 0.025, {.block_capacity = 4096, .active_capacity = 32768});
  App large(4096, 0.01, {.block_capacity = 4096, .active_capacity = 32768});
  EXPECT_LE(large.cloud.pipeline().model_bytes(), small.cloud.pipeline().model_bytes());
  EXPECT_LT(large.cloud.pipeline().model_bytes(),
            std::size_t{64} << 20);  // 4096^3 dense f32 x 3 would be 768 GiB

  test::XyzFrame f = plane(100, 0.01f);
  large.camera.submit(f.frame());
  large.cloud.execute_pipeline();
  EXPECT_EQ(large.cloud.pipeline().active_voxels(), 10000u);
  EXPECT_EQ(large.cloud.pipeline().inserter_stats()[0].cycle.dropped(), 0u);
}

// What the report says the model holds is what the build really allocated: the live bytes the
// allocation counter saw during the build (the heap's usable sizes and the mappings, less what
// was released) against model_bytes(), for direct and hashed indexes, persistent and frame
// fields, small and large pools. The build's own bookkeeping (nodes, names, plans) is the
// small rest.
TEST(ModelMemory, TheReportIsWhatTheBuildAllocates) {
  if (!cli::alloc_counter_active()) GTEST_SKIP() << "sanitizer build: the counter is compiled out";
  struct Case {
    int n;
    double r;
    std::size_t blocks, active;
    bool log_odds;
  };
  for (const Case& k : {Case{256, 0.025, 4096, 32768, false}, Case{256, 0.025, 65536, 1 << 20, true},
                        Case{4096, 0.01, 16384, 262144, false},
                        Case{1024, 0.01, 100000, 500000, true}}) {
    Device camera{"camera", xyz_fields()};
    camera.register_inserter<PointsInserter>();
    SensorCloud cloud(GridConfig{k.n, k.r, Origin::center()},
                      {.block_capacity = k.blocks, .active_capacity = k.active});
    cloud.add_devices(camera).register_aggregator<Mean>({"x", "y", "z"});
    if (k.log_odds) {
      camera.register_inserter(HitsInserter{});
      cloud.register_aggregator<LogOddsOccupancy>({"occupancy"});
    }
    cli::alloc_counter_start();
    cloud.build_pipeline();
    const std::int64_t live = cli::alloc_counter_bytes();
    cli::alloc_counter_stop();
    const auto reported = static_cast<std::int64_t>(cloud.pipeline().model_bytes());
    const std::string what = std::to_string(k.n) + "^3, " + std::to_string(k.blocks) +
                             " blocks, " + std::to_string(k.active) + " voxels";
    std::printf("%s: reported %lld B, allocated %lld B\n", what.c_str(),
                static_cast<long long>(reported), static_cast<long long>(live));
    EXPECT_GE(live, reported) << what << ": the report claims more than the build holds";
    EXPECT_LE(live - reported, kBookkeeping)
        << what << ": the build holds more than the report says";
  }
}

TEST(ModelMemory, ABlockCostsFewBytesWhateverItsVoxels) {
  // A sparse surface at fine resolution fills one or two voxels of a block: what a block costs
  // by itself (its mask, coordinates, list places, index entries) must stay small beside what
  // a voxel costs, or memory per occupied voxel would grow with resolution. Measured as the
  // difference between two pools, the active set the same, numbers hashed.
  const Grid grid(GridConfig{4096, 0.01, Origin::center()});
  ColumnSpec value;
  value.name = "value";
  value.element_bytes = 4;
  value.element_align = 4;
  value.reset_value.assign(4, std::byte{0});
  const auto bytes = [&](std::size_t blocks, std::size_t active, NumberLayout layout) {
    return BlockStore(grid, {value}, {blocks, active, layout}).reserved_bytes();
  };
  const double per_block = static_cast<double>(bytes(8192, 32768, NumberLayout::hashed) -
                                               bytes(4096, 32768, NumberLayout::hashed)) /
                           4096.0;
  EXPECT_LE(per_block, 96.0);
  // A voxel of the active set: its column, its slot, its number's entries (four, and their live
  // bits).
  const double per_voxel = static_cast<double>(bytes(4096, 65536, NumberLayout::hashed) -
                                               bytes(4096, 32768, NumberLayout::hashed)) /
                           32768.0;
  EXPECT_LE(per_voxel, 48.0);
  // Numbered directly, a block carries its 64 numbers too.
  const double direct_per_block = static_cast<double>(bytes(8192, 32768, NumberLayout::direct) -
                                                      bytes(4096, 32768, NumberLayout::direct)) /
                                  4096.0;
  EXPECT_GE(direct_per_block, 256.0);
  // By default, whichever of the two reserves less.
  for (const auto& [blocks, active] : {std::pair<std::size_t, std::size_t>{4096, 32768},
                                       {8192, 32768},
                                       {25000, 43500},
                                       {7000, 34600},
                                       {60000, 2000000}}) {
    EXPECT_EQ(bytes(blocks, active, NumberLayout::smallest),
              std::min(bytes(blocks, active, NumberLayout::direct),
                       bytes(blocks, active, NumberLayout::hashed)))
        << blocks << " blocks, " << active << " voxels";
  }
}

TEST(ModelMemory, AFullBlockPoolCompletesTheCycleAndCountsTheOverflow) {
  // 100 x 100 voxels at z = 0 span 25 x 25 blocks of 4^3: more than the pool's 100 blocks.
  App app(256, 0.01, {.block_capacity = 100, .active_capacity = 100000});
  test::XyzFrame f = plane(100, 0.01f);
  app.camera.submit(f.frame());
  app.cloud.execute_pipeline();
  const InsertCounts& c = app.cloud.pipeline().inserter_stats()[0].cycle;
  EXPECT_EQ(c.points, 10000u);
  EXPECT_GT(c.overflow, 0u);
  EXPECT_EQ(c.inserted + c.overflow, 10000u);
  EXPECT_EQ(app.cloud.pipeline().active_voxels(), c.inserted);
  EXPECT_EQ(app.cloud.pipeline().store().live_blocks().size(), 100u);
}

TEST(ModelMemory, AFullActiveSetCompletesTheCycleAndCountsTheOverflow) {
  App app(256, 0.01, {.block_capacity = 4096, .active_capacity = 2500});
  test::XyzFrame f = plane(100, 0.01f);
  app.camera.submit(f.frame());
  app.cloud.execute_pipeline();
  const InsertCounts& c = app.cloud.pipeline().inserter_stats()[0].cycle;
  EXPECT_EQ(c.inserted, 2500u);
  EXPECT_EQ(c.overflow, 7500u);
  EXPECT_EQ(app.cloud.pipeline().active_voxels(), 2500u);
  // The next cycle starts empty and fills again.
  app.camera.submit(f.frame(1));
  app.cloud.execute_pipeline();
  EXPECT_EQ(app.cloud.pipeline().inserter_stats()[0].cycle.inserted, 2500u);
  EXPECT_EQ(app.cloud.pipeline().inserter_stats()[0].total.overflow, 15000u);
}

TEST(ModelMemory, FrameBlocksAreReturnedWhenTheSceneMoves) {
  App app(256, 0.01, {.block_capacity = 700, .active_capacity = 100000});
  for (int cycle = 0; cycle < 20; ++cycle) {
    test::XyzFrame f;  // a 100 x 100 plane at a new height each cycle
    for (int i = 0; i < 100; ++i) {
      for (int j = 0; j < 100; ++j)
        f.add(static_cast<float>(i) * 0.01f + 0.005f, static_cast<float>(j) * 0.01f + 0.005f,
              static_cast<float>(cycle) * 0.05f);
    }
    app.camera.submit(f.frame(static_cast<std::uint64_t>(cycle)));
    app.cloud.execute_pipeline();
    EXPECT_EQ(app.cloud.pipeline().inserter_stats()[0].cycle.overflow, 0u) << "cycle " << cycle;
  }
}

TEST(Pipeline, DescribeListsStagesInOrderFieldsAndMemory) {
  App app(256, 0.025, {});
  const std::string d = app.cloud.pipeline().describe();
  EXPECT_NE(d.find("1. insert  camera/points  reads frame.x, frame.y, frame.z  writes x, y, z"),
            std::string::npos)
      << d;
  EXPECT_NE(d.find("2. aggregate  mean(x,y,z)  writes x, y, z"), std::string::npos) << d;
  EXPECT_NE(d.find("x  f32  frame  written by camera/points through mean"), std::string::npos) << d;
  EXPECT_NE(d.find("MiB reserved"), std::string::npos) << d;
}

TEST(Pipeline, ProcessorsRunAfterTheProcessorsWhoseOutputTheyRead) {
  // Registered reader-first; the build must still run the writer first.
  Device camera("camera", xyz_fields());
  camera.register_inserter<PointsInserter>();
  SensorCloud cloud(64, 0.05, Origin::center());
  cloud.add_devices(camera)
      .register_aggregator<Mean>({"x", "y", "z"})
      .register_processor(test::Scale{.in = "x2", .out = "x4"})
      .register_processor(test::Scale{.in = "x", .out = "x2"});
  cloud.build_pipeline();
  const auto steps = cloud.pipeline().steps();
  ASSERT_EQ(steps.size(), 4u);
  EXPECT_EQ(steps[2].writes, std::vector<std::string>{"x2"});
  EXPECT_EQ(steps[3].writes, std::vector<std::string>{"x4"});

  test::XyzFrame f;
  f.add(0.52f, 0.1f, 0.1f);
  camera.submit(f.frame());
  cloud.execute_pipeline();
  VoxelIndex v;
  ASSERT_TRUE(cloud.grid().voxel_of({0.52f, 0.1f, 0.1f}, v));
  EXPECT_FLOAT_EQ(*cloud.pipeline().value<float>("x4", v), 4.0f * 0.52f);
}

TEST(Pipeline, PersistentFieldsKeepTheirBlocksAndFrameFieldsReadAsUnsetNextCycle) {
  Device camera("camera", xyz_fields());
  camera.register_inserter<PointsInserter>().register_inserter(HitsInserter{});
  SensorCloud cloud(64, 0.05, Origin::center());
  cloud.add_devices(camera)
      .register_aggregator<Mean>({"x", "y", "z"})
      .register_aggregator<LogOddsOccupancy>({"occupancy"});
  cloud.build_pipeline();
  test::XyzFrame a, b;
  a.add(0.1f, 0.1f, 0.1f);
  b.add(-0.5f, -0.5f, -0.5f);
  VoxelIndex va;
  ASSERT_TRUE(cloud.grid().voxel_of({0.1f, 0.1f, 0.1f}, va));
  camera.submit(a.frame(0));
  cloud.execute_pipeline();
  EXPECT_FLOAT_EQ(*cloud.pipeline().value<float>("x", va), 0.1f);
  camera.submit(b.frame(1));
  cloud.execute_pipeline();
  EXPECT_TRUE(std::isnan(*cloud.pipeline().value<float>("x", va)));  // frame: unset
  EXPECT_FLOAT_EQ(*cloud.pipeline().value<float>("occupancy", va),
                  log_odds(0.7));  // persistent: kept
}

}  // namespace
}  // namespace sc
