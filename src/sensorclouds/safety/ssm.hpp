// ISO/TS 15066 speed and separation monitoring: the protective separation distance
//
//   S_p = v_h (T_r + T_s) + v_r T_r + S_s + C + Z_d + Z_r
//
// v_h the person's speed towards the robot, v_r the robot's speed towards the person, T_r the
// time from a person's intrusion to the robot's reaction (the monitor's response plus the
// controller's), T_s the robot's stopping time, S_s its stopping distance, C the intrusion
// distance (how far a body part can reach past the detected point), Z_d and Z_r the position
// uncertainties of the person (the sensors) and of the robot. A region sized by it grows by S_p
// around its nominal shape as the robot's current speed changes.
#pragma once

#include <cmath>
#include <optional>

namespace sc::safety {

struct SsmParams {
  double human_speed_mps = 1.6;  // v_h (ISO 13855's walking speed)
  double reaction_s = 0.1;       // T_r
  double stop_time_s = 0.3;      // T_s
  /// S_s; unset: v_r T_s / 2, a constant deceleration from v_r to standstill in T_s.
  std::optional<double> stop_distance_m;
  double intrusion_m = 0.0;           // C
  double sensor_uncertainty_m = 0.0;  // Z_d
  double robot_uncertainty_m = 0.0;   // Z_r
};

/// S_p for the robot's current speed; a non-finite or negative speed counts as the fastest the
/// caller allows (`max_robot_speed_mps`), since doubt must not shrink a region.
inline double protective_separation_m(const SsmParams& p, double robot_speed_mps,
                                      double max_robot_speed_mps = 3.0) {
  const double v_r = std::isfinite(robot_speed_mps) && robot_speed_mps >= 0.0 ? robot_speed_mps
                                                                              : max_robot_speed_mps;
  const double s_s = p.stop_distance_m ? *p.stop_distance_m : 0.5 * v_r * p.stop_time_s;
  return p.human_speed_mps * (p.reaction_s + p.stop_time_s) + v_r * p.reaction_s + s_s +
         p.intrusion_m + p.sensor_uncertainty_m + p.robot_uncertainty_m;
}

}  // namespace sc::safety
