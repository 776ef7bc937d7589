#pragma once
// A simulated 6-axis arm: UR5 kinematics, capsule links with warm joint motors, and a scripted
// periodic pick-and-place motion.
//
// The link poses come from the shipped UR5 URDF (robot::embedded_ur5(): urdfdom and orocos-kdl),
// the chain the safety monitor uses for the real robot. dh_link_poses() keeps the
// Denavit-Hartenberg product the URDF was written from, as the reference tests hold it to.
//
// Kinematics use standard (distal) Denavit-Hartenberg parameters, Craig's T_{i-1,i} =
// Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i), with Universal Robots' published UR5 values:
//
//   joint   a_i [m]     alpha_i    d_i [m]
//     1     0           +pi/2      0.089159
//     2    -0.425        0         0
//     3    -0.39225      0         0
//     4     0           +pi/2      0.10915
//     5     0           -pi/2      0.09465
//     6     0            0         0.0823
//
// Frame 0 is the base (z up along joint 1), frame i the link i frame after joint i, frame 6 the
// tool flange. At all-zero angles the arm is stretched out along base -x with the flange at
// (-0.81725, -0.19145, -0.005491) in the base frame.

#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <memory>
#include <vector>

#include "sensorclouds/robot/robot_model.hpp"

#include "sensorclouds/sim/cell_surface.hpp"
#include "sensorclouds/sim/shapes.hpp"

namespace sc::sim {

using JointAngles = std::array<double, 6>;  // radians, joint 1 (base) to joint 6 (wrist 3)

struct DhParameters {
  double a_m = 0.0;
  double alpha_rad = 0.0;
  double d_m = 0.0;
};

std::array<DhParameters, 6> ur5_dh_parameters();

// The arm is at q exactly at t_s (modulo the period) and moves between consecutive waypoints
// (the last back to the first) on a quintic blend, zero joint velocity and acceleration at each.
struct ArmWaypoint {
  double t_s = 0.0;
  JointAngles q{};
};

struct ArmSpec {
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  std::array<DhParameters, 6> dh = ur5_dh_parameters();
  double tool_length_m = 0.12;  // gripper along flange z
  double period_s = 9.0;
  std::vector<ArmWaypoint> waypoints;  // increasing t_s in [0, period_s); at least one
};

// The cell's arm: base 0.5 m up on a pedestal at the origin, picking at (0.55, -0.20, 0.80) on
// the table and placing at (-0.05, 0.70, 0.55) on the pallet's cartons (tool tip, world frame,
// tool pointing down), a 9 s cycle.
ArmSpec cell_arm_spec();

class Arm {
 public:
  // Shapes per arm: 7 link capsules (base column, upper arm, forearm, three wrist links, tool),
  // then 6 motor housings, one per joint, around its axis.
  static constexpr std::size_t kLinkCount = 7;
  static constexpr std::size_t kShapeCount = 13;

  // Throws std::invalid_argument for no waypoints, a period <= 0 or waypoint times out of order or
  // outside [0, period_s).
  explicit Arm(ArmSpec spec = cell_arm_spec());

  const ArmSpec& spec() const { return spec_; }

  // The programme: the joint angles at programme time t_s (the free-running arm's wall time;
  // RobotCell runs it through a controller that may slow or stop it).
  JointAngles joint_angles(double t_s) const;
  // T_world_frame[i] for DH frames 0 (base) to 6 (flange), from the URDF chain: DH frame i is the
  // URDF link after joint i turned back by q_i (the URDF's comment), frame 6 the flange.
  std::array<Eigen::Isometry3d, 7> link_poses(const JointAngles& q) const;
  // The same from the DH parameters in spec().dh, the reference.
  std::array<Eigen::Isometry3d, 7> dh_link_poses(const JointAngles& q) const;
  // The URDF chain (base, shoulder_link .. wrist_3_link, flange), in the base frame.
  const robot::RobotModel& model() const { return *model_; }
  std::array<Eigen::Isometry3d, 7> link_poses(double t_s) const;
  // The tool tip frame: the flange moved tool_length_m along its z.
  Eigen::Isometry3d T_world_tool(const JointAngles& q) const;

  // kShapeCount shapes, label robot, links first then motors.
  std::vector<Shape> shapes(const JointAngles& q) const;
  std::vector<Shape> shapes(double t_s) const { return shapes(joint_angles(t_s)); }
  std::vector<Capsule> capsules(const JointAngles& q) const;
  std::vector<Capsule> capsules(double t_s) const { return capsules(joint_angles(t_s)); }
  // Parallel to shapes(): links 26-30 C, motors 40-48 C.
  const std::array<Surface, kShapeCount>& surfaces() const { return surfaces_; }

 private:
  ArmSpec spec_;
  std::shared_ptr<const robot::RobotModel> model_;
  std::array<Surface, kShapeCount> surfaces_;
};

}  // namespace sc::sim
