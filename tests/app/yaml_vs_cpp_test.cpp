// The YAML loader builds exactly the pipeline the C++ API builds: configs/cell.yaml and the same
// application written against SensorCloud (the paper's Listing 1) give bit-identical models,
// every field of every active voxel, over several cycles of the simulated cell.
#include <gtest/gtest.h>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/embedded_cell.hpp"
#include "sensorclouds/app/model_snapshot.hpp"
#include "sensorclouds/app/runner.hpp"
#include "sensorclouds/modules/count.hpp"
#include "sensorclouds/modules/depth_inserter.hpp"
#include "sensorclouds/modules/laser_inserter.hpp"
#include "sensorclouds/modules/mean.hpp"
#include "sensorclouds/modules/range_filter.hpp"
#include "sensorclouds/modules/thermal_projection.hpp"

namespace sc::app {
namespace {

constexpr int kCycles = 24;  // 0.8 s of the cell: 24 RGB-D, 20 laser and 7 thermal frames

TEST(YamlApplication, BuildsTheSamePipelineAsTheCppApi) {
  // The C++ application, written out as Listing 1 with the cell's devices.
  const sim::RobotCell cell;
  CellDevices devices(cell, 1);
  devices.rgbd().register_inserter(RgbdInserter(*devices.rgbd().intrinsics()));
  devices.laser().register_inserter(LaserScanInserter(*devices.laser().laser()));
  devices.thermal().register_inserter(ThermalProjection{
      .intrinsics = *devices.thermal().intrinsics(), .occlusion_margin_m = 0.10f});
  SensorCloud cloud(
      256, 0.025, Origin::center(),
      PipelineOptions{.block_capacity = 32768, .active_capacity = 262144, .threads = 2});
  cloud.add_devices(devices.rgbd(), devices.laser(), devices.thermal())
      .complete_device_registration()
      .register_aggregator<Mean>({"x", "y", "z"})
      .register_aggregator<Count>({"points"})
      .register_processor(dense_thermal_filter(36.1f, 37.2f, 8));
  cloud.build_pipeline();

  const auto app = Application::load_text(std::string(embedded_cell_yaml()), "cell.yaml", ".");
  EXPECT_EQ(app->pipeline().describe(), cloud.pipeline().describe());

  std::vector<ModelSnapshot> expected;
  for (int k = 0; k < kCycles; ++k) {
    devices.publish_due(k / 30.0);
    cloud.execute_pipeline();
    expected.push_back(snapshot(cloud.pipeline()));
  }
  int cycle = 0;
  RunOptions options;
  options.stepped = true;
  options.max_cycles = kCycles;
  options.on_cycle = [&](const Application& a, const CycleReport&) {
    ASSERT_LT(cycle, kCycles);
    const ModelSnapshot got = snapshot(a.pipeline());
    EXPECT_EQ(first_difference(got, expected[static_cast<std::size_t>(cycle)]), "")
        << "cycle " << cycle;
    EXPECT_GT(got.voxels.size(), 10000u);
    ++cycle;
  };
  const RunSummary s = run(*app, options);
  EXPECT_EQ(s.cycles, static_cast<std::uint64_t>(kCycles));
  EXPECT_EQ(cycle, kCycles);
  ASSERT_EQ(s.frames.size(), 3u);
  EXPECT_EQ(s.frames[0], (std::pair<std::string, std::uint64_t>{"rgbd", 24}));
  EXPECT_EQ(s.frames[1], (std::pair<std::string, std::uint64_t>{"laser", 20}));
  EXPECT_EQ(s.frames[2], (std::pair<std::string, std::uint64_t>{"thermal", 7}));
}

}  // namespace
}  // namespace sc::app
