// The HRC safety monitor's cycle: around each execution of the core's pipeline it places the
// robot and the regions, evaluates every region per sensor and on the fused model, applies the
// fail-safe rules, decides RUN / SLOW / STOP and commands the robot.
//
// The pipeline does the per-voxel work: per safety sensor a Count field of its points and a
// Deviation processor (the voxels with its points that are neither the static world nor the
// robot). The monitor owns what those processors read (the world, the robot's body) and reads
// what they write, once per cycle, over the active voxels:
//
//   before_cycle(t)  joint state from the robot connection -> history; the robot's capsules over
//                    the times the cycle's frames can have (the body the Deviation leaves out);
//                    each region placed on its link and grown by S_p at the robot's speed
//   (pipeline.execute())
//   after_cycle(t)   the frames each sensor handed over -> watchdog; per region and sensor the
//                    densest cluster of that sensor's ROI points, and of all of them (the fused
//                    model); faults; the decision; a command on every change of state
//
// Nothing here allocates after construction (a test counts it), except the event text on a
// change of state once it outgrows the room reserved for it.
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "sensorclouds/core/pipeline.hpp"
#include "sensorclouds/robot/joint_state.hpp"
#include "sensorclouds/robot/robot_connection.hpp"
#include "sensorclouds/robot/robot_model.hpp"
#include "sensorclouds/safety/cluster_count.hpp"
#include "sensorclouds/safety/decision.hpp"
#include "sensorclouds/safety/detection_capability.hpp"
#include "sensorclouds/safety/deviation.hpp"
#include "sensorclouds/safety/region.hpp"
#include "sensorclouds/safety/static_world.hpp"
#include "sensorclouds/safety/view_mask.hpp"
#include "sensorclouds/safety/watchdog.hpp"

namespace sc::safety {

/// A sensor the monitor evaluates: its device, the model fields its points go to, its period.
struct MonitorSensor {
  std::string device;
  std::string points_field;  // a Count (u32) of this sensor's points only
  std::string roi_field;     // its Deviation processor's output (u8)
  double period_s = 0.0;
  // For regions with a smallest object to detect: what the sensor is and where it looks from.
  std::optional<CameraGeometry> camera;
  std::optional<double> laser_increment_rad;
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  // A depth camera on a fixed mount: its view of the static world, for the masked-sensor rule
  // (SensorFrame::depth_m). Unset: the rule does not apply (a laser, a camera on a link).
  std::optional<PinholeIntrinsics> depth_intrinsics;
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
};

/// The robot as the monitor sees it: the chain from the URDF, where its base stands, and the
/// capsules that stand for its links (between consecutive link origins, plus a tool).
struct MonitorRobot {
  const robot::RobotModel* model = nullptr;  // null: no robot
  robot::RobotConnection* connection = nullptr;
  Eigen::Isometry3d T_world_base = Eigen::Isometry3d::Identity();
  double link_radius_m = 0.09;  // covers the links and the joint housings
  double tool_length_m = 0.12;  // along the last link's z, from its origin
  double margin_m = 0.05;       // added to every capsule when leaving the robot out
  double max_speed_mps = 3.0;   // the speed doubt assumes (for SSM)
};

struct MonitorParams {
  DecisionParams decision;
  double slow_fraction = 0.3;  // the speed SLOW commands
  double deadline_s = 0.0;     // a cycle longer than this is a fault; 0: none
  // Every region is watched this much larger than it is (beyond its SSM growth), so that a body
  // is seen before it reaches the region's edge rather than once enough of it is inside: what
  // a person covers while the newest frame waits for a cycle (a 25 Hz laser and 30 Hz cycles:
  // up to 73 ms, 0.12 m at 1.6 m/s) plus the intrusion a sensor needs before its points make a
  // cluster (two beams on a 70 mm leg: about 0.05 m).
  double detection_margin_m = 0.2;
  // Off by default: a protective region's cells (cubes of its cluster size) that no healthy
  // depth camera on a fixed mount sees this cycle, and that one of them, which the static world
  // left them in view of, sees hidden behind something nearer that is not the robot, count as
  // occupied: a view blocked by something new may hide a person. A cell hidden by the robot's
  // own body, inside or behind the static world, or where a camera returns no depth at all
  // (the masked rule's part), does not count.
  bool unseen_is_occupied = false;
};

/// What one sensor handed over this cycle.
struct SensorFrame {
  bool took = false;
  double stamp_s = 0.0;
  std::uint64_t sequence = 0;
  // A depth camera's image (metres, NaN invalid), for the masked-sensor rule; empty otherwise.
  std::span<const float> depth_m;
  std::uint32_t width = 0, height = 0;
};

class Monitor {
 public:
  /// `world` may be null: the monitor then stays in STOP ("no static world") and every voxel
  /// with points deviates. The robot's model and connection must outlive the monitor.
  Monitor(std::vector<RegionSpec> regions, std::vector<MonitorSensor> sensors,
          const MonitorRobot& robot, std::shared_ptr<const StaticWorld> world,
          const MonitorParams& params = {});
  Monitor(const Monitor&) = delete;
  Monitor& operator=(const Monitor&) = delete;

