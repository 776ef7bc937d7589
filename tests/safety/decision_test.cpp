// One test per rule of the decision: light switch across sensors, fused model beside it, k of
// n, hold time, warning vs protective, and STOP for every fault.
#include "sensorclouds/safety/decision.hpp"

#include <gtest/gtest.h>

namespace sc::safety {
namespace {

RegionSpec region(std::string name, RegionKind kind, int k = 1, int n = 1) {
  RegionSpec r;
  r.name = std::move(name);
  r.kind = kind;
  r.shape = Box{{0, 0, 0}, {1, 1, 1}};
  r.k = k;
  r.n = n;
  return r;
}

// Runs cycles at 30 Hz until the decision leaves its starting STOP with nothing violated.
double settle(Decision& d, std::size_t regions, std::size_t sensors, double t = 0.0) {
  for (int i = 0; i < 100 && (i == 0 || d.state() != SafetyState::run); ++i, t += 1.0 / 30) {
    d.begin_cycle(t);
    for (std::size_t r = 0; r < regions; ++r) {
      for (std::size_t s = 0; s < sensors; ++s) d.sensor_evaluation(s, r, false);
      d.fused_evaluation(r, false);
    }
    d.end_cycle();
  }
  return t;
}

TEST(Decision, StartsInStopAndRunsOnlyAfterTheHoldTime) {
  Decision d({region("cell", RegionKind::protective)}, {"a"}, {.hold_s = 0.5});
  EXPECT_EQ(d.state(), SafetyState::stop);
  d.begin_cycle(0.0);
  d.sensor_evaluation(0, 0, false);
  Verdict v = d.end_cycle();
  EXPECT_EQ(v.state, SafetyState::stop);
  EXPECT_EQ(v.demand, SafetyState::run);
  d.begin_cycle(0.49);
  EXPECT_EQ(d.end_cycle().state, SafetyState::stop);
  d.begin_cycle(0.5);
  v = d.end_cycle();
  EXPECT_EQ(v.state, SafetyState::run);
  EXPECT_TRUE(v.changed);
  EXPECT_EQ(v.reason, "");
}

TEST(Decision, TheFirstSensorToSeeAViolationRaisesItAndTheLastToClearItLowersIt) {
  Decision d({region("cell", RegionKind::protective)}, {"rgbd", "laser"}, {.hold_s = 0.0});
  double t = settle(d, 1, 2);
  ASSERT_EQ(d.state(), SafetyState::run);
  // rgbd sees it: STOP.
  d.begin_cycle(t += 0.03);
  d.sensor_evaluation(0, 0, true);
  Verdict v = d.end_cycle();
  EXPECT_EQ(v.state, SafetyState::stop);
  EXPECT_EQ(v.reason, "region 'cell' (protective) violated: rgbd");
  // laser sees it too, then rgbd clears: the laser still holds the switch.
  d.begin_cycle(t += 0.03);
  d.sensor_evaluation(1, 0, true);
  EXPECT_EQ(d.end_cycle().reason, "region 'cell' (protective) violated: rgbd, laser");
  d.begin_cycle(t += 0.03);
  d.sensor_evaluation(0, 0, false);
  v = d.end_cycle();
  EXPECT_EQ(v.state, SafetyState::stop);
  EXPECT_EQ(d.sensors_latched(0), 1u);
  // A cycle in which the laser has no new frame keeps its latch.
  d.begin_cycle(t += 0.03);
  EXPECT_EQ(d.end_cycle().state, SafetyState::stop);
  // The last one clears: the switch goes off.
  d.begin_cycle(t += 0.03);
  d.sensor_evaluation(1, 0, false);
  EXPECT_EQ(d.end_cycle().state, SafetyState::run);
}

TEST(Decision, TheFusedModelsEvaluationStandsBesideTheSensorsAndTheStricterWins) {
  Decision d({region("near", RegionKind::protective), region("far", RegionKind::warning)}, {"rgbd"},
             {.hold_s = 0.0});
  double t = settle(d, 2, 1);
  // The sensor alone sees the warning region; the fused model sees the protective one.
  d.begin_cycle(t += 0.03);
  d.sensor_evaluation(0, 1, true);
  d.fused_evaluation(0, true);
  Verdict v = d.end_cycle();
  EXPECT_EQ(v.state, SafetyState::stop);
  EXPECT_EQ(v.reason, "region 'near' (protective) violated: fused model");
  d.begin_cycle(t += 0.03);
  d.fused_evaluation(0, false);
  v = d.end_cycle();
  EXPECT_EQ(v.state, SafetyState::slow);
  EXPECT_EQ(v.reason, "region 'far' (warning) violated: rgbd");
}

TEST(Decision, AViolationCountsOnlyInKOfTheLastNFrames) {
  Decision d({region("cell", RegionKind::protective, 2, 3)}, {"rgbd"}, {.hold_s = 0.0});
  double t = settle(d, 1, 1);
  const auto frame = [&](bool violated) {
    d.begin_cycle(t += 0.03);
    d.sensor_evaluation(0, 0, violated);
    return d.end_cycle().state;
  };
  EXPECT_EQ(frame(true), SafetyState::run);   // 1 of the last 3
  EXPECT_EQ(frame(false), SafetyState::run);  // 1 of 3
  EXPECT_EQ(frame(true), SafetyState::stop);  // 2 of 3: t f t
  EXPECT_EQ(frame(false), SafetyState::run);  // f t f: 1 of 3 (no hold time here)
  EXPECT_EQ(frame(false), SafetyState::run);  // t f f
  // A single noisy frame never stops the robot.
  for (int i = 0; i < 10; ++i) {
    EXPECT_EQ(frame(i % 3 == 0), SafetyState::run) << i;
  }
}

TEST(Decision, FallingWaitsForTheHoldTimeAndAnyNewDemandRestartsIt) {
  Decision d({region("cell", RegionKind::protective)}, {"rgbd"}, {.hold_s = 0.5});
  double t = settle(d, 1, 1);
  ASSERT_EQ(d.state(), SafetyState::run);
  d.begin_cycle(t += 0.1);
  d.sensor_evaluation(0, 0, true);
  ASSERT_EQ(d.end_cycle().state, SafetyState::stop);
  const double cleared = t + 0.1;
  d.begin_cycle(cleared);
  d.sensor_evaluation(0, 0, false);
  Verdict v = d.end_cycle();
  EXPECT_EQ(v.state, SafetyState::stop);
  EXPECT_NE(v.reason.find("clear for"), std::string::npos) << v.reason;
  // A violation during the hold restarts it; the hold counts from the first clear cycle.
  d.begin_cycle(cleared + 0.3);
  d.sensor_evaluation(0, 0, true);
  d.end_cycle();
  d.begin_cycle(cleared + 0.4);
  d.sensor_evaluation(0, 0, false);
  d.end_cycle();
  d.begin_cycle(cleared + 0.89);
  EXPECT_EQ(d.end_cycle().state, SafetyState::stop);  // 0.49 s clear
  d.begin_cycle(cleared + 0.9);
  EXPECT_EQ(d.end_cycle().state, SafetyState::run);  // 0.5 s clear
}

TEST(Decision, AWarningRegionSlowsAndAProtectiveOneStops) {
  Decision d({region("warn", RegionKind::warning), region("stop", RegionKind::protective)},
             {"rgbd"}, {.hold_s = 0.0});
  double t = settle(d, 2, 1);
  d.begin_cycle(t += 0.03);
  d.sensor_evaluation(0, 0, true);
  EXPECT_EQ(d.end_cycle().state, SafetyState::slow);
  d.begin_cycle(t += 0.03);
  d.sensor_evaluation(0, 1, true);
  EXPECT_EQ(d.end_cycle().state, SafetyState::stop);
}

TEST(Decision, EveryFaultStopsAndSaysWhy) {
  for (Fault f : {Fault::no_world, Fault::sensor_stale, Fault::frame_repeated,
                  Fault::frame_went_back, Fault::joint_state_stale, Fault::joint_state_invalid,
                  Fault::deadline_missed, Fault::pool_overflow, Fault::sensor_masked}) {
    Decision d({region("cell", RegionKind::protective)}, {"rgbd"}, {.hold_s = 0.5});
    double t = settle(d, 1, 1);
    ASSERT_EQ(d.state(), SafetyState::run);
    d.begin_cycle(t += 0.03);
    d.sensor_evaluation(0, 0, false);
    d.fault(f, "detail");
    const Verdict v = d.end_cycle();
    EXPECT_EQ(v.state, SafetyState::stop) << name_of(f);
    EXPECT_EQ(v.reason, std::string(name_of(f)) + ": detail");
    // And the robot resumes only once the cycles after it have been clear for the hold time.
    const double first_clear = t + 1.0 / 30;
    double resumed = -1.0;
    for (int i = 1; i <= 30 && resumed < 0.0; ++i) {
      d.begin_cycle(t + i / 30.0);
      d.sensor_evaluation(0, 0, false);
      if (d.end_cycle().state == SafetyState::run) resumed = t + i / 30.0;
    }
    EXPECT_GE(resumed, first_clear + 0.5 - 1e-9) << name_of(f);
    EXPECT_LT(resumed, first_clear + 0.5 + 1.0 / 30) << name_of(f);
  }
}

}  // namespace
}  // namespace sc::safety
