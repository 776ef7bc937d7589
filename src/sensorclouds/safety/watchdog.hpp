// The fail-safe rules that watch the inputs rather than the scene: every sensor delivers new
// frames in time order and no more than two periods apart, and the robot's joint states are
// fresh and finite. Each breach is reported to the Decision as a fault (STOP, with why).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sensorclouds/robot/joint_state.hpp"
#include "sensorclouds/safety/decision.hpp"

namespace sc::safety {

struct WatchedSensor {
  std::string name;
  double period_s = 0.0;
};

class Watchdog {
 public:
  /// `joint_period_s` 0: no robot to watch.
  Watchdog(std::vector<WatchedSensor> sensors, double joint_period_s, std::size_t joint_count);

  /// Sensor s handed over a frame this cycle. Returns false (and reports the fault at the next
  /// check) when it repeats the last frame or goes back in time; such a frame must not be used.
  bool frame(std::size_t s, double stamp_s, std::uint64_t sequence);
  /// The newest joint state this cycle (nullopt: none received yet).
  void joint_state(const std::optional<robot::JointState>& state);
  /// Reports every fault at time now into `d`; returns whether all inputs are healthy.
  bool check(double now_s, Decision& d);
  bool sensor_healthy(std::size_t s) const { return healthy_.at(s); }
  const std::vector<WatchedSensor>& sensors() const { return sensors_; }

 private:
  struct Seen {
    bool any = false;
    double stamp_s = 0.0;
    std::uint64_t sequence = 0;
    std::optional<Fault> bad_frame;  // this cycle's repeat or reorder, described in `detail`
    std::string detail;
  };
  std::vector<WatchedSensor> sensors_;
  std::vector<Seen> seen_;
  std::vector<bool> healthy_;
  double joint_period_s_;
  std::size_t joint_count_;
  std::optional<robot::JointState> joints_;
  double start_s_ = -1.0;
  // Fault details go into buffers reserved at construction (here and in Seen): a fault that
  // is reported every cycle, a sensor that stays stale, allocates nothing.
  std::string detail_;
};

}  // namespace sc::safety
