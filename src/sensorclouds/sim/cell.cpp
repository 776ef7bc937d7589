#include "sensorclouds/sim/cell.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <span>

namespace sc::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
// Where an absent person stands: far below the floor, out of every sensor's view.
const Eigen::Vector3d kAway(0.0, 0.0, -50.0);

void move_away(std::span<Shape> shapes) {
  for (Shape& s : shapes) {
    if (auto* c = std::get_if<Capsule>(&s.geometry)) {
      c->a += kAway;
      c->b += kAway;
    } else if (auto* sp = std::get_if<Sphere>(&s.geometry)) {
      sp->centre += kAway;
    }
  }
}

std::vector<Surface> all_surfaces(const CellLayout& layout, const Arm& arm,
                                  const WalkingPerson& person) {
  std::vector<Surface> s = layout.surfaces;
  s.insert(s.end(), arm.surfaces().begin(), arm.surfaces().end());
  s.insert(s.end(), person.surfaces().begin(), person.surfaces().end());
  return s;
}

}  // namespace

DepthCamera cell_rgbd_depth_camera() {
  DepthCamera camera;
  const double fx = 320.0 / std::tan(30.0 * kDeg);  // 60 degrees across 640 pixels
  camera.intrinsics = {640, 480, fx, fx, 319.5, 239.5};
  camera.T_world_sensor = optical_pose_yaw_pitch({2.0, 1.2, 2.8}, 208.5 * kDeg, 39.0 * kDeg);
  camera.noise.axial_sigma_coeff_per_m = 1.5e-3;
  camera.noise.truncation_sigmas = 3.0;
  camera.invalid.border_px = 4;
  camera.invalid.dropout_probability = 0.02;
  camera.invalid.min_depth_m = 0.3;
  camera.invalid.max_depth_m = 8.0;
  camera.invalid.max_incidence_rad = 85.0 * kDeg;
  return camera;
}

ThermalCameraSpec cell_thermal_camera_spec() {
  ThermalCameraSpec spec;
  const double fx = 80.0 / std::tan(28.5 * kDeg);
  spec.intrinsics = {160, 120, fx, fx, 79.5, 59.5};
  spec.T_world_sensor = optical_pose_yaw_pitch({2.85, -1.6, 2.4}, 167.5 * kDeg, 19.0 * kDeg);
  return spec;
}

