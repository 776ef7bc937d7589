#include "sensorclouds/safety/ssm.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace sc::safety {
namespace {

TEST(Ssm, AWorkedExampleOfTheProtectiveSeparationDistance) {
  // v_h 1.6 m/s, T_r 0.1 s, T_s 0.3 s, v_r 1.0 m/s, S_s from constant deceleration
  // (1.0 * 0.3 / 2 = 0.15 m), C 0.2 m, Z_d 0.1 m, Z_r 0.02 m:
  //   1.6 * 0.4 + 1.0 * 0.1 + 0.15 + 0.2 + 0.1 + 0.02 = 0.64 + 0.1 + 0.15 + 0.32 = 1.21 m
  SsmParams p;
  p.human_speed_mps = 1.6;
  p.reaction_s = 0.1;
  p.stop_time_s = 0.3;
  p.intrusion_m = 0.2;
  p.sensor_uncertainty_m = 0.1;
  p.robot_uncertainty_m = 0.02;
  EXPECT_NEAR(protective_separation_m(p, 1.0), 1.21, 1e-12);
  // A stopped robot: only the person's approach and the margins, 0.64 + 0.32 m.
  EXPECT_NEAR(protective_separation_m(p, 0.0), 0.96, 1e-12);
  // A given stopping distance replaces v_r T_s / 2.
  p.stop_distance_m = 0.4;
  EXPECT_NEAR(protective_separation_m(p, 1.0), 1.46, 1e-12);
}

TEST(Ssm, AnUnknownRobotSpeedCountsAsTheFastest) {
  SsmParams p;
  const double fastest = protective_separation_m(p, 3.0);
  EXPECT_DOUBLE_EQ(protective_separation_m(p, std::numeric_limits<double>::quiet_NaN()), fastest);
  EXPECT_DOUBLE_EQ(protective_separation_m(p, -1.0), fastest);
  EXPECT_GT(protective_separation_m(p, 2.0), protective_separation_m(p, 1.0));
}

}  // namespace
}  // namespace sc::safety
