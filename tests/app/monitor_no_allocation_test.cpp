// The safety monitor's whole cycle allocates nothing once built: robot and regions placed, the
// pipeline executed with its Deviation processors, the evaluation, the decision and the
// commands to the controller, counted over cycles in which the person walks in and the state
// changes (the simulated sensors' rendering, outside the cycle, is not counted).
#include <gtest/gtest.h>

#include <filesystem>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/cycle_report.hpp"
#include "sensorclouds/app/embedded_cell.hpp"
#include "sensorclouds/app/scan.hpp"
#include "sensorclouds/cli/alloc_counter.hpp"
#include "sensorclouds/io/world_file.hpp"

namespace sc::app {
namespace {

TEST(MonitorCycle, AllocatesNothingOverTheStory) {
  ASSERT_TRUE(cli::alloc_counter_active());
  namespace fs = std::filesystem;
  const fs::path world = fs::temp_directory_path() / "sc_monitor_no_allocation.scw";
  const std::string text(embedded_monitor_yaml());
  {
    LoadOptions o;
    o.empty_cell = true;
    auto scanning = Application::load_text(text, "monitor.yaml", ".", o);
    ScanOptions s;
    s.until_s = 9.0;
    io::write_world(world, scan(*scanning, s).world);
  }
  LoadOptions o;
  o.world = world;
  o.threads = 1;
  auto app = Application::load_text(text, "monitor.yaml", ".", o);
  fs::remove(world);
  safety::Monitor& m = *app->monitor();
  CycleReport report(*app);
  std::uint64_t allocations = 0, changes = 0;
  for (int k = 0; k < 270; ++k) {  // 9 s: RUN, then the person walks in (SLOW, STOP)
    const double t = k / 30.0;
    for (AppDevice& d : app->devices()) d.source->publish_due(*d.device, t);
    cli::AllocCount before;
    m.before_cycle(t);
    app->pipeline().execute();
    const std::uint64_t first = before.stop();
    report.update(*app, t);
    cli::AllocCount after;
    fill_monitor_frames(*app, report);
    m.after_cycle(t, app->monitor_frames(), 0.0);
    const std::uint64_t second = after.stop();
    if (k >= 30) allocations += first + second;  // the first second warms the pools up
    if (k >= 30) changes += m.verdict().changed ? 1 : 0;
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_GE(changes, 2u) << "the cycles counted must include changes of state";
}

}  // namespace
}  // namespace sc::app
