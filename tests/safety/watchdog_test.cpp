#include "sensorclouds/safety/watchdog.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace sc::safety {
namespace {

Decision one_region(std::size_t sensors) {
  const std::vector<std::string> all = {"s0", "s1", "s2"};
  RegionSpec cell;
  cell.name = "cell";
  cell.shape = Box{{0, 0, 0}, {1, 1, 1}};
  return Decision({cell}, {all.begin(), all.begin() + static_cast<long>(sensors)}, {.hold_s = 0.0});
}

robot::JointState joints(double t, std::size_t n = 6) {
  robot::JointState s;
  s.stamp_s = t;
  s.count = n;
  return s;
}

// The fault check's reason for one cycle at `now`.
std::string reason_at(Watchdog& w, Decision& d, double now) {
  d.begin_cycle(now);
  w.check(now, d);
  return std::string(d.end_cycle().reason);
}

TEST(Watchdog, ASensorWhoseNewestFrameIsOlderThanTwoPeriodsIsStale) {
  Watchdog w({{"rgbd", 1.0 / 30}}, 0.0, 0);
  Decision d = one_region(1);
  ASSERT_TRUE(w.frame(0, 1.0, 30));
  EXPECT_EQ(reason_at(w, d, 1.06), "");  // 1.8 periods: fine (falls from STOP at once)
  EXPECT_EQ(reason_at(w, d, 1.07),
            "sensor_stale: sensor 'rgbd': newest frame 0.070 s old (limit 0.067 s)");
  EXPECT_FALSE(w.sensor_healthy(0));
}

TEST(Watchdog, ASensorThatNeverSentAFrameBecomesStaleAfterTwoPeriods) {
  Watchdog w({{"laser", 0.04}}, 0.0, 0);
  Decision d = one_region(1);
  d.begin_cycle(0.0);
  EXPECT_FALSE(w.check(0.0, d));  // nothing seen yet: not healthy, not stale
  EXPECT_EQ(reason_at(w, d, 0.09), "sensor_stale: sensor 'laser': no frame yet");
}

TEST(Watchdog, RepeatedAndReorderedFramesAreRefusedAndStop) {
  Watchdog w({{"rgbd", 1.0 / 30}}, 0.0, 0);
  Decision d = one_region(1);
  ASSERT_TRUE(w.frame(0, 1.0, 30));
  EXPECT_FALSE(w.frame(0, 1.0, 30));
  EXPECT_EQ(reason_at(w, d, 1.01), "frame_repeated: sensor 'rgbd': frame 30 at 1.000 s came again");
  EXPECT_FALSE(w.frame(0, 0.9, 27));
  EXPECT_EQ(reason_at(w, d, 1.02),
            "frame_went_back: sensor 'rgbd': frame 27 at 0.900 s is older than frame 30 at "
            "1.000 s");
  ASSERT_TRUE(w.frame(0, 1.0333, 31));
  d.begin_cycle(1.04);
  EXPECT_TRUE(w.check(1.04, d));
}

TEST(Watchdog, JointStatesMustBeFreshFiniteAndTheRobotsSize) {
  Watchdog w({}, 0.008, 6);
  Decision d = one_region(0);
  EXPECT_EQ(reason_at(w, d, 0.0), "joint_state_stale: no joint state yet");
  w.joint_state(joints(1.0));
  EXPECT_EQ(reason_at(w, d, 1.016), "");
  EXPECT_EQ(reason_at(w, d, 1.017),
            "joint_state_stale: newest joint state 0.017 s old (limit 0.016 s)");
  robot::JointState nan = joints(1.02);
  nan.q_rad[3] = std::numeric_limits<double>::quiet_NaN();
  w.joint_state(nan);
  EXPECT_EQ(reason_at(w, d, 1.02),
            "joint_state_invalid: a joint position or velocity is not finite");
  w.joint_state(joints(1.03, 5));
  EXPECT_EQ(reason_at(w, d, 1.03), "joint_state_invalid: 5 joints, the robot has 6");
}

}  // namespace
}  // namespace sc::safety
