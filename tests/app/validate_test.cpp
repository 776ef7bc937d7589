// The validation kit on the built-in monitor: every kind of approach stopped in time, every
// fault reaching STOP within two periods for the reason it is; a monitor made blind is caught;
// with one of two sensors blocked the other still stops the arm.
#include "sensorclouds/app/validate.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <map>
#include <set>
#include <string>

#include "sensorclouds/app/cycle_report.hpp"
#include "sensorclouds/app/embedded_cell.hpp"
#include "sensorclouds/app/scan.hpp"
#include "sensorclouds/io/world_file.hpp"

namespace sc::app {
namespace {

namespace fs = std::filesystem;

AppLoader loader(std::string text) {
  return [text = std::move(text)](const LoadOptions& o) {
    return Application::load_text(text, "monitor.yaml", ".", o);
  };
}

class ValidateKit : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    world_ = new fs::path(fs::temp_directory_path() /
                          ("sc_validate_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) + ".scw"));
    LoadOptions o;
    o.empty_cell = true;
    auto app = loader(std::string(embedded_monitor_yaml()))(o);
    io::write_world(*world_, scan(*app, {}).world);
  }
  static void TearDownTestSuite() {
    fs::remove(*world_);
    delete world_;
  }
  static fs::path* world_;
};
fs::path* ValidateKit::world_ = nullptr;

TEST_F(ValidateKit, EveryApproachIsStoppedAndEveryFaultReachesStopInTime) {
  ValidateOptions v;
  v.approaches = 2 * kApproachKinds;
  v.faults = 13;  // every fault of the built-in monitor once: 6 for rgbd, 5 for the laser, joints
  v.seed = 3;
  v.world = *world_;
  const ValidateRun run = validate(loader(std::string(embedded_monitor_yaml())), v);
  ASSERT_EQ(run.results.size(), v.approaches + v.faults);
  EXPECT_DOUBLE_EQ(run.allowed_s, 1.0 / 25.0 + 0.010);
  std::map<ScenarioKind, int> kinds;
  std::set<std::string> faults;
  for (const ScenarioResult& r : run.results) {
    const Scenario& s = run.scenarios[r.index];
    SCOPED_TRACE(s.note);
    ++kinds[r.kind];
    EXPECT_EQ(r.false_stops, 0) << r.false_stop_reason;
    if (r.kind == ScenarioKind::fault) {
      faults.insert((s.sensor.empty() ? "joints" : s.sensor) + " " + s.fault);
      ASSERT_TRUE(r.fault_latency_s.has_value()) << "never stopped";
      EXPECT_TRUE(r.fault_in_time) << *r.fault_latency_s << " s, limit " << s.fault_limit_s;
      if (fault_lasts(s.fault)) {
        EXPECT_TRUE(r.fault_held);
      }
      // Each for its own reason.
      const std::map<std::string, std::string> why = {
          {"drop", "sensor_stale"},       {"delay", "sensor_stale"},
          {"freeze", "frame_repeated"},   {"repeat", "frame_repeated"},
          {"reorder", "frame_went_back"}, {"mask", "sensor_masked"},
          {"nan_joints", "joint_state_invalid"}};
      EXPECT_NE(r.stop_reason.find(why.at(s.fault)), std::string::npos) << r.stop_reason;
      continue;
    }
    EXPECT_TRUE(r.ran);
    EXPECT_FALSE(r.missed) << r.longest_unstopped_s << " s inside below STOP";
    if (r.kind == ScenarioKind::pass_by) {
      EXPECT_FALSE(r.entered);
    } else {
      EXPECT_TRUE(r.entered) << "the walk must reach the region for the test to mean anything";
      ASSERT_TRUE(r.response_s.has_value());
      EXPECT_LE(*r.response_s, run.allowed_s);
    }
  }
  for (std::size_t k = 0; k < kApproachKinds; ++k)
    EXPECT_EQ(kinds[static_cast<ScenarioKind>(k)], 2) << name_of(static_cast<ScenarioKind>(k));
  EXPECT_EQ(faults.size(), 12u);  // 6 + 5 + 1 kinds, the 13th repeats the first
}

// A protective region no sensor can ever fill (a million points per cluster): the kit must
// report the walk-ins as misses, or it proves nothing.
TEST_F(ValidateKit, AMonitorThatCannotSeeIsCaught) {
  std::string text(embedded_monitor_yaml());
  const std::string detect = "      detect: 0.07                          # each sensor";
  const auto at = text.find(detect);
  ASSERT_NE(at, std::string::npos);
  text.replace(at, detect.size(), "      # blind");
  const auto density = text.find("{points: 70, cluster: 0.1}");
  text.replace(density, std::string("{points: 70, cluster: 0.1}").size(), "{points: 1000000, cluster: 0.1}");
  ValidateOptions v;
  v.approaches = 1;  // a walk in
  v.faults = 0;
  v.world = *world_;
  const ValidateRun run = validate(loader(text), v);
  ASSERT_EQ(run.results.size(), 1u);
  EXPECT_TRUE(run.results[0].entered);
  EXPECT_TRUE(run.results[0].missed);
  EXPECT_GT(run.results[0].longest_unstopped_s, 0.5);
}

// Two safety sensors, one of them blocked (its view of the person): the other stops the arm.
TEST_F(ValidateKit, WithOneOfTwoSensorsBlockedThePersonStillCausesStop) {
  const AppLoader load = loader(std::string(embedded_monitor_yaml()));
  LoadOptions o;
  o.world = *world_;
  const auto app = load(o);
  ValidateOptions v;
  v.approaches = 1;
  v.faults = 0;
  v.seed = 5;
  const Scenario walk = make_scenarios(*app, v).at(0);
  ASSERT_EQ(walk.kind, ScenarioKind::walk_in);
  for (const bool camera_blocked : {true, false}) {
    SCOPED_TRACE(camera_blocked ? "camera blocked" : "laser blocked");
    Scenario s = walk;
    s.cell.cell.person_hidden_from_rgbd = camera_blocked;
    s.cell.cell.person_hidden_from_laser = !camera_blocked;
    const ScenarioResult r = run_scenario(load, s, *world_);
    EXPECT_TRUE(r.entered);
    EXPECT_FALSE(r.missed) << r.longest_unstopped_s;
    ASSERT_TRUE(r.response_s.has_value());
    EXPECT_LE(*r.response_s, 1.0 / 25.0 + 0.010);
  }
}

// The empty cell, something covering the middle quarter of the camera's view from 3 s (too
// little for the masked rule, which needs 60 %): off by default, nothing is there and the arm
// runs on; with unseen_is_occupied the protective cells the cover hides count as occupied and
// the arm stops. Either way the arm's own shadow alone never stops it (RUN from 1 s to 3 s).
TEST_F(ValidateKit, UnseenProtectiveCellsCountAsOccupiedOnlyWhenAsked) {
  struct Outcome {
    bool ran_before = true;  // RUN in every cycle from 1 s to 3 s
    bool stopped_after = false;
    std::uint32_t unseen_before = 0, unseen_after = 0;
  };
  const auto run = [&](bool unseen_is_occupied) {
    std::string text(embedded_monitor_yaml());
    if (unseen_is_occupied) {
      const std::size_t at = text.find("\nsafety:\n");
      EXPECT_NE(at, std::string::npos);
      text.insert(at + 9, "  unseen_is_occupied: true\n");
    }
    auto scenario = std::make_shared<CellScenario>();
    scenario->cell.person_present = false;
    scenario->faults.push_back({.device = "rgbd", .kind = SensorFault::Kind::mask, .from_s = 3.0,
                                .area = 0.25});
    LoadOptions o;
    o.world = *world_;
    o.threads = 1;
    o.scenario = scenario;
    auto app = loader(text)(o);
    safety::Monitor& m = *app->monitor();
    EXPECT_EQ(m.params().unseen_is_occupied, unseen_is_occupied);
    CycleReport report(*app);
    Outcome out;
    for (int k = 0; k < 150; ++k) {  // 5 s at 30 Hz
      const double t = k / 30.0;
      for (AppDevice& d : app->devices()) d.source->publish_due(*d.device, t);
      m.before_cycle(t);
      app->pipeline().execute();
      report.update(*app, t);
      fill_monitor_frames(*app, report);
      const safety::Verdict& v = m.after_cycle(t, app->monitor_frames(), 0.0);
      EXPECT_FALSE(m.sensor_masked(0)) << "a quarter of the view is not a masked camera";
      std::uint32_t unseen = 0;
      for (std::size_t r = 0; r < m.regions().size(); ++r) unseen += m.unseen_cells(r);
      if (t >= 1.0 && t < 3.0) {
        out.ran_before &= v.state == safety::SafetyState::run;
        out.unseen_before = std::max(out.unseen_before, unseen);
      }
      if (t >= 3.2) {
        out.stopped_after |= v.state == safety::SafetyState::stop;
        out.unseen_after = std::max(out.unseen_after, unseen);
      }
    }
    return out;
  };
  const Outcome off = run(false);
  EXPECT_TRUE(off.ran_before);
  EXPECT_FALSE(off.stopped_after) << "off by default: a cover alone does not stop the arm";
  EXPECT_EQ(off.unseen_after, 0u);
  const Outcome on = run(true);
  EXPECT_TRUE(on.ran_before) << "the arm's own shadow must not stop it";
  EXPECT_EQ(on.unseen_before, 0u);
  EXPECT_TRUE(on.stopped_after);
  EXPECT_GT(on.unseen_after, 0u);
}

TEST_F(ValidateKit, TheSeedAloneDrawsTheScenarios) {
  LoadOptions o;
  o.world = *world_;
  const auto app = loader(std::string(embedded_monitor_yaml()))(o);
  ValidateOptions v;
  v.approaches = 12;
  v.faults = 4;
  const std::vector<Scenario> a = make_scenarios(*app, v), b = make_scenarios(*app, v);
  v.seed = 2;
  const std::vector<Scenario> c = make_scenarios(*app, v);
  ASSERT_EQ(a.size(), 16u);
  int differ = 0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].note, b[i].note);
    EXPECT_EQ(a[i].duration_s, b[i].duration_s);
    differ += a[i].note != c[i].note;
  }
  EXPECT_GT(differ, 8);
}

}  // namespace
}  // namespace sc::app
