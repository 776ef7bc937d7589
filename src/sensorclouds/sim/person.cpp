#include "sensorclouds/sim/person.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <utility>

namespace sc::sim {
namespace {

constexpr double kPi = std::numbers::pi;

double smoothstep(double x) {
  const double s = std::clamp(x, 0.0, 1.0);
  return s * s * (3.0 - 2.0 * s);
}

// The angle b - a wrapped into (-pi, pi].
double angle_difference(double a, double b) {
  double d = std::fmod(b - a, 2.0 * kPi);
  if (d > kPi) {
    d -= 2.0 * kPi;
  } else if (d <= -kPi) {
    d += 2.0 * kPi;
  }
  return d;
}

double blend_angle(double a, double b, double w) {
  return a + w * angle_difference(a, b);
}

double heading_of(const Eigen::Vector2d& d) {
  return std::atan2(d.y(), d.x());
}

// Time to turn in place: to face the robot on arrival, and round before leaving or after
// walking out.
constexpr double kTurnToFaceS = 1.0;
constexpr double kTurnRoundS = 1.2;

// Body dimensions for a 1.75 m person (proportions as props.hpp's standing person), scaled.
constexpr double kLegLength = 0.83;       // hip to ankle centre
constexpr double kFootClearance = 0.005;  // the lower foot hovers this far above the floor
constexpr double kHipY = 0.09;
constexpr double kTorsoY = 0.07, kTorsoLoZ = 1.00, kTorsoHiZ = 1.31, kTorsoRadius = 0.13;
constexpr double kShoulderY = 0.23, kShoulderZ = 1.40;
constexpr double kUpperArmLength = 0.29, kUpperArmRadius = 0.045;
constexpr double kForearmLength = 0.25, kForearmRadius = 0.04, kElbowBendRad = 0.25;
constexpr double kHandOffset = 0.08, kHandRadius = 0.045;
constexpr double kNeckLoZ = 1.44, kNeckHiZ = 1.55, kNeckRadius = 0.05;
constexpr double kHeadZ = 1.64, kHeadRadius = 0.11;

// Unit vector hanging straight down, swung forward (towards person +x) by angle about the
// person's lateral axis.
Eigen::Vector3d swung_down(double angle_rad) {
  return {std::sin(angle_rad), 0.0, -std::cos(angle_rad)};
}

std::array<Surface, kBodyPartCount> person_surfaces() {
  constexpr std::array<float, 3> kShirt = {0.20f, 0.35f, 0.70f};
  constexpr std::array<float, 3> kTrousers = {0.18f, 0.18f, 0.22f};
  constexpr std::array<float, 3> kSkin = {0.87f, 0.68f, 0.57f};
  // Skin stays within [36.45, 36.85] C so that the thermal camera's 3-sigma-truncated noise
  // (at most 0.31 C) never carries it out of the 36.1-37.2 C band; clothing is well below.
  return {{{29.5f, kTrousers},
           {29.5f, kTrousers},
           {32.0f, kShirt},
           {32.0f, kShirt},
           {31.0f, kShirt},
           {31.0f, kShirt},
           {36.55f, kSkin},
           {36.55f, kSkin},
           {36.5f, kSkin},
           {36.5f, kSkin},
           {36.7f, kSkin},
           {36.8f, kSkin}}};
}

std::vector<Shape> body_shapes(const PersonPose& pose, const WalkingPersonSpec& spec) {
  const double scale = spec.height_m / 1.75;
  const double amplitude = std::clamp(pose.speed_mps / spec.speed_mps, 0.0, 1.0);
  const double swing = std::sin(pose.gait_phase_rad);
  const double leg_right = amplitude * spec.leg_swing_rad * swing;
  const double arm_right = -amplitude * spec.arm_swing_rad * swing;  // arms swing against legs
  // The pelvis drops as the legs spread: the lower ankle keeps its clearance above the floor.
  const double leg_radius = spec.leg_radius_m * (1.75 / spec.height_m);  // unscaled, as below
  const double hip_z = leg_radius + kFootClearance + kLegLength * std::cos(leg_right);
  const double dz = hip_z - (leg_radius + kFootClearance + kLegLength);

  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(pose.xy.x(), pose.xy.y(), 0.0);
  T.linear() = Eigen::AngleAxisd(pose.heading_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const auto at = [&](const Eigen::Vector3d& p_person) -> Eigen::Vector3d {
    return T * (scale * p_person);
  };
  const auto capsule = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b, double r) -> Shape {
    return {Capsule{at(a), at(b), scale * r}, Label::person};
  };
  const auto sphere = [&](const Eigen::Vector3d& c, double r) -> Shape {
    return {Sphere{at(c), scale * r}, Label::person};
  };

  std::vector<Shape> s(kBodyPartCount);
  const auto put = [&s](BodyPart part, Shape shape) {
    s[static_cast<std::size_t>(part)] = std::move(shape);
  };
  for (const double side : {-1.0, 1.0}) {  // right (-y), then left (+y)
    const bool right = side < 0.0;
    const double leg = right ? leg_right : -leg_right;
    const double arm = right ? arm_right : -arm_right;
    const Eigen::Vector3d hip(0.0, side * kHipY, hip_z);
    put(right ? BodyPart::right_leg : BodyPart::left_leg,
        capsule(hip, hip + kLegLength * swung_down(leg), leg_radius));
    put(right ? BodyPart::torso_right : BodyPart::torso_left,
        capsule({0.0, side * kTorsoY, kTorsoLoZ + dz}, {0.0, side * kTorsoY, kTorsoHiZ + dz},
                kTorsoRadius));
    const Eigen::Vector3d shoulder(0.0, side * kShoulderY, kShoulderZ + dz);
    const Eigen::Vector3d elbow = shoulder + kUpperArmLength * swung_down(arm);
    put(right ? BodyPart::right_upper_arm : BodyPart::left_upper_arm,
        capsule(shoulder, elbow, kUpperArmRadius));
    // The forearm bends forward a little more when the arm swings forward.
    const Eigen::Vector3d forearm_dir = swung_down(arm + kElbowBendRad + 0.5 * std::max(arm, 0.0));
    const Eigen::Vector3d wrist = elbow + kForearmLength * forearm_dir;
    put(right ? BodyPart::right_forearm : BodyPart::left_forearm,
        capsule(elbow, wrist, kForearmRadius));
    put(right ? BodyPart::right_hand : BodyPart::left_hand,
        sphere(wrist + kHandOffset * forearm_dir, kHandRadius));
  }
  put(BodyPart::neck, capsule({0.0, 0.0, kNeckLoZ + dz}, {0.0, 0.0, kNeckHiZ + dz}, kNeckRadius));
  put(BodyPart::head, sphere({0.0, 0.0, kHeadZ + dz}, kHeadRadius));
  return s;
}

Eigen::Vector3d closest_on_segment(const Capsule& c, const Eigen::Vector3d& p) {
  const Eigen::Vector3d ab = c.b - c.a;
  const double len2 = ab.squaredNorm();
  if (len2 <= 0.0) {
    return c.a;
  }
  return c.a + std::clamp((p - c.a).dot(ab) / len2, 0.0, 1.0) * ab;
}

}  // namespace

std::string_view to_string(BodyPart part) {
  switch (part) {
    case BodyPart::right_leg:
      return "right_leg";
    case BodyPart::left_leg:
      return "left_leg";
    case BodyPart::torso_right:
      return "torso_right";
    case BodyPart::torso_left:
      return "torso_left";
    case BodyPart::right_upper_arm:
      return "right_upper_arm";
    case BodyPart::left_upper_arm:
      return "left_upper_arm";
    case BodyPart::right_forearm:
      return "right_forearm";
    case BodyPart::left_forearm:
      return "left_forearm";
    case BodyPart::right_hand:
      return "right_hand";
    case BodyPart::left_hand:
      return "left_hand";
    case BodyPart::neck:
      return "neck";
    case BodyPart::head:
      return "head";
  }
  return "invalid";
}

WalkingPersonSpec cell_person_spec() {
  WalkingPersonSpec spec;
  spec.path = {{-1.8, -3.45}, {-1.8, -2.1}, {-0.85, -0.78}};
  spec.face_towards = Eigen::Vector2d::Zero();
  return spec;
}

WalkingPerson::WalkingPerson(WalkingPersonSpec spec)
    : spec_(std::move(spec)), surfaces_(person_surfaces()) {
  if (spec_.path.size() < 2 || !(spec_.speed_mps > 0.0) || !(spec_.accel_mps2 > 0.0) ||
      !(spec_.height_m > 0.0) || !(spec_.stride_m > 0.0) || !(spec_.stand_s >= 0.0) ||
      !(spec_.leg_radius_m > 0.0)) {
    throw std::invalid_argument(
        "sc::sim::WalkingPerson: needs two path points and positive speed, acceleration, height, "
        "stride and leg radius");
  }
  cumulative_m_.push_back(0.0);
  for (std::size_t i = 1; i < spec_.path.size(); ++i) {
    cumulative_m_.push_back(cumulative_m_.back() + (spec_.path[i] - spec_.path[i - 1]).norm());
  }
  length_m_ = cumulative_m_.back();
  const double v = spec_.speed_mps;
  const double a = spec_.accel_mps2;
  // Trapezoid: accelerate to v, cruise, brake; a triangle when the path is too short to reach v.
  walk_s_ = length_m_ >= v * v / a ? length_m_ / v + v / a : 2.0 * std::sqrt(length_m_ / a);
  if (!(spec_.enter_at_s >= 0.0) || gone_s() + kTurnRoundS > spec_.period_s) {
    throw std::invalid_argument(
        "sc::sim::WalkingPerson: the period is too short to walk in, stand and walk out");
  }
}

double WalkingPerson::walked_m(double tau_s) const {
  const double a = spec_.accel_mps2;
  const double v_peak = std::min(spec_.speed_mps, std::sqrt(length_m_ * a));
  const double t_ramp = v_peak / a;
  const double tau = std::clamp(tau_s, 0.0, walk_s_);
  if (tau < t_ramp) {
    return 0.5 * a * tau * tau;
  }
  const double d_ramp = 0.5 * a * t_ramp * t_ramp;
  if (tau < walk_s_ - t_ramp) {
    return d_ramp + v_peak * (tau - t_ramp);
  }
  const double left = walk_s_ - tau;
  return std::min(length_m_, length_m_ - 0.5 * a * left * left);
}

double WalkingPerson::speed_at(double tau_s) const {
  const double a = spec_.accel_mps2;
  const double v_peak = std::min(spec_.speed_mps, std::sqrt(length_m_ * a));
  if (tau_s <= 0.0 || tau_s >= walk_s_) {
    return 0.0;
  }
  return std::min({v_peak, a * tau_s, a * (walk_s_ - tau_s)});
}

Eigen::Vector2d WalkingPerson::path_point(double s_m) const {
  const double s = std::clamp(s_m, 0.0, length_m_);
  std::size_t k = 1;
  while (k + 1 < cumulative_m_.size() && cumulative_m_[k] < s) {
    ++k;
  }
  const double seg = cumulative_m_[k] - cumulative_m_[k - 1];
  const double w = seg > 0.0 ? (s - cumulative_m_[k - 1]) / seg : 0.0;
  return spec_.path[k - 1] + w * (spec_.path[k] - spec_.path[k - 1]);
}

// Heading along the path, blended across each corner over corner_radius_m either side (limited
// to half of the shorter neighbouring segment).
double WalkingPerson::path_heading(double s_m) const {
  const double s = std::clamp(s_m, 0.0, length_m_);
  std::size_t k = 1;
  while (k + 1 < cumulative_m_.size() && cumulative_m_[k] < s) {
    ++k;
  }
  const auto segment_heading = [this](std::size_t j) {
    return heading_of(spec_.path[j] - spec_.path[j - 1]);
  };
  const auto corner_radius = [this](std::size_t corner) {  // corner at path point `corner`
    const double before = cumulative_m_[corner] - cumulative_m_[corner - 1];
    const double after = cumulative_m_[corner + 1] - cumulative_m_[corner];
    return std::min({spec_.corner_radius_m, 0.5 * before, 0.5 * after});
  };
  // Near the start of segment k: blending in from segment k-1.
  if (k >= 2) {
    const double r = corner_radius(k - 1);
    const double from_corner = s - cumulative_m_[k - 1];
    if (r > 0.0 && from_corner < r) {
      return blend_angle(segment_heading(k - 1), segment_heading(k),
                         smoothstep((from_corner + r) / (2.0 * r)));
    }
  }
  // Near the end of segment k: blending out into segment k+1.
  if (k + 1 < cumulative_m_.size()) {
    const double r = corner_radius(k);
    const double to_corner = cumulative_m_[k] - s;
    if (r > 0.0 && to_corner < r) {
      return blend_angle(segment_heading(k), segment_heading(k + 1),
                         smoothstep((r - to_corner) / (2.0 * r)));
    }
  }
  return segment_heading(k);
}

PersonPose WalkingPerson::pose(double t_s) const {
  double t = std::fmod(t_s, spec_.period_s);
  if (t < 0.0) {
    t += spec_.period_s;
  }
  const double to_door = path_heading(0.0);
  const double stride_rad_per_m = 2.0 * kPi / spec_.stride_m;
  PersonPose pose;
  if (t < spec_.enter_at_s || t >= gone_s()) {
    // Waiting outside; after walking out, turning round to face the door again.
    const double since_gone = t >= gone_s() ? t - gone_s() : t + spec_.period_s - gone_s();
    pose.xy = spec_.path.front();
    pose.heading_rad = (to_door + kPi) + kPi * smoothstep(since_gone / kTurnRoundS);
    pose.gait_phase_rad = stride_rad_per_m * 2.0 * length_m_;
  } else if (t < arrive_s()) {
    const double tau = t - spec_.enter_at_s;
    const double s = walked_m(tau);
    pose.xy = path_point(s);
    pose.heading_rad = path_heading(s);
    pose.speed_mps = speed_at(tau);
    pose.gait_phase_rad = stride_rad_per_m * s;
  } else if (t < leave_s()) {
    const double tau = t - arrive_s();
    const Eigen::Vector2d& spot = spec_.path.back();
    const double arrived = path_heading(length_m_);
    const double facing =
        (spec_.face_towards - spot).norm() > 0.0 ? heading_of(spec_.face_towards - spot) : arrived;
    const double face_w = smoothstep(tau / kTurnToFaceS);
    const double round_w = smoothstep((tau - (spec_.stand_s - kTurnRoundS)) / kTurnRoundS);
    pose.xy = spot;
    pose.heading_rad = blend_angle(blend_angle(arrived, facing, face_w), arrived + kPi, round_w);
    pose.gait_phase_rad = stride_rad_per_m * length_m_;
  } else {
    const double tau = t - leave_s();
    const double s = length_m_ - walked_m(tau);
    pose.xy = path_point(s);
    pose.heading_rad = path_heading(s) + kPi;
    pose.speed_mps = speed_at(tau);
    pose.gait_phase_rad = stride_rad_per_m * (2.0 * length_m_ - s);
  }
  return pose;
}

std::vector<Shape> WalkingPerson::shapes(double t_s) const {
  return body_shapes(pose(t_s), spec_);
}

std::vector<Capsule> WalkingPerson::capsules(double t_s) const {
  std::vector<Capsule> out;
  for (const Shape& shape : shapes(t_s)) {
    if (const auto* c = std::get_if<Capsule>(&shape.geometry)) {
      out.push_back(*c);
    } else {
      const Sphere& s = std::get<Sphere>(shape.geometry);
      out.push_back({s.centre, s.centre, s.radius_m});
    }
  }
  return out;
}

double WalkingPerson::signed_distance(const Eigen::Vector3d& p_world, double t_s) const {
  double d = std::numeric_limits<double>::infinity();
  for (const Capsule& c : capsules(t_s)) {
    d = std::min(d, (p_world - closest_on_segment(c, p_world)).norm() - c.radius_m);
  }
  return d;
}

}  // namespace sc::sim
