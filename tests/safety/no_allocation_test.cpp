// The decision and the watchdog run in the real-time cycle: once built, their cycles allocate
// nothing, through a violation, a stale sensor reported every cycle, a refused frame, stale
// joints, the hold time and the resume.
#include <gtest/gtest.h>

#include "sensorclouds/cli/alloc_counter.hpp"
#include "sensorclouds/safety/decision.hpp"
#include "sensorclouds/safety/watchdog.hpp"

namespace sc::safety {
namespace {

TEST(SafetyNoAllocation, DecisionAndWatchdogCyclesAllocateNothing) {
  ASSERT_TRUE(cli::alloc_counter_active());
  RegionSpec cell, warn;
  cell.name = "cell";
  cell.shape = Box{{0, 0, 0}, {1, 1, 1}};
  warn.name = "approach";
  warn.kind = RegionKind::warning;
  warn.shape = Box{{-1, -1, 0}, {2, 2, 2}};
  warn.k = 2;
  warn.n = 3;
  Decision d({cell, warn}, {"rgbd", "laser"}, {.hold_s = 0.5});
  Watchdog w({{"rgbd", 1.0 / 30}, {"laser", 0.04}}, 0.008, 6);

  std::uint64_t allocations = 0;
  std::size_t states_seen[3] = {0, 0, 0};
  std::uint64_t sequence = 0;
  for (int k = 0; k < 300; ++k) {
    const double t = k / 30.0;
    robot::JointState joints;
    joints.count = 6;
    joints.stamp_s = k >= 200 && k < 210 ? 6.0 : t;  // stale joints for a while
    cli::AllocCount count;
    d.begin_cycle(t);
    if (k < 100 || k > 130) w.frame(0, t, ++sequence);  // rgbd silent: stale, then back
    if (k == 150) w.frame(0, t, sequence);              // a repeated frame
    w.frame(1, t, static_cast<std::uint64_t>(k));
    w.joint_state(joints);
    w.check(t, d);
    const bool person = k >= 40 && k < 60;
    for (std::size_t s = 0; s < 2; ++s) {
      d.sensor_evaluation(s, 0, person && s == 1);
      d.sensor_evaluation(s, 1, person);
    }
    d.fused_evaluation(0, person);
    d.fused_evaluation(1, person);
    const Verdict v = d.end_cycle();
    allocations += count.stop();
    ++states_seen[static_cast<int>(v.state)];
  }
  EXPECT_EQ(allocations, 0u);
  // The story went through every state, so every path above ran.
  EXPECT_GT(states_seen[0], 0u);
  EXPECT_GT(states_seen[2], 0u);
}

}  // namespace
}  // namespace sc::safety
