// Every kind of mistake in an application file gets one error naming the file, the line and the
// key: syntax, unknown module (with the registered names), unknown key, wrong type, missing key,
// bad value, and contract errors from the pipeline build.
#include <fmt/core.h>
#include <gtest/gtest.h>

#include "app_test_util.hpp"
#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/config_error.hpp"

namespace sc::app {
namespace {

using test::line_of;

// A small valid application on a stand-in cloud source (a PCD written by the test).
class YamlErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    const float x[] = {0.1f, 0.2f}, y[] = {0.0f, 0.1f}, z[] = {1.0f, 1.1f};
    io::write_pcd(dir_.path() / "cloud.pcd", io::PcdCloud::from_xyz(x, y, z),
                  io::PcdEncoding::kAscii);
  }

  // Loads `text`; returns the error (fails the test if it loads).
  ConfigError error_of(const std::string& text) {
    try {
      Application::load_text(text, "app.yaml", dir_.path());
    } catch (const ConfigError& e) {
      return e;
    }
    ADD_FAILURE() << "loaded without an error:\n" << text;
    return ConfigError("none", "none");
  }

  // Checks that the error names app.yaml, the line of `needle` and the key.
  void expect_at(const ConfigError& e, const std::string& text, std::string_view needle,
                 const std::string& key, std::string_view says) {
    const std::size_t line = line_of(text, needle);
    ASSERT_GT(line, 0u) << needle;
    EXPECT_EQ(e.file(), "app.yaml");
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.key(), key) << e.what();
    const std::string what = e.what();
    EXPECT_TRUE(what.starts_with(fmt::format("app.yaml:{}:", line))) << what;
    EXPECT_NE(what.find(key), std::string::npos) << what;
    EXPECT_NE(what.find(says), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << "one line: " << what;
  }

  test::TempDir dir_;
};

const char* kValid = R"(grid: {voxels: 64, resolution: 0.05, origin: center}
devices:
  - name: cam
    source: {pcd: [cloud.pcd], rate: 10}
    inserters: [points]
aggregators:
  - {module: mean, fields: [x, y, z]}
processors:
  - {module: range_filter, field: z, lo: 0.9, hi: 1.2, mask: band}
)";

std::string replaced(std::string text, std::string_view from, std::string_view to) {
  const std::size_t at = text.find(from);
  EXPECT_NE(at, std::string::npos) << from;
  if (at != std::string::npos) text.replace(at, from.size(), to);
  return text;
}

TEST_F(YamlErrors, TheValidFileLoads) {
  const auto app = Application::load_text(kValid, "app.yaml", dir_.path());
  EXPECT_NE(app->pipeline().field("band"), nullptr);
}

TEST_F(YamlErrors, SyntaxErrorNamesTheLine) {
  const std::string text = replaced(kValid, "aggregators:\n", "aggregators:\n  - {module: [mean\n");
  const ConfigError e = error_of(text);
  EXPECT_EQ(e.file(), "app.yaml");
  EXPECT_GE(e.line(), line_of(text, "{module: [mean"));
  EXPECT_EQ(e.key(), "syntax");
}

TEST_F(YamlErrors, UnknownModuleListsTheRegisteredOnes) {
  const std::string text = replaced(kValid, "module: mean", "module: median");
  const ConfigError e = error_of(text);
  expect_at(e, text, "median", "aggregators[0].module", "unknown aggregator 'median'");
  for (const char* name : {"count", "latest", "log_odds", "max", "mean", "min", "trust_mean"})
    EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << name;

  const std::string ins = replaced(kValid, "inserters: [points]", "inserters: [pointz]");
  expect_at(error_of(ins), ins, "pointz", "devices[0].inserters[0]", "unknown inserter 'pointz'");
  const std::string proc = replaced(kValid, "module: range_filter", "module: rangefilter");
  expect_at(error_of(proc), proc, "rangefilter", "processors[0].module",
            "registered: dense_range_filter, dense_thermal_filter, export, export_active, "
            "range_filter, thermal_filter");
}

