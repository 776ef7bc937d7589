// The simulated cell's three sensors as Devices: what their frames hold, their intrinsics and
// mounts, and how a frame for time t is rendered and handed over.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <random>
#include <string>
#include <string_view>
#include <vector>

#include "sensorclouds/core/device.hpp"
#include "sensorclouds/robot/robot_connection.hpp"
#include "sensorclouds/sim/cell.hpp"

namespace sc::app {

/// A fault injected into one of the cell's sensors from a time on (the validation kit's).
struct SensorFault {
  enum class Kind : std::uint8_t {
    drop,     // no frame due at or after from_s arrives
    freeze,   // the frame due first at or after from_s arrives again and again
    repeat,   // that frame arrives twice (in place of the next), then frames go on
    reorder,  // that frame is held back and arrives after the next one
    delay,    // every frame from then on arrives three periods late
    mask,     // from then on something covers `area` of the view, 0.4 m in front of the lens
  };
  std::string device;  // rgbd, laser or thermal
  Kind kind = Kind::drop;
  double from_s = 0.0;
  double area = 0.8;  // mask: the centred fraction of the image (of a laser's beams) covered
};
std::string_view name_of(SensorFault::Kind k);

/// A robot connection whose joint states turn to NaN from a time on (a broken encoder or
/// driver); commands pass through.
class NanJointsFrom final : public robot::RobotConnection {
 public:
  NanJointsFrom(robot::RobotConnection& inner, double from_s) : inner_(inner), from_s_(from_s) {}
  std::optional<robot::JointState> joint_state(double now_s) override;
  void send(const robot::RobotCommand& command) override { inner_.send(command); }
  double period_s() const override { return inner_.period_s(); }

 private:
  robot::RobotConnection& inner_;
  double from_s_;
};

/// A variant of the simulated cell: who walks where, what the sensors suffer.
struct CellScenario {
  sim::CellOptions cell;
  std::vector<SensorFault> faults;
  std::optional<double> nan_joints_from_s;
};

/// Converts the simulator's intrinsics.
PinholeIntrinsics to_intrinsics(const sim::PinholeIntrinsics& k);

class CellDevices {
 public:
  /// Each sensor draws its noise from its own generator (seeded from `seed`), so frames do not
  /// depend on which thread renders them or when.
  explicit CellDevices(const sim::RobotCell& cell, std::uint64_t seed = 1);
  CellDevices(const CellDevices&) = delete;
  CellDevices& operator=(const CellDevices&) = delete;

  /// "rgbd": depth_image frames with depth (f32, m, NaN invalid) and rgb (vec3f in [0, 1]).
  Device& rgbd() { return rgbd_; }
  /// "laser": laser_scan frames with range (f32, m, NaN no return).
  Device& laser() { return laser_; }
  /// "thermal": image frames with temperature (f32, degC).
  Device& thermal() { return thermal_; }
  std::array<Device*, 3> all() { return {&rgbd_, &laser_, &thermal_}; }

  double rate_hz(const Device& device) const;
  /// Injects a fault (one per sensor; a later one replaces it). Throws std::invalid_argument
  /// for an unknown device.
  void inject(const SensorFault& fault);
  const sim::RobotCell& cell() const { return cell_; }

  /// Renders the frame of `device` due at time t (stamp t, the device's next sequence number)
  /// into the frame the device fills next, without publishing it; returns whether it is to be
  /// published (an injected fault may hold it back, or change what it is). One thread per
  /// device at most.
  bool render(Device& device, double t);
  /// render(), then publishes the frame if it is to be.
  void publish(Device& device, double t) {
    if (render(device, t)) device.publish();
  }
  /// Deterministic stepping: publishes every frame due in (last t, t], frame j of a sensor at
  /// j / rate. Returns the number published (a newer frame of a device replaces an older one not
  /// yet taken, as in real time).
  int publish_due(double t);

 private:
  struct Sensor {
    std::mt19937_64 rng;
    std::uint64_t sequence = 0;
    std::uint64_t next_frame = 0;  // for publish_due
    std::optional<SensorFault> fault;
    int faulty_frames = 0;        // frames due since the fault began
    double held_stamp_s = 0.0;    // freeze, repeat, reorder: the frame that comes again or late
    std::uint64_t held_sequence = 0;
  };
  Sensor& sensor_of(const Device& device);
  // The frame's content at time t, stamped t with the next sequence number.
  void render_at(Device& device, Sensor& s, double t);
  bool render_faulty(Device& device, Sensor& s, double t);

  const sim::RobotCell& cell_;
  Device rgbd_, laser_, thermal_;
  std::array<Sensor, 3> sensors_;
  sim::RgbdFrame rgbd_scratch_;
};

/// The default registrations: rgbd -> RgbdInserter(K), laser -> LaserScanInserter(geometry),
/// thermal -> ThermalProjection{K}.
void register_default_inserters(CellDevices& devices);

}  // namespace sc::app
