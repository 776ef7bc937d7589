#include "sensorclouds/sim/arm.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <utility>

namespace sc::sim {
namespace {

// T_{i-1,i} = Rz(theta) Tz(d) Tx(a) Rx(alpha), written out.
Eigen::Isometry3d dh_transform(double theta, const DhParameters& p) {
  const double ct = std::cos(theta), st = std::sin(theta);
  const double ca = std::cos(p.alpha_rad), sa = std::sin(p.alpha_rad);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() << ct, -st * ca, st * sa,  //
      st, ct * ca, -ct * sa,            //
      0.0, sa, ca;
  T.translation() << p.a_m * ct, p.a_m * st, p.d_m;
  return T;
}

// Quintic blend 10 s^3 - 15 s^4 + 6 s^5: 0 -> 1 with zero first and second derivatives at both
// ends, so the joints start and stop without a jerk in velocity.
double quintic_blend(double s) {
  return s * s * s * (10.0 + s * (-15.0 + 6.0 * s));
}

// Link capsule radii (base column to tool), and the motor housings: half length along the
// joint axis and radius, joint 1 to 6. Roughly a UR5's tube and joint sizes.
constexpr std::array<double, Arm::kLinkCount> kLinkRadius = {0.075, 0.060, 0.050, 0.045,
                                                             0.045, 0.040, 0.030};
constexpr std::array<double, 6> kMotorHalfLength = {0.045, 0.070, 0.060, 0.050, 0.045, 0.040};
constexpr std::array<double, 6> kMotorRadius = {0.080, 0.075, 0.065, 0.050, 0.048, 0.045};

std::array<Surface, Arm::kShapeCount> arm_surfaces() {
  constexpr std::array<float, 3> kLinkRgb = {0.72f, 0.76f, 0.80f};
  constexpr std::array<float, 3> kMotorRgb = {0.15f, 0.35f, 0.65f};
  constexpr std::array<float, 3> kToolRgb = {0.20f, 0.20f, 0.22f};
  // Links run a few degrees above ambient; the joint motors are the warm spots.
  constexpr std::array<float, Arm::kLinkCount> kLinkC = {27.5f, 28.0f, 27.0f, 28.5f,
                                                         29.0f, 29.5f, 26.5f};
  constexpr std::array<float, 6> kMotorC = {44.0f, 48.0f, 46.0f, 42.0f, 41.0f, 40.0f};
  std::array<Surface, Arm::kShapeCount> s;
  for (std::size_t i = 0; i < Arm::kLinkCount; ++i) {
    s[i] = {kLinkC[i], i + 1 == Arm::kLinkCount ? kToolRgb : kLinkRgb};
  }
  for (std::size_t j = 0; j < 6; ++j) {
    s[Arm::kLinkCount + j] = {kMotorC[j], kMotorRgb};
  }
  return s;
}

}  // namespace

std::array<DhParameters, 6> ur5_dh_parameters() {
  constexpr double kHalfPi = std::numbers::pi / 2.0;
  return {{{0.0, kHalfPi, 0.089159},
           {-0.425, 0.0, 0.0},
           {-0.39225, 0.0, 0.0},
           {0.0, kHalfPi, 0.10915},
           {0.0, -kHalfPi, 0.09465},
           {0.0, 0.0, 0.0823}}};
}

ArmSpec cell_arm_spec() {
  ArmSpec spec;
  spec.T_world_base.translation() = Eigen::Vector3d(0.0, 0.0, 0.5);
  // Joint angles solved offline (damped Gauss-Newton on the FK above) for the tool tip at the
  // listed world points with the tool z axis straight down; rounded to 1e-4 rad (< 1 mm).
  const JointAngles pick_above = {-0.1612, -1.8265, -0.9989, -1.8870, 1.5708, -1.7320};  // z 0.92
  const JointAngles pick = {-0.1612, -1.7795, -1.3688, -1.5641, 1.5708, -1.7320};  // (.55 -.2 .8)
  const JointAngles place_above = {1.7983, -2.0826, -1.1545, -1.4753, 1.5708, -1.3433};  // z .72
  const JointAngles place = {1.7983, -2.2004, -1.4189, -1.0930, 1.5708, -1.3433};  // (-.05 .7 .55)
  spec.period_s = 9.0;
  spec.waypoints = {{0.0, pick_above},  {1.0, pick},  {1.6, pick},  {2.6, pick_above},
                    {5.0, place_above}, {6.0, place}, {6.6, place}, {7.6, place_above}};
  return spec;
}

Arm::Arm(ArmSpec spec)
    : spec_(std::move(spec)),
      model_(std::make_shared<const robot::RobotModel>(robot::embedded_ur5())),
      surfaces_(arm_surfaces()) {
  if (spec_.waypoints.empty() || !(spec_.period_s > 0.0)) {
    throw std::invalid_argument("sc::sim::Arm: needs at least one waypoint and a period > 0");
  }
  double previous = -1.0;
  for (const ArmWaypoint& w : spec_.waypoints) {
    if (!(w.t_s > previous) || !(w.t_s < spec_.period_s) || w.t_s < 0.0) {
      throw std::invalid_argument(
          "sc::sim::Arm: waypoint times must increase within [0, period_s)");
    }
    previous = w.t_s;
  }
}

JointAngles Arm::joint_angles(double t_s) const {
  const std::vector<ArmWaypoint>& w = spec_.waypoints;
  double t = std::fmod(t_s, spec_.period_s);
  if (t < 0.0) {
    t += spec_.period_s;
  }
  // Before the first waypoint we are on the wrap-around segment from the last one.
  std::size_t k = w.size() - 1;
  for (std::size_t i = 0; i < w.size(); ++i) {
    if (w[i].t_s <= t) {
      k = i;
    }
  }
  const ArmWaypoint& from = w[k];
  const ArmWaypoint& to = w[(k + 1) % w.size()];
  double t_from = from.t_s;
  double t_to = to.t_s;
  if (k + 1 == w.size()) {
    t_to += spec_.period_s;
    if (t < t_from) {
      t += spec_.period_s;
    }
  }
  const double span = t_to - t_from;
  const double s = span > 0.0 ? quintic_blend(std::clamp((t - t_from) / span, 0.0, 1.0)) : 0.0;
  JointAngles q;
  for (std::size_t j = 0; j < 6; ++j) {
    q[j] = from.q[j] + s * (to.q[j] - from.q[j]);
  }
  return q;
}

std::array<Eigen::Isometry3d, 7> Arm::link_poses(const JointAngles& q) const {
  // URDF links: 0 base, 1 .. 6 shoulder_link .. wrist_3_link, 7 flange.
  std::array<Eigen::Isometry3d, 8> urdf;
  model_->link_poses(q, urdf);
  std::array<Eigen::Isometry3d, 7> T;
  T[0] = spec_.T_world_base * urdf[0];
  for (std::size_t i = 1; i < 6; ++i) {
    T[i] = spec_.T_world_base * urdf[i + 1] * Eigen::AngleAxisd(-q[i], Eigen::Vector3d::UnitZ());
  }
  T[6] = spec_.T_world_base * urdf[7];
  return T;
}

std::array<Eigen::Isometry3d, 7> Arm::dh_link_poses(const JointAngles& q) const {
  std::array<Eigen::Isometry3d, 7> T;
  T[0] = spec_.T_world_base;
  for (std::size_t i = 0; i < 6; ++i) {
    T[i + 1] = T[i] * dh_transform(q[i], spec_.dh[i]);
  }
  return T;
}

std::array<Eigen::Isometry3d, 7> Arm::link_poses(double t_s) const {
  return link_poses(joint_angles(t_s));
}

Eigen::Isometry3d Arm::T_world_tool(const JointAngles& q) const {
  return link_poses(q)[6] * Eigen::Translation3d(0.0, 0.0, spec_.tool_length_m);
}

std::vector<Shape> Arm::shapes(const JointAngles& q) const {
  const std::array<Eigen::Isometry3d, 7> T = link_poses(q);
  std::vector<Shape> out;
  out.reserve(kShapeCount);
  for (std::size_t i = 0; i < 6; ++i) {  // link i+1 joins frame origins i and i+1
    out.push_back(
        {Capsule{T[i].translation(), T[i + 1].translation(), kLinkRadius[i]}, Label::robot});
  }
  const Eigen::Vector3d flange = T[6].translation();
  out.push_back(
      {Capsule{flange, flange + spec_.tool_length_m * T[6].linear().col(2), kLinkRadius[6]},
       Label::robot});
  for (std::size_t j = 0; j < 6; ++j) {  // joint j+1 turns about z of frame j at its origin
    const Eigen::Vector3d c = T[j].translation();
    const Eigen::Vector3d half = kMotorHalfLength[j] * T[j].linear().col(2);
    out.push_back({Capsule{c - half, c + half, kMotorRadius[j]}, Label::robot});
  }
  return out;
}

std::vector<Capsule> Arm::capsules(const JointAngles& q) const {
  std::vector<Capsule> out;
  for (const Shape& s : shapes(q)) {
    out.push_back(std::get<Capsule>(s.geometry));
  }
  return out;
}

}  // namespace sc::sim
