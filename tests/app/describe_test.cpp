// describe() names every device, every stage of the built pipeline and every field with its
// type and lifetime, as the pipeline itself reports them.
#include <fmt/core.h>
#include <gtest/gtest.h>

#include "app_test_util.hpp"
#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/embedded_cell.hpp"
#include "sensorclouds/io/pcd.hpp"

namespace sc::app {
namespace {

TEST(Describe, NamesEveryDeviceStageAndField) {
  const auto app = Application::load_text(std::string(embedded_cell_yaml()), "cell.yaml", ".");
  const std::string text = app->describe();
  for (const char* device : {"rgbd", "laser", "thermal"}) {
    EXPECT_NE(text.find(fmt::format("  {}  ", device)), std::string::npos) << device;
  }
  const Pipeline& p = app->pipeline();
  ASSERT_FALSE(p.steps().empty());
  std::size_t at = 0;
  for (const StepInfo& s : p.steps()) {  // in execution order
    const std::size_t found = text.find(s.name, at);
    EXPECT_NE(found, std::string::npos) << s.name;
    if (found != std::string::npos) at = found;
  }
  for (const char* module : {"rgbd/rgbd", "laser/laser_scan", "thermal/thermal_projection",
                             "mean(x,y,z)", "count(points)", "range_filter"}) {
    EXPECT_NE(text.find(module), std::string::npos) << module;
  }
  for (const FieldInfo& f : p.fields()) {
    const std::string line = fmt::format("  {}  {}  {}", f.name, name_of(f.type),
                                         f.lifetime == Lifetime::frame ? "frame" : "persistent");
    EXPECT_NE(text.find(line), std::string::npos) << line;
  }
  for (const char* field : {"x", "y", "z", "points", "color", "temperature", "human"})
    EXPECT_NE(p.field(field), nullptr) << field;
  EXPECT_NE(text.find("MiB reserved"), std::string::npos);
}

TEST(Describe, ShowsSourcesMountsAndOutputs) {
  test::TempDir tmp;
  const float x[] = {0.5f}, y[] = {0.0f}, z[] = {1.0f};
  io::write_pcd(tmp.path() / "p.pcd", io::PcdCloud::from_xyz(x, y, z), io::PcdEncoding::kAscii);
  const auto app = Application::load_text(R"(
devices:
  - name: laser
    source: {sim: laser}
    inserters: [laser_scan]
  - name: wrist
    source: {pcd: [p.pcd]}
    mount: {link: tool, position: [0, 0, 0.1]}
    inserters: [{module: occupancy_rays, max_range: 4}]
aggregators:
  - {module: mean, fields: [x, y, z]}
  - {module: log_odds, fields: [occupancy], prob_hit: 0.8}
outputs:
  events: events.jsonl
  exports: [{path: "occ_{cycle}.ply", every: 2, fields: [occupancy]}]
)",
                                          "occ.yaml", tmp.path());
  const std::string text = app->describe();
  EXPECT_NE(text.find("simulated cell, 25 Hz"), std::string::npos) << text;
  EXPECT_NE(text.find("on the arm's tool"), std::string::npos) << text;
  EXPECT_NE(text.find("occupancy  f32  persistent"), std::string::npos) << text;
  EXPECT_NE(text.find("events.jsonl"), std::string::npos) << text;
  EXPECT_NE(text.find("occ_{cycle}.ply"), std::string::npos) << text;
  EXPECT_NE(text.find("PCD 1 file(s)"), std::string::npos) << text;
}

}  // namespace
}  // namespace sc::app
