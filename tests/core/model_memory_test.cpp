// The model's memory follows occupied space, and a full pool or active set is counted, never a
// crash or a silent loss.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <utility>

#include "fixtures/test_modules.hpp"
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