TEST_F(YamlErrors, UnknownKeyIsAnError) {
  const std::string text = replaced(kValid, "lo: 0.9", "low: 0.9");
  expect_at(error_of(text), text, "low", "processors[0].low", "unknown key 'low'");
  const std::string top = replaced(kValid, "grid:", "gird:");
  expect_at(error_of(top), top, "gird", "gird", "unknown key 'gird'");
  const std::string dev = replaced(kValid, "    inserters: [points]",
                                   "    inserters: [points]\n    position: [0, 0, 0]");
  expect_at(error_of(dev), dev, "position", "devices[0].position", "unknown key 'position'");
}

TEST_F(YamlErrors, WrongTypeNamesTheKey) {
  const std::string text = replaced(kValid, "lo: 0.9", "lo: low");
  expect_at(error_of(text), text, "lo: low", "processors[0].lo", "expected a number, got 'low'");
  const std::string voxels = replaced(kValid, "voxels: 64", "voxels: [64]");
  expect_at(error_of(voxels), voxels, "[64]", "grid.voxels", "expected a whole number");
  const std::string fields = replaced(kValid, "fields: [x, y, z]", "fields: {x: 1}");
  expect_at(error_of(fields), fields, "{x: 1}", "aggregators[0].fields", "expected a list");
}

TEST_F(YamlErrors, MissingKeyNamesTheMapItBelongsIn) {
  const std::string text = replaced(kValid, "    source: {pcd: [cloud.pcd], rate: 10}\n", "");
  expect_at(error_of(text), text, "- name: cam", "devices[0].source", "missing key 'source'");
  const std::string agg = replaced(kValid, "{module: mean, fields: [x, y, z]}", "{module: mean}");
  expect_at(error_of(agg), agg, "{module: mean}", "aggregators[0].fields", "missing key 'fields'");
}

TEST_F(YamlErrors, BadValueNamesTheKey) {
  const std::string text = replaced(kValid, "voxels: 64", "voxels: 5000");
  expect_at(error_of(text), text, "5000", "grid.voxels", "outside [8, 4096]");
  const std::string origin = replaced(kValid, "origin: center", "origin: middle");
  expect_at(error_of(origin), origin, "middle", "grid.origin", "expected center, corner");
  const std::string range = replaced(kValid, "lo: 0.9, hi: 1.2", "lo: 1.5, hi: 1.2");
  expect_at(error_of(range), range, "lo: 1.5", "processors[0].lo", "lo must not exceed hi");
  const std::string rate = replaced(kValid, "rate: 10", "rate: -1");
  expect_at(error_of(rate), rate, "rate: -1", "devices[0].source.rate", "must be positive");
  const std::string file = replaced(kValid, "cloud.pcd", "missing.pcd");
  expect_at(error_of(file), file, "[missing.pcd]", "devices[0].source.pcd", "missing.pcd");
  const std::string sim = replaced(kValid, "{pcd: [cloud.pcd], rate: 10}", "{sim: sonar}");
  expect_at(error_of(sim), sim, "sonar", "devices[0].source.sim",
            "unknown simulated sensor 'sonar'");
}

TEST_F(YamlErrors, ContractErrorsFromTheBuildNameTheFile) {
  // The range filter reads a field nobody writes.
  const std::string text = replaced(kValid, "field: z", "field: temperature");
  const ConfigError e = error_of(text);
  EXPECT_EQ(e.file(), "app.yaml");
  const std::string what = e.what();
  EXPECT_TRUE(what.starts_with("app.yaml: ")) << what;
  EXPECT_NE(what.find("'temperature'"), std::string::npos) << what;
  EXPECT_NE(what.find("range_filter"), std::string::npos) << what;
  // A device's inserter reads a column the device does not have.
  const std::string depth = replaced(kValid, "inserters: [points]", "inserters: [laser_scan]");
  expect_at(error_of(depth), depth, "[laser_scan]", "devices[0].inserters[0]",
            "needs the laser geometry of device 'cam'");
}

TEST_F(YamlErrors, AnUnreadableFileIsAnError) {
  try {
    Application::load_file(dir_.path() / "nothing.yaml");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("nothing.yaml"), std::string::npos);
  }
}

}  // namespace
}  // namespace sc::app
