// The safety monitor on the simulated cell, end to end: the static world scanned from the empty
// cell (checked against the cell's true surfaces), then the person's walk in and out against
// ground truth (where the body really is, what the arm really does), and the inputs the monitor
// must refuse.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>
#include <variant>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/config_error.hpp"
#include "sensorclouds/app/embedded_cell.hpp"
#include "sensorclouds/app/runner.hpp"
#include "sensorclouds/app/scan.hpp"
#include "sensorclouds/io/world_file.hpp"

namespace sc::app {
namespace {

namespace fs = std::filesystem;

std::unique_ptr<Application> load_monitor(const LoadOptions& o) {
  return Application::load_text(std::string(embedded_monitor_yaml()), "monitor.yaml", ".", o);
}

class MonitorCell : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(fs::temp_directory_path() /
                        ("sc_monitor_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed())));
    fs::create_directories(*dir_);
    LoadOptions o;
    o.empty_cell = true;
    auto app = load_monitor(o);
    ScanOptions s;
    s.until_s = 9.0;
    result_ = new ScanResult(scan(*app, s));
    io::write_world(world_path(), result_->world);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
    delete result_;
  }
  static fs::path world_path() { return *dir_ / "cell.scw"; }

  static fs::path* dir_;
  static ScanResult* result_;
};
fs::path* MonitorCell::dir_ = nullptr;
ScanResult* MonitorCell::result_ = nullptr;

// Within one voxel of a true static surface: a ray from the voxel's centre in one of 26
// directions meets a static shape within 1.5 voxel diagonals.
TEST_F(MonitorCell, ScannedWorldLiesOnTheCellsStaticSurfaces) {
  const sim::RobotCell cell;
  const io::WorldFile& w = result_->world;
  ASSERT_GT(w.voxels.size(), 50000u);
  const double reach = 1.5 * std::sqrt(3.0) * w.resolution_m;
  std::size_t near = 0;
  for (const VoxelIndex& v : w.voxels) {
    const Eigen::Vector3d c =
        w.min_corner_m + w.resolution_m * (Eigen::Vector3d(v.x, v.y, v.z) + Eigen::Vector3d::Constant(0.5));
    bool hit = false;
    for (int dz = -1; dz <= 1 && !hit; ++dz) {
      for (int dy = -1; dy <= 1 && !hit; ++dy) {
        for (int dx = -1; dx <= 1 && !hit; ++dx) {
          if (dx == 0 && dy == 0 && dz == 0) continue;
          sim::Ray ray;
          ray.origin = c;
          ray.direction = Eigen::Vector3d(dx, dy, dz).normalized();
          ray.t_max = reach;
          hit = cell.static_scene().cast(ray).hit();
        }
      }
    }
    near += hit ? 1 : 0;
  }
  const double fraction = static_cast<double>(near) / static_cast<double>(w.voxels.size());
  RecordProperty("near_surface_fraction", std::to_string(fraction));
  EXPECT_GE(fraction, 0.98) << near << " of " << w.voxels.size();
}

// The person's walk against ground truth: STOP whenever the body is inside the protective
// zone (after one sensor period plus 10 ms), RUN before the person comes and after they left,
// and the arm really slows and stops.
TEST_F(MonitorCell, TheStoryStopsForThePersonAndResumesAfter) {
  LoadOptions o;
  o.world = world_path();
  auto app = load_monitor(o);
  safety::Monitor& m = *app->monitor();
  ASSERT_TRUE(m.has_world());
  const sim::RobotCell& cell = *app->robot_cell();
  // The protective zone as the file states it: a cylinder about the arm's axis, grown by S_p.
  const safety::RegionSpec* zone = nullptr;
  for (const safety::RegionSpec& spec : m.regions()) {
    if (spec.kind == safety::RegionKind::protective) zone = &spec;
  }
  ASSERT_NE(zone, nullptr);
  const auto& cylinder = std::get<safety::Cylinder>(zone->shape);
  ASSERT_TRUE(zone->ssm.has_value());
  const double allowed_s = 1.0 / 25.0 + 0.010;  // the slowest safety sensor's period + 10 ms
  double inside_since = -1.0, stop_since = -1.0;
  int misses = 0, false_stops = 0, runs_after = 0, runs_before = 0, cycles = 0, inside_cycles = 0;
  double max_speed_stopped = 0.0;
  RunOptions r;
  r.stepped = true;
  r.duration_s = 30.0;
  r.on_cycle = [&](const Application&, const CycleReport& report) {
    const double t = report.stamp_s();
    ++cycles;
    // Ground truth, independent of the monitor's placement: any point of the body's capsules
    // within the cylinder grown by S_p at the tool's true speed (the monitor grows it by its
    // own estimate, the fastest point of the arm, which is never slower).
    const double grow = safety::protective_separation_m(*zone->ssm, cell.tool_speed(t));
    const auto in_zone = [&](const Eigen::Vector3d& q) {
      return (q.head<2>() - cylinder.centre_m).norm() <= cylinder.radius_m + grow &&
             q.z() >= cylinder.z_min_m - grow && q.z() <= cylinder.z_max_m + grow;
    };
    bool inside = false;
    for (const sim::Capsule& c : cell.person_capsules(t)) {
      for (int k = 0; k <= 8 && !inside; ++k) {
        const Eigen::Vector3d p = c.a + (c.b - c.a) * (k / 8.0);
        for (const Eigen::Vector3d& d : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(c.radius_m, 0, 0),
                                         Eigen::Vector3d(-c.radius_m, 0, 0),
                                         Eigen::Vector3d(0, c.radius_m, 0),
                                         Eigen::Vector3d(0, -c.radius_m, 0)}) {
          inside = inside || in_zone(p + d);
        }
      }
    }
    const bool stop = m.state() == safety::SafetyState::stop;
    if (inside) {
      if (inside_since < 0.0) inside_since = t;
      if (!stop && t - inside_since > allowed_s) ++misses;
      ++inside_cycles;
    } else {
      inside_since = -1.0;
    }
    if (stop) {
      if (stop_since < 0.0) stop_since = t;
      // The controller reacts in 60 ms and stops in 300 ms.
      if (t - stop_since > 0.06 + 0.30 + 1e-6)
        max_speed_stopped = std::max(max_speed_stopped, cell.tool_speed(t));
    } else {
      stop_since = -1.0;
    }
    // Before the person crosses the door (3 s) and after they are out again (16 s on).
    if (t > 0.6 && t < 3.0) {
      runs_before += m.state() == safety::SafetyState::run;
      false_stops += stop;
    }
    if (t > 16.0) runs_after += m.state() == safety::SafetyState::run;
  };
  run(*app, r);
  EXPECT_EQ(cycles, 900);
  EXPECT_EQ(misses, 0);
  EXPECT_EQ(false_stops, 0);
  EXPECT_EQ(runs_before, static_cast<int>(std::round((3.0 - 0.6) * 30.0)) - 1);
  EXPECT_EQ(runs_after, 14 * 30 - 1);
  EXPECT_LT(max_speed_stopped, 1e-9) << "the arm must stand still 0.36 s after STOP";
  // The person did stand in the zone for seconds (the test would prove nothing otherwise).
  EXPECT_GT(inside_cycles, 60);
}

TEST_F(MonitorCell, WithoutAWorldTheMonitorNeverLeavesStop) {
  auto app = load_monitor({});
  ASSERT_FALSE(app->monitor()->has_world());
  int not_stop = 0;
  std::string reason;
  RunOptions r;
  r.stepped = true;
  r.duration_s = 3.0;
  r.on_cycle = [&](const Application& a, const CycleReport&) {
    not_stop += a.monitor()->state() != safety::SafetyState::stop;
    reason = std::string(a.monitor()->verdict().reason);
  };
  run(*app, r);
  EXPECT_EQ(not_stop, 0);
  EXPECT_NE(reason.find("no static world"), std::string::npos) << reason;
}

TEST_F(MonitorCell, AWorldForAnotherGridOrDamagedIsRefusedWithWhy) {
  io::WorldFile other = result_->world;
  other.resolution_m = 0.05;
  other.voxels.resize(10);
  for (VoxelIndex& v : other.voxels) v = {1, 2, 3};
  const fs::path other_path = *dir_ / "other.scw";
  io::write_world(other_path, other);
  LoadOptions o;
  o.world = other_path;
  try {
    load_monitor(o);
    ADD_FAILURE() << "a world for another grid was accepted";
  } catch (const io::FileError& e) {
    EXPECT_NE(std::string(e.what()).find("other.scw"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("grid"), std::string::npos) << e.what();
  }
  // One flipped byte in the middle of a good file.
  const fs::path damaged = *dir_ / "damaged.scw";
  fs::copy_file(world_path(), damaged, fs::copy_options::overwrite_existing);
  {
    std::fstream f(damaged, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(fs::file_size(damaged) / 2));
    f.put('\x5a');
  }
  o.world = damaged;
  try {
    load_monitor(o);
    ADD_FAILURE() << "a damaged world was accepted";
  } catch (const io::FileError& e) {
    EXPECT_NE(std::string(e.what()).find("damaged"), std::string::npos) << e.what();
  }
}

std::string with_region(const std::string& region) {
  std::string text(embedded_monitor_yaml());
  const std::string marker = "  regions:\n";
  const auto at = text.find(marker);
  return text.substr(0, at + marker.size()) + region + "\n";
}

std::string error_of(const std::string& text) {
  try {
    Application::load_text(text, "bad.yaml", ".");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(MonitorConfig, MalformedRegionsAreOneLineErrorsAtTheirKey) {
  const std::string kind =
      error_of(with_region("    - {name: z, kind: dangerous, box: {min: [0, 0, 0], max: [1, 1, 1]}}"));
  EXPECT_NE(kind.find("bad.yaml:"), std::string::npos) << kind;
  EXPECT_NE(kind.find("unknown region kind 'dangerous'"), std::string::npos) << kind;
  const std::string empty =
      error_of(with_region("    - {name: z, kind: protective, box: {min: [0, 0, 0], max: [0, 1, 1]}}"));
  EXPECT_NE(empty.find("region 'z'"), std::string::npos) << empty;
  const std::string two = error_of(with_region(
      "    - {name: z, kind: warning, box: {min: [0, 0, 0], max: [1, 1, 1]}, capsule: {a: [0, 0, "
      "0], b: [1, 0, 0], radius: 0.1}}"));
  EXPECT_NE(two.find("exactly one of box, cylinder or capsule"), std::string::npos) << two;
  const std::string link = error_of(with_region(
      "    - {name: z, kind: warning, link: elbow, box: {min: [0, 0, 0], max: [1, 1, 1]}}"));
  EXPECT_NE(link.find("no link 'elbow'"), std::string::npos) << link;
  for (const std::string& e : {kind, empty, two, link}) EXPECT_EQ(e.find('\n'), std::string::npos) << e;
}

TEST(MonitorConfig, AUrdfThatDoesNotParseIsNamed) {
  const fs::path dir = fs::temp_directory_path() / "sc_monitor_urdf_test";
  fs::create_directories(dir);
  {
    std::ofstream(dir / "broken.urdf") << "<robot name='x'><link name='a'/><joint name='j' ";
  }
  std::string text(embedded_monitor_yaml());
  const std::string marker = "  connection: sim";
  text.insert(text.find(marker) + marker.size(), "\n  urdf: broken.urdf");
  std::string message;
  try {
    Application::load_text(text, "bad.yaml", dir);
  } catch (const ConfigError& e) {
    message = e.what();
  }
  fs::remove_all(dir);
  EXPECT_NE(message.find("broken.urdf"), std::string::npos) << message;
  EXPECT_NE(message.find("robot.urdf"), std::string::npos) << message;
}

}  // namespace
}  // namespace sc::app
