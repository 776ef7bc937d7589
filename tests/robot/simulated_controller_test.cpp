// The simulated controller's speed scale and programme time, against a brute-force integration
// of the same ramps, and its joint states.
#include "sensorclouds/robot/simulated_controller.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace sc::robot {
namespace {

constexpr ControllerParams kParams{
    .period_s = 0.008, .reaction_s = 0.06, .stop_time_s = 0.3, .resume_time_s = 0.5};

// The same dynamics stepped at 1 us: commands in effect after the reaction time, s ramping at
// its rate towards the target, a latched stop ignoring run and slow.
struct Stepped {
  std::vector<RobotCommand> commands;
  double tau_at(double t_end, double* s_end = nullptr) const {
    constexpr double dt = 1e-6;
    double s = 1.0, tau = 0.0, target = 1.0;
    bool latched = false;
    std::size_t next = 0;
    const auto steps = static_cast<long>(std::llround(t_end / dt));
    for (long k = 0; k < steps; ++k) {
      const double t = static_cast<double>(k) * dt;
      while (next < commands.size() && commands[next].stamp_s + kParams.reaction_s <= t + 1e-12) {
        const RobotCommand& c = commands[next++];
        if (c.kind == MotionCommand::protective_stop) {
          latched = true;
          target = 0.0;
        } else if (c.kind == MotionCommand::resume) {
          latched = false;
          target = 1.0;
        } else if (!latched) {
          target = c.kind == MotionCommand::slow ? c.speed_fraction : 1.0;
        }
      }
      const double rate = target < s ? 1.0 / kParams.stop_time_s : 1.0 / kParams.resume_time_s;
      const double s_next =
          target < s ? std::max(target, s - rate * dt) : std::min(target, s + rate * dt);
      tau += 0.5 * (s + s_next) * dt;
      s = s_next;
    }
    if (s_end) *s_end = s;
    return tau;
  }
};

TEST(SpeedScaling, WithoutCommandsTheProgrammeRunsInRealTime) {
  SpeedScaling sc(kParams);
  EXPECT_DOUBLE_EQ(sc.scale(3.0), 1.0);
  EXPECT_DOUBLE_EQ(sc.programme_time(3.0), 3.0);
}

TEST(SpeedScaling, AStopTakesEffectAfterTheReactionTimeAndRampsDownInTheStopTime) {
  SpeedScaling sc(kParams);
  sc.command({MotionCommand::protective_stop, 0.0, 1.0});
  EXPECT_DOUBLE_EQ(sc.scale(1.05), 1.0);           // still reacting
  EXPECT_NEAR(sc.scale(1.06 + 0.15), 0.5, 1e-12);  // half way down
  EXPECT_DOUBLE_EQ(sc.scale(1.06 + 0.3), 0.0);     // stopped
  // Analytic: full speed to 1.06, then the ramp's area 0.3 / 2, then nothing.
  EXPECT_NEAR(sc.programme_time(5.0), 1.06 + 0.15, 1e-12);
  EXPECT_TRUE(sc.stopped_latched(1.1));
  EXPECT_FALSE(sc.stopped_latched(1.0));
}

TEST(SpeedScaling, ALatchedStopIgnoresRunAndSlowUntilResume) {
  const std::vector<RobotCommand> commands = {
      {MotionCommand::slow, 0.25, 0.5},  {MotionCommand::protective_stop, 0.0, 1.0},
      {MotionCommand::run, 1.0, 1.5},    {MotionCommand::slow, 0.5, 1.7},
      {MotionCommand::resume, 1.0, 2.0}, {MotionCommand::slow, 0.3, 3.0},
      {MotionCommand::run, 1.0, 3.2}};
  SpeedScaling sc(kParams);
  for (const RobotCommand& c : commands) sc.command(c);
  EXPECT_DOUBLE_EQ(sc.scale(1.8), 0.0);  // run and slow did nothing
  Stepped reference{commands};
  for (double t : {0.3, 0.7, 1.2, 1.9, 2.3, 2.9, 3.1, 3.5, 4.0}) {
    double s_ref = 0.0;
    const double tau_ref = reference.tau_at(t, &s_ref);
    EXPECT_NEAR(sc.programme_time(t), tau_ref, 2e-6) << "t " << t;
    EXPECT_NEAR(sc.scale(t), s_ref, 2e-6) << "t " << t;
  }
}

TEST(SpeedScaling, CommandsGoingBackInTimeAreIgnored) {
  SpeedScaling sc(kParams);
  sc.command({MotionCommand::slow, 0.5, 2.0});
  sc.command({MotionCommand::protective_stop, 0.0, 1.0});
  EXPECT_NEAR(sc.scale(10.0), 0.5, 1e-12);
}

TEST(SpeedScaling, ManyCommandsKeepTheProgrammeTimeExact) {
  // More commands than the ring holds: the oldest fold into the base state.
  std::vector<RobotCommand> commands;
  for (int k = 0; k < 200; ++k)
    commands.push_back({k % 2 ? MotionCommand::run : MotionCommand::slow, 0.4, 0.05 * k});
  SpeedScaling sc(kParams);
  for (const RobotCommand& c : commands) sc.command(c);
  Stepped reference{commands};
  EXPECT_NEAR(sc.programme_time(10.5), reference.tau_at(10.5), 2e-5);
}

TEST(SimulatedController, JointStatesComeOnThePeriodWithTheScaledVelocity) {
  // q_j(tau) = (j + 1) tau: dq/dt = s (j + 1).
  SimulatedController c(
      [](double tau, std::span<double> q) {
        for (std::size_t j = 0; j < q.size(); ++j) q[j] = static_cast<double>(j + 1) * tau;
      },
      3, kParams);
  const auto s = c.joint_state(0.0203);
  ASSERT_TRUE(s);
  EXPECT_NEAR(s->stamp_s, 0.016, 1e-12);
  EXPECT_EQ(s->count, 3u);
  EXPECT_NEAR(s->q_rad[2], 3 * 0.016, 1e-9);
  EXPECT_NEAR(s->qd_radps[1], 2.0, 1e-6);
  c.send({MotionCommand::slow, 0.5, 1.0});
  const JointState later = c.state_at(2.0);
  EXPECT_NEAR(later.qd_radps[0], 0.5, 1e-6);
  // Over a period the positions move by what the velocities say.
  const JointState a = c.state_at(1.1), b = c.state_at(1.108);
  EXPECT_NEAR((b.q_rad[2] - a.q_rad[2]) / 0.008, 0.5 * (a.qd_radps[2] + b.qd_radps[2]), 1e-6);
  EXPECT_FALSE(c.joint_state(-1.0));
}

TEST(SimulatedController, AfterAStopTheArmStandsStill) {
  SimulatedController c([](double tau, std::span<double> q) { q[0] = std::sin(tau); }, 1, kParams);
  c.send({MotionCommand::protective_stop, 0.0, 2.0});
  std::array<double, 1> q1{}, q2{};
  c.joints_at(2.5, q1);
  c.joints_at(9.0, q2);
  EXPECT_EQ(q1[0], q2[0]);
  EXPECT_EQ(c.state_at(3.0).qd_radps[0], 0.0);
}

}  // namespace
}  // namespace sc::robot