LaserScannerSpec cell_laser_scanner_spec() {
  LaserScannerSpec spec;
  spec.T_world_sensor = Eigen::Isometry3d::Identity();
  spec.T_world_sensor.translation() = Eigen::Vector3d(2.8, -2.8, 0.25);
  spec.T_world_sensor.linear() =
      Eigen::AngleAxisd(135.0 * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return spec;
}

RobotCell::RobotCell(const robot::ControllerParams& controller, bool person_present)
    : RobotCell(CellOptions{.controller = controller, .person_present = person_present}) {}

RobotCell::RobotCell(const CellOptions& options)
    : person_present_(options.person_present),
      hidden_from_rgbd_(options.person_hidden_from_rgbd),
      hidden_from_laser_(options.person_hidden_from_laser),
      layout_(make_cell_layout()),
      arm_(),
      controller_(std::make_shared<robot::SimulatedController>(
          [arm = arm_](double tau_s, std::span<double> q) {
            const JointAngles a = arm.joint_angles(tau_s);
            std::copy(a.begin(), a.end(), q.begin());
          },
          6, options.controller)),
      person_(options.person),
      static_scene_(layout_.shapes),
      surfaces_(all_surfaces(layout_, arm_, person_)),
      rgbd_(cell_rgbd_depth_camera(), 30.0, static_scene_),
      thermal_(cell_thermal_camera_spec(), static_scene_),
      laser_(cell_laser_scanner_spec(), static_scene_) {}

JointAngles RobotCell::joint_angles(double t_s) const {
  JointAngles q{};
  controller_->joints_at(t_s, q);
  return q;
}

double RobotCell::tool_speed(double t_s) const {
  // The tool tip's velocity is J(q) qd; by central differences along the joint velocities.
  const robot::JointState s = controller_->state_at(t_s);
  JointAngles q{}, lo{}, hi{};
  std::copy_n(s.q_rad.begin(), 6, q.begin());
  constexpr double h = 1e-6;  // seconds along qd
  for (std::size_t j = 0; j < 6; ++j) {
    lo[j] = q[j] - h * s.qd_radps[j];
    hi[j] = q[j] + h * s.qd_radps[j];
  }
  return (arm_.T_world_tool(hi).translation() - arm_.T_world_tool(lo).translation()).norm() /
         (2.0 * h);
}

std::vector<Capsule> RobotCell::arm_capsules(double t_s) const {
  return arm_.capsules(joint_angles(t_s));
}

std::vector<Capsule> RobotCell::person_capsules(double t_s) const {
  std::vector<Capsule> out = person_.capsules(t_s);
  if (!person_present_) {
    for (Capsule& c : out) {
      c.a += kAway;
      c.b += kAway;
    }
  }
  return out;
}

std::vector<Shape> RobotCell::moving_shapes(double t_s) const {
  std::vector<Shape> shapes = arm_.shapes(joint_angles(t_s));
  std::vector<Shape> body = person_.shapes(t_s);
  if (!person_present_) move_away(body);
  shapes.insert(shapes.end(), body.begin(), body.end());
  return shapes;
}

Scene RobotCell::scene_at(double t_s) const {
  std::vector<Shape> shapes = layout_.shapes;
  const std::vector<Shape> moving = moving_shapes(t_s);
  shapes.insert(shapes.end(), moving.begin(), moving.end());
  return Scene(std::move(shapes));
}

std::vector<Shape> RobotCell::shapes_seen(double t_s, bool hidden) const {
  std::vector<Shape> shapes = moving_shapes(t_s);
  // Away as the absent person is; the ids stay the person's.
  if (hidden) move_away(std::span(shapes).subspan(Arm::kShapeCount));
  return shapes;
}

RgbdFrame RobotCell::render_rgbd(double t_s, std::mt19937_64& rng) const {
  const std::vector<Shape> moving = shapes_seen(t_s, hidden_from_rgbd_);
  return rgbd_.render(moving_view(moving), surfaces_, rng);
}

void RobotCell::render_rgbd(double t_s, std::mt19937_64& rng, RgbdFrame& out) const {
  const std::vector<Shape> moving = shapes_seen(t_s, hidden_from_rgbd_);
  rgbd_.render(moving_view(moving), surfaces_, rng, out);
}

RgbdFrame RobotCell::render_rgbd_noiseless(double t_s) const {
  const std::vector<Shape> moving = shapes_seen(t_s, hidden_from_rgbd_);
  return rgbd_.render_noiseless(moving_view(moving), surfaces_);
}

ThermalImage RobotCell::render_thermal(double t_s, std::mt19937_64& rng) const {
  const std::vector<Shape> moving = moving_shapes(t_s);
  return thermal_.render(moving_view(moving), surfaces_, rng);
}

ThermalImage RobotCell::render_thermal_noiseless(double t_s) const {
  const std::vector<Shape> moving = moving_shapes(t_s);
  return thermal_.render_noiseless(moving_view(moving), surfaces_);
}

LaserScan RobotCell::render_laser(double t_s, std::mt19937_64& rng) const {
  const std::vector<Shape> moving = shapes_seen(t_s, hidden_from_laser_);
  return laser_.render(moving_view(moving), rng);
}

LaserScan RobotCell::render_laser_noiseless(double t_s) const {
  const std::vector<Shape> moving = shapes_seen(t_s, hidden_from_laser_);
  return laser_.render_noiseless(moving_view(moving));
}

bool RobotCell::visible_from_thermal(const Eigen::Vector3d& p_world, double t_s,
                                     double tolerance_m) const {
  const Eigen::Isometry3d& T = thermal_.T_world_sensor();
  const Eigen::Vector3d p_sensor = T.inverse() * p_world;
  if (!(p_sensor.z() > 0.0)) {
    return false;
  }
  const PinholeIntrinsics& k = thermal_.intrinsics();
  const double u = k.fx * p_sensor.x() / p_sensor.z() + k.cx;
  const double v = k.fy * p_sensor.y() / p_sensor.z() + k.cy;
  if (u < 0.0 || v < 0.0 || u > k.width - 1.0 || v > k.height - 1.0) {
    return false;
  }
  const Eigen::Vector3d offset = p_world - T.translation();
  const double distance_m = offset.norm();
  Ray ray;
  ray.origin = T.translation();
  ray.direction = offset / distance_m;
  ray.t_max = distance_m - tolerance_m;
  if (!(ray.t_max > 0.0)) {
    return true;  // within tolerance of the camera itself
  }
  Hit best = static_scene_.cast(ray);
  for (const Shape& shape : moving_shapes(t_s)) {
    Ray clipped = ray;
    clipped.t_max = best.t;
    if (const auto hit = intersect(shape, clipped)) {
      best.t = hit->t;
      best.shape_id = 0;
    }
  }
  return !best.hit();
}

}  // namespace sc::sim
