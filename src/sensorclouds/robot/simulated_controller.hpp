// A simulated robot controller: runs a programmed trajectory at a speed scale that obeys the
// monitor's commands after a reaction time, with bounded deceleration and acceleration, and
// publishes joint states at its period.
//
// The programme is a trajectory q(tau) in programme time tau; the controller advances tau at
// the speed scale s(t) in [0, 1] (tau' = s), so slowing to a fraction or stopping changes the
// arm's speed along the same path, as a real controller's speed override does. A command sent
// at t takes effect at t + reaction_s; from then s ramps towards its target at 1 / stop_time_s
// per second going down and 1 / resume_time_s going up. A protective stop latches: run and slow
// commands are ignored until resume. s and tau are exact piecewise linear and quadratic
// functions of t, so the state at any time is defined, whichever thread asks.
#pragma once

#include <array>
#include <cstddef>
#include <functional>
#include <mutex>
#include <optional>
#include <span>
#include <stdexcept>

#include "sensorclouds/robot/robot_connection.hpp"

namespace sc::robot {

struct ControllerParams {
  double period_s = 0.008;      // joint states at 125 Hz
  double reaction_s = 0.06;     // command to the first change of speed
  double stop_time_s = 0.30;    // full speed to standstill
  double resume_time_s = 0.50;  // standstill to full speed
};

/// The speed scale s(t) and programme time tau(t) under a sequence of commands; tau(0) = 0,
/// s(0) = 1. Not thread-safe (SimulatedController locks around it).
class SpeedScaling {
 public:
  explicit SpeedScaling(const ControllerParams& p);
  /// Commands must come in non-decreasing time; an earlier one is ignored.
  void command(const RobotCommand& c);
  struct Sample {
    double scale = 1.0;
    double programme_time_s = 0.0;
    bool latched = false;  // a protective stop latched (it latches when it takes effect)
  };
  Sample at(double t_s) const;
  double scale(double t_s) const { return at(t_s).scale; }
  double programme_time(double t_s) const { return at(t_s).programme_time_s; }
  bool stopped_latched(double t_s) const { return at(t_s).latched; }

 private:
  struct State {
    double t = 0.0, s = 1.0, tau = 0.0, target = 1.0;
    bool latched = false;
  };
  struct Change {
    double at = 0.0;  // effect time
    MotionCommand kind = MotionCommand::run;
    double target = 1.0;
  };
  static constexpr std::size_t kCapacity = 64;
  State advance(State st, double t) const;  // no change in between
  State state_at(double t) const;
  static void apply(State& st, const Change& c);

  ControllerParams p_;
  State base_;  // the state at base_.t, after every change folded into it
  std::array<Change, kCapacity> changes_{};
  std::size_t first_ = 0, count_ = 0;
  double last_command_s_ = -1e300;
};

/// The trajectory: fills q (joint_count() joints) at programme time tau.
using Trajectory = std::function<void(double tau_s, std::span<double> q)>;

class SimulatedController final : public RobotConnection {
 public:
  SimulatedController(Trajectory trajectory, std::size_t joint_count,
                      const ControllerParams& params = {});

  /// The newest state at or before now: the one stamped floor(now / period) * period.
  std::optional<JointState> joint_state(double now_s) override;
  void send(const RobotCommand& command) override;
  double period_s() const override { return params_.period_s; }

  /// The state exactly at t (positions on the trajectory, velocities s(t) * dq/dtau).
  JointState state_at(double t_s) const;
  /// Joint positions at t, for rendering the arm.
  void joints_at(double t_s, std::span<double> q) const;
  double scale(double t_s) const;
  double programme_time(double t_s) const;
  const ControllerParams& params() const { return params_; }
  std::size_t joint_count() const { return joint_count_; }

 private:
  Trajectory trajectory_;
  std::size_t joint_count_;
  ControllerParams params_;
  mutable std::mutex mutex_;
  SpeedScaling scaling_;
};

}  // namespace sc::robot
