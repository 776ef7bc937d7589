#include "sensorclouds/robot/simulated_controller.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

namespace sc::robot {

std::string_view name_of(MotionCommand c) {
  switch (c) {
    case MotionCommand::run:
      return "run";
    case MotionCommand::slow:
      return "slow";
    case MotionCommand::protective_stop:
      return "protective_stop";
    case MotionCommand::resume:
      return "resume";
  }
  return "unknown";
}

SpeedScaling::SpeedScaling(const ControllerParams& p) : p_(p) {
  if (!(p.period_s > 0.0) || !(p.reaction_s >= 0.0) || !(p.stop_time_s > 0.0) ||
      !(p.resume_time_s > 0.0)) {
    throw std::invalid_argument(
        "controller: period, stop and resume times must be > 0, the reaction time >= 0");
  }
}

// s moves towards the target at its rate; tau integrates s.
SpeedScaling::State SpeedScaling::advance(State st, double t) const {
  const double dt = t - st.t;
  if (!(dt > 0.0)) return st;
  const double rate = st.target < st.s ? 1.0 / p_.stop_time_s : 1.0 / p_.resume_time_s;
  const double ramp = std::min(dt, std::abs(st.target - st.s) / rate);
  const double s_end = st.target < st.s ? st.s - rate * ramp : st.s + rate * ramp;
  st.tau += 0.5 * (st.s + s_end) * ramp + st.target * (dt - ramp);
  st.s = ramp < dt ? st.target : s_end;
  st.t = t;
  return st;
}

void SpeedScaling::apply(State& st, const Change& c) {
  switch (c.kind) {
    case MotionCommand::protective_stop:
      st.latched = true;
      st.target = 0.0;
      break;
    case MotionCommand::resume:
      st.latched = false;
      st.target = 1.0;
      break;
    case MotionCommand::run:
    case MotionCommand::slow:
      if (!st.latched) st.target = c.target;
      break;
  }
}

void SpeedScaling::command(const RobotCommand& c) {
  if (c.stamp_s < last_command_s_ || !std::isfinite(c.stamp_s)) return;
  last_command_s_ = c.stamp_s;
  Change ch{c.stamp_s + p_.reaction_s, c.kind, 1.0};
  if (c.kind == MotionCommand::slow) ch.target = std::clamp(c.speed_fraction, 0.0, 1.0);
  if (!std::isfinite(ch.target)) ch.target = 0.0;
  if (count_ == kCapacity) {  // fold the oldest change into the base state
    const Change& old = changes_[first_];
    base_ = advance(base_, old.at);
    apply(base_, old);
    first_ = (first_ + 1) % kCapacity;
    --count_;
  }
  changes_[(first_ + count_) % kCapacity] = ch;
  ++count_;
}

SpeedScaling::State SpeedScaling::state_at(double t) const {
  State st = base_;
  if (t < st.t) {  // before the base (only after 64 commands): carried back at the base's speed
    st.tau -= st.s * (st.t - t);
    st.t = t;
    return st;
  }
  for (std::size_t i = 0; i < count_; ++i) {
    const Change& c = changes_[(first_ + i) % kCapacity];
    if (c.at > t) break;
    st = advance(st, c.at);
    apply(st, c);
  }
  return advance(st, t);
}

SpeedScaling::Sample SpeedScaling::at(double t_s) const {
  const State st = state_at(t_s);
  return {st.s, st.tau, st.latched};
}

SimulatedController::SimulatedController(Trajectory trajectory, std::size_t joint_count,
                                         const ControllerParams& params)
    : trajectory_(std::move(trajectory)),
      joint_count_(joint_count),
      params_(params),
      scaling_(params) {
  if (!trajectory_ || joint_count == 0 || joint_count > kMaxJoints) {
    throw std::invalid_argument("SimulatedController: needs a trajectory and 1 to 8 joints");
  }
}

JointState SimulatedController::state_at(double t_s) const {
  SpeedScaling::Sample sample;
  {
    std::lock_guard lock(mutex_);
    sample = scaling_.at(t_s);
  }
  const double tau = sample.programme_time_s, s = sample.scale;
  JointState st;
  st.stamp_s = t_s;
  st.count = joint_count_;
  std::array<double, kMaxJoints> before{}, after{};
  constexpr double h = 1e-4;  // central difference along the programme
  trajectory_(tau, std::span(st.q_rad.data(), joint_count_));
  trajectory_(tau - h, std::span(before.data(), joint_count_));
  trajectory_(tau + h, std::span(after.data(), joint_count_));
  for (std::size_t j = 0; j < joint_count_; ++j)
    st.qd_radps[j] = s * (after[j] - before[j]) / (2.0 * h);
  return st;
}

std::optional<JointState> SimulatedController::joint_state(double now_s) {
  if (!(now_s >= 0.0)) return std::nullopt;
  const double k = std::floor(now_s / params_.period_s + 1e-9);
  return state_at(k * params_.period_s);
}

void SimulatedController::send(const RobotCommand& command) {
  std::lock_guard lock(mutex_);
  scaling_.command(command);
}

void SimulatedController::joints_at(double t_s, std::span<double> q) const {
  double tau;
  {
    std::lock_guard lock(mutex_);
    tau = scaling_.programme_time(t_s);
  }
  trajectory_(tau, q.first(joint_count_));
}

double SimulatedController::scale(double t_s) const {
  std::lock_guard lock(mutex_);
  return scaling_.scale(t_s);
}

double SimulatedController::programme_time(double t_s) const {
  std::lock_guard lock(mutex_);
  return scaling_.programme_time(t_s);
}

}  // namespace sc::robot
