#pragma once
// The simulated human-robot-collaboration cell: room, UR5-like arm, walking person, and three
// fixed sensors (overhead RGB-D camera, floor-level laser scanner, thermal camera), with ground
// truth for tests of the whole system.
//
// Shape ids are stable for the cell's lifetime: the static layout's first (cell_layout.hpp),
// then the arm's Arm::kShapeCount shapes, then the person's kBodyPartCount. Every query takes
// the time t_s; the person repeats every 30 s. The arm runs its 9 s programme through the cell's
// robot controller (robot::SimulatedController): at full speed unless a monitor sent it
// commands, it is at the programme's angles at programme time t_s. Every output is a function of
// t_s and of the commands sent (which change only the future, after the controller's reaction
// time), and, for sensor frames, of the generator's state.
//
// Sensors (world frame: z up, floor z = 0, room x, y in [-3, 3]):
//   RGB-D   640 x 480, 60 deg HFOV (fx = fy = 554.26), 30 Hz, at (2.0, 1.2, 2.8) looking down
//           39 deg towards the door over the robot; DepthCamera noise 1.5e-3 z^2, 4 px border,
//           2 % dropout, depth in [0.3, 8] m, incidence <= 85 deg.
//   laser   541 beams over 270 deg at 0.5 deg, 25 Hz, 0.25 m above the floor in the corner
//           (2.8, -2.8), facing the room's centre; sigma 1 cm, max range 10 m.
//   thermal 160 x 120, 57 deg HFOV, 9 Hz, on the wall x = +3 at (2.85, -1.6, 2.4), looking
//           at the person's standing spot; sigma 0.1 C, ambient 22 C.

#include <Eigen/Geometry>
#include <limits>
#include <memory>
#include <random>
#include <span>
#include <vector>

#include "sensorclouds/robot/simulated_controller.hpp"
#include "sensorclouds/sim/arm.hpp"
#include "sensorclouds/sim/cell_layout.hpp"
#include "sensorclouds/sim/cell_rgbd_camera.hpp"
#include "sensorclouds/sim/laser_scanner.hpp"
#include "sensorclouds/sim/person.hpp"
#include "sensorclouds/sim/scene.hpp"
#include "sensorclouds/sim/thermal_camera.hpp"

namespace sc::sim {

DepthCamera cell_rgbd_depth_camera();
ThermalCameraSpec cell_thermal_camera_spec();
LaserScannerSpec cell_laser_scanner_spec();

// What a cell may differ in from the default one (the validation kit's scenarios).
struct CellOptions {
  robot::ControllerParams controller;
  // false: the person stays away (below the floor, out of every sensor's view), as a cell is
  // when its static world is scanned.
  bool person_present = true;
  WalkingPersonSpec person = cell_person_spec();
  // The RGB-D camera's (the laser's) view of the person is blocked: rendered without them, as
  // behind an obstacle that sensor cannot see past.
  bool person_hidden_from_rgbd = false;
  bool person_hidden_from_laser = false;
};

// Renders are const but not thread-safe: each sensor reuses scratch buffers between frames, so
// render one frame per sensor at a time (different sensors may run on different threads).
class RobotCell {
 public:
  // `person_present` false: the person stays away (below the floor, out of every view), as a
  // cell is when its static world is scanned.
  explicit RobotCell(const robot::ControllerParams& controller = {}, bool person_present = true);
  explicit RobotCell(const CellOptions& options);
  bool person_present() const { return person_present_; }
  bool person_hidden_from_rgbd() const { return hidden_from_rgbd_; }
  bool person_hidden_from_laser() const { return hidden_from_laser_; }

  const CellLayout& layout() const { return layout_; }
  const Arm& arm() const { return arm_; }
  const WalkingPerson& person() const { return person_; }
  const RgbdCamera& rgbd_camera() const { return rgbd_; }
  const ThermalCamera& thermal_camera() const { return thermal_; }
  const LaserScanner& laser_scanner() const { return laser_; }