  /// The Deviation processor of sensor s, reading the body and world the monitor owns; register
  /// it in the pipeline before building it.
  Deviation deviation(std::size_t s) const;

  /// Finds the sensors' fields in the built pipeline; throws std::invalid_argument naming the
  /// sensor and the field when one is missing or of another type.
  void attach(const Pipeline& pipeline);

  void before_cycle(double t_s);
  /// `frames` parallel to sensors(); `cycle_s` the cycle's own duration (for the deadline).
  const Verdict& after_cycle(double t_s, std::span<const SensorFrame> frames, double cycle_s);

  const std::vector<RegionSpec>& regions() const { return regions_; }
  const std::vector<MonitorSensor>& sensors() const { return sensors_; }
  const MonitorParams& params() const { return params_; }
  const Verdict& verdict() const { return verdict_; }
  SafetyState state() const { return decision_.state(); }
  bool has_world() const { return world_ != nullptr; }
  const StaticWorld* world() const { return world_.get(); }
  const RobotBody& robot_body() const { return body_; }
  /// The fastest point of the robot (link origins and tool tip) at the last cycle, m/s.
  double robot_speed_mps() const { return robot_speed_mps_; }
  /// Region r as placed at the last cycle (its grown shape).
  const PlacedRegion& placed(std::size_t r) const { return placed_[r]; }
  bool region_violated(std::size_t r) const { return decision_.region_violated(r); }
  /// The densest cluster of sensor s's ROI points in region r at its last frame, and of the
  /// fused model's at the last cycle.
  std::uint32_t sensor_cluster(std::size_t s, std::size_t r) const {
    return sensor_cluster_[s * regions_.size() + r];
  }
  std::uint32_t fused_cluster(std::size_t r) const { return fused_cluster_[r]; }
  /// Region r's cells no healthy sensor sees this cycle (MonitorParams::unseen_is_occupied).
  std::uint32_t unseen_cells(std::size_t r) const { return unseen_cells_[r]; }
  /// The points sensor s must put in one cluster of region r (its density, or its detection
  /// capability for the region's smallest object at the region's far side).
  std::uint32_t sensor_threshold(std::size_t s, std::size_t r) const {
    return sensor_threshold_[s * regions_.size() + r];
  }
  bool sensor_healthy(std::size_t s) const {
    return watchdog_.sensor_healthy(s) && !masked_[s];
  }
  /// Whether sensor s's last frame was masked (ViewMask), and the fraction of its view that was.
  bool sensor_masked(std::size_t s) const { return masked_[s]; }
  double masked_fraction(std::size_t s) const { return masked_fraction_[s]; }
  /// Sensor s's view of the static world (null: the masked-sensor rule does not apply to it).
  const ViewMask* view_mask(std::size_t s) const {
    return view_mask_[s] ? &*view_mask_[s] : nullptr;
  }
  /// The last command sent (nullopt before the first change of state).
  const std::optional<robot::RobotCommand>& last_command() const { return last_command_; }

  /// The verdict at t as one JSON object (no newline): t, state, reason, robot speed, the
  /// regions violated, each sensor's health; for the events file on every change.
  std::string_view event_json(double t_s);

 private:
  void place_robot(double t_s);
  void fill_body(double t_s);
  void evaluate(const Pipeline& pipeline);
  void command(double t_s);
  void thresholds();
  void check_masks(std::span<const SensorFrame> frames);
  void check_unseen(std::span<const SensorFrame> frames);

  std::vector<RegionSpec> regions_;
  std::vector<MonitorSensor> sensors_;
  MonitorRobot robot_;
  std::shared_ptr<const StaticWorld> world_;
  MonitorParams params_;
  Decision decision_;
  Watchdog watchdog_;
  Verdict verdict_;
  std::optional<robot::RobotCommand> last_command_;

  // Robot, per cycle.
  robot::JointHistory<64> history_;
  std::vector<Eigen::Isometry3d> link_poses_;     // T_base_link at the newest state
  std::vector<Eigen::Isometry3d> scratch_poses_;  // for the speed and the body's samples
  std::vector<std::optional<std::size_t>> region_link_;
  double robot_speed_mps_ = 0.0;
  RobotBody body_;
  double body_window_s_ = 0.0;  // the longest sensor period: frames are at most this old

  // Regions, per cycle.
  std::vector<PlacedRegion> placed_;

  // Evaluation.
  const Pipeline* pipeline_ = nullptr;
  std::vector<std::size_t> points_column_, roi_column_;
  std::vector<const std::uint8_t*> roi_of_;      // per cycle: null for a sensor not evaluated
  std::vector<const std::uint32_t*> points_of_;  // per cycle
  std::vector<ClusterCounter> counter_;  // [r]: channel s per sensor, channel S their sum
  std::vector<std::uint32_t> weights_, windows_;  // one per channel, reused
  std::vector<std::uint32_t> sensor_cluster_, fused_cluster_, sensor_threshold_, unseen_cells_;
  std::vector<bool> frame_ok_;
  std::vector<std::optional<ViewMask>> view_mask_;
  std::vector<bool> masked_;
  std::vector<double> masked_fraction_;
  std::string mask_detail_;
  std::string event_;
};

}  // namespace sc::safety
