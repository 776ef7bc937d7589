#pragma once
// A walking person: a body of capsules and spheres on a scripted, periodic path with a gait.
//
// Over one period the person waits outside the door, walks in through it to a spot near the
// robot, turns to face the robot and stands there, turns round and walks back out the same way,
// and waits outside again. Walking follows a trapezoidal speed profile; the heading follows the
// path with its corners rounded; legs swing about the hips and arms about the shoulders in
// opposition, with an amplitude proportional to the speed, so standing is standing still. The
// pelvis drops as the legs spread so that the lower foot stays on the floor. Everything is a pure
// function of time.

#include <Eigen/Geometry>
#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include "sensorclouds/sim/cell_surface.hpp"
#include "sensorclouds/sim/shapes.hpp"

namespace sc::sim {

// Shape order of the body. Skin: forearms, hands, neck, head; clothing: the rest.
enum class BodyPart : std::uint8_t {
  right_leg,
  left_leg,
  torso_right,
  torso_left,
  right_upper_arm,
  left_upper_arm,
  right_forearm,
  left_forearm,
  right_hand,
  left_hand,
  neck,
  head,
};
inline constexpr std::size_t kBodyPartCount = 12;

constexpr bool is_skin(BodyPart part) {
  return part == BodyPart::right_forearm || part == BodyPart::left_forearm ||
         part == BodyPart::right_hand || part == BodyPart::left_hand || part == BodyPart::neck ||
         part == BodyPart::head;
}
std::string_view to_string(BodyPart part);

struct WalkingPersonSpec {
  double height_m = 1.75;
  // Floor points (world x, y) from the waiting spot outside to the standing spot near the robot.
  std::vector<Eigen::Vector2d> path;
  Eigen::Vector2d face_towards = Eigen::Vector2d::Zero();  // looked at while standing
  double period_s = 30.0;
  double enter_at_s = 2.0;  // starts walking in
  double stand_s = 5.0;     // time at the standing spot, turns included
  double speed_mps = 1.1;
  double accel_mps2 = 0.8;
  double stride_m = 1.3;          // distance of one gait cycle (two steps)
  double corner_radius_m = 0.35;  // heading blends over this distance either side of a corner
  double leg_swing_rad = 0.35;    // at full speed
  double arm_swing_rad = 0.30;
  double leg_radius_m = 0.075;  // the legs' capsules, at the person's height (0.035: a 70 mm leg)
};

// The cell's person: waits at (-1.8, -3.45) outside the door in the wall y = -3, walks in
// to (-1.8, -2.1), then to (-0.85, -0.78), 1.15 m from the robot's base axis, facing it.
WalkingPersonSpec cell_person_spec();

// Where the person stands at one time: origin on the floor between the feet, heading of their
// forward axis (about world z from +x).
struct PersonPose {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();
  double heading_rad = 0.0;
  double speed_mps = 0.0;
  double gait_phase_rad = 0.0;
};

class WalkingPerson {
 public:
  // Throws std::invalid_argument for a path of fewer than two points, a non-positive speed,
  // acceleration, height or stride, or a period too short for walking in, standing and out.
  explicit WalkingPerson(WalkingPersonSpec spec = cell_person_spec());

  const WalkingPersonSpec& spec() const { return spec_; }
  // The timeline within a period: walks in over [enter_at_s, arrive_s()), stands until
  // leave_s(), walks out until gone_s(), then waits outside.
  double arrive_s() const { return spec_.enter_at_s + walk_s_; }
  double leave_s() const { return arrive_s() + spec_.stand_s; }
  double gone_s() const { return leave_s() + walk_s_; }

  PersonPose pose(double t_s) const;
  // kBodyPartCount shapes in BodyPart order, label person: capsules, spheres for hands and head.
  std::vector<Shape> shapes(double t_s) const;
  // The same body as capsules (a sphere is a capsule with a == b).
  std::vector<Capsule> capsules(double t_s) const;
  // Signed distance to the body: min over parts of (distance to the axis - radius); <= 0 inside.
  double signed_distance(const Eigen::Vector3d& p_world, double t_s) const;
  // Parallel to shapes(): skin 36.5-36.8 C, clothing 29.5-32 C.
  const std::array<Surface, kBodyPartCount>& surfaces() const { return surfaces_; }

 private:
  double path_heading(double s_m) const;
  Eigen::Vector2d path_point(double s_m) const;
  double walked_m(double tau_s) const;  // trapezoid profile, tau since the walk began
  double speed_at(double tau_s) const;

  WalkingPersonSpec spec_;
  std::vector<double> cumulative_m_;  // arc length at each path point
  double length_m_ = 0.0;
  double walk_s_ = 0.0;
  std::array<Surface, kBodyPartCount> surfaces_;
};

}  // namespace sc::sim