  // Shape ids.
  const Scene& static_scene() const { return static_scene_; }
  ShapeId first_arm_id() const { return static_cast<ShapeId>(layout_.shapes.size()); }
  ShapeId first_person_id() const {
    return first_arm_id() + static_cast<ShapeId>(Arm::kShapeCount);
  }
  std::size_t shape_count() const {
    return layout_.shapes.size() + Arm::kShapeCount + kBodyPartCount;
  }
  bool is_arm(ShapeId id) const { return id >= first_arm_id() && id < first_person_id(); }
  bool is_person(ShapeId id) const {
    return id >= first_person_id() && static_cast<std::size_t>(id) < shape_count();
  }
  bool is_skin(ShapeId id) const {
    return is_person(id) && sc::sim::is_skin(static_cast<BodyPart>(id - first_person_id()));
  }
  // Temperature and colour of every shape id (constant over time).
  std::span<const Surface> surfaces() const { return surfaces_; }

  // The arm's controller: joint states out, the monitor's commands in. Thread-safe; commands
  // sent through it change what every render and query of a later time sees.
  robot::SimulatedController& controller() const { return *controller_; }
  // The arm's joint angles at t_s, from the controller.
  JointAngles joint_angles(double t_s) const;
  // T_world_frame of the arm's DH frames 0 .. 6 at t_s (Arm::link_poses).
  std::array<Eigen::Isometry3d, 7> arm_link_poses(double t_s) const {
    return arm_.link_poses(joint_angles(t_s));
  }
  // The tool tip's speed at t_s (m/s), from the controller's joint velocities.
  double tool_speed(double t_s) const;

  // The arm's shapes, then the person's, at t_s (ids first_arm_id() + i).
  std::vector<Shape> moving_shapes(double t_s) const;
  // The whole cell at t_s: every shape id, as one Scene.
  Scene scene_at(double t_s) const;

  RgbdFrame render_rgbd(double t_s, std::mt19937_64& rng) const;
  RgbdFrame render_rgbd_noiseless(double t_s) const;
  // Into `out`, reusing its buffers: no per-frame allocation of images.
  void render_rgbd(double t_s, std::mt19937_64& rng, RgbdFrame& out) const;
  ThermalImage render_thermal(double t_s, std::mt19937_64& rng) const;
  ThermalImage render_thermal_noiseless(double t_s) const;
  LaserScan render_laser(double t_s, std::mt19937_64& rng) const;
  LaserScan render_laser_noiseless(double t_s) const;

  // Ground truth.
  std::vector<Capsule> person_capsules(double t_s) const;
  std::vector<Capsule> arm_capsules(double t_s) const;
  // <= 0 inside the person's body (see WalkingPerson::signed_distance).
  double distance_to_person(const Eigen::Vector3d& p_world, double t_s) const {
    return person_present_ ? person_.signed_distance(p_world, t_s)
                           : std::numeric_limits<double>::infinity();
  }
  // Whether the thermal camera sees p_world at t_s: p projects into the image (in front of the
  // camera, within the pixel-centre bounds), and the ray from the camera towards p meets no
  // surface before |p - camera| - tolerance_m. A point on a surface the camera faces counts as
  // visible; one behind another surface, or outside the field of view, does not.
  bool visible_from_thermal(const Eigen::Vector3d& p_world, double t_s, double tolerance_m) const;

 private:
  // The arm's shapes, and the person's unless `hidden` (that sensor's view of them blocked).
  std::vector<Shape> shapes_seen(double t_s, bool hidden) const;
  MovingShapes moving_view(const std::vector<Shape>& shapes) const {
    return {first_arm_id(), shapes};
  }

  bool person_present_ = true;
  bool hidden_from_rgbd_ = false;
  bool hidden_from_laser_ = false;
  CellLayout layout_;
  Arm arm_;
  std::shared_ptr<robot::SimulatedController> controller_;
  WalkingPerson person_;
  Scene static_scene_;
  std::vector<Surface> surfaces_;
  RgbdCamera rgbd_;
  ThermalCamera thermal_;
  LaserScanner laser_;
};

}  // namespace sc::sim
