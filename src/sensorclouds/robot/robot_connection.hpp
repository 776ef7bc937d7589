// The monitor's link to a robot controller: timestamped joint states in, motion commands out.
//
// A real robot's driver (a vendor's real-time interface, ROS 2's joint_states) and the simulated
// cell's controller both implement it; the safety monitor knows nothing else of the robot.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

#include "sensorclouds/robot/joint_state.hpp"

namespace sc::robot {

enum class MotionCommand : std::uint8_t {
  run,              // full programmed speed
  slow,             // a fraction of the programmed speed
  protective_stop,  // stop and stay stopped until resume
  resume,           // leave a protective stop, back to full speed
};
std::string_view name_of(MotionCommand c);

struct RobotCommand {
  MotionCommand kind = MotionCommand::run;
  double speed_fraction = 1.0;  // for slow, in [0, 1]
  double stamp_s = 0.0;         // when the monitor decided it (data time)
};

class RobotConnection {
 public:
  virtual ~RobotConnection() = default;
  /// The newest joint state the controller has sent by `now_s`, or nullopt when none yet.
  virtual std::optional<JointState> joint_state(double now_s) = 0;
  /// Sends a command; never blocks the caller's cycle.
  virtual void send(const RobotCommand& command) = 0;
  /// The controller's joint state period (for the staleness rule: older than two is stale).
  virtual double period_s() const = 0;
};

}  // namespace sc::robot
