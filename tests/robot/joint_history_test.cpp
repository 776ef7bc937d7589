#include <gtest/gtest.h>

#include <limits>

#include "sensorclouds/robot/joint_state.hpp"

namespace sc::robot {
namespace {

JointState state(double t, double q0, double qd0 = 0.0) {
  JointState s;
  s.stamp_s = t;
  s.count = 2;
  s.q_rad[0] = q0;
  s.q_rad[1] = -q0;
  s.qd_radps[0] = qd0;
  s.qd_radps[1] = -qd0;
  return s;
}

TEST(JointHistory, InterpolatesLinearlyBetweenTheStatesAroundATime) {
  JointHistory<8> h;
  for (int k = 0; k < 5; ++k) ASSERT_TRUE(h.push(state(0.008 * k, 0.1 * k)));
  const auto s = h.at(0.008 * 2.25);
  ASSERT_TRUE(s);
  EXPECT_NEAR(s->q_rad[0], 0.225, 1e-12);
  EXPECT_NEAR(s->q_rad[1], -0.225, 1e-12);
  EXPECT_DOUBLE_EQ(s->stamp_s, 0.018);
  const auto exact = h.at(0.016);
  ASSERT_TRUE(exact);
  EXPECT_NEAR(exact->q_rad[0], 0.2, 1e-12);
}

TEST(JointHistory, RefusesTimesOutsideItsSpanUnlessAllowedAhead) {
  JointHistory<8> h;
  ASSERT_TRUE(h.push(state(1.0, 0.0, 2.0)));
  ASSERT_TRUE(h.push(state(1.008, 0.016, 2.0)));
  EXPECT_FALSE(h.at(0.99));
  EXPECT_FALSE(h.at(1.02));
  const auto ahead = h.at(1.018, 0.016);  // carried on at the newest velocity
  ASSERT_TRUE(ahead);
  EXPECT_NEAR(ahead->q_rad[0], 0.016 + 0.01 * 2.0, 1e-12);
  EXPECT_FALSE(h.at(std::numeric_limits<double>::quiet_NaN()));
}

TEST(JointHistory, KeepsOnlyFiniteStatesNewerThanTheNewest) {
  JointHistory<4> h;
  ASSERT_TRUE(h.push(state(1.0, 0.0)));
  EXPECT_FALSE(h.push(state(1.0, 0.5)));  // repeats the stamp
  EXPECT_FALSE(h.push(state(0.9, 0.5)));  // goes back in time
  JointState nan = state(1.1, 0.0);
  nan.q_rad[1] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(h.push(nan));
  EXPECT_EQ(h.size(), 1u);
  for (int k = 1; k <= 6; ++k) ASSERT_TRUE(h.push(state(1.0 + k, k)));
  EXPECT_EQ(h.size(), 4u);  // a ring: the oldest go
  EXPECT_DOUBLE_EQ(h.oldest().stamp_s, 4.0);
  EXPECT_DOUBLE_EQ(h.newest().stamp_s, 7.0);
  EXPECT_NEAR(h.at(5.5)->q_rad[0], 4.5, 1e-12);
}

}  // namespace
}  // namespace sc::robot
