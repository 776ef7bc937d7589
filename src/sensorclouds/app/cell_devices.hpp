// The simulated cell's three sensors as Devices: what their frames hold, their intrinsics and
// mounts, and how a frame for time t is rendered and handed over.
#pragma once

#include <array>
#include <cstdint>
#include <random>

#include "sensorclouds/core/device.hpp"
#include "sensorclouds/sim/cell.hpp"

namespace sc::app {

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
  const sim::RobotCell& cell() const { return cell_; }

  /// Renders the frame of `device` for time t (stamp t, the device's next sequence number) into
  /// the frame the device fills next, without publishing it. One thread per device at most.
  void render(Device& device, double t);
  /// render(), then publishes the frame.
  void publish(Device& device, double t) {
    render(device, t);
    device.publish();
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
  };
  Sensor& sensor_of(const Device& device);

  const sim::RobotCell& cell_;
  Device rgbd_, laser_, thermal_;
  std::array<Sensor, 3> sensors_;
  sim::RgbdFrame rgbd_scratch_;
};

/// The default registrations: rgbd -> RgbdInserter(K), laser -> LaserScanInserter(geometry),
/// thermal -> ThermalProjection{K}.
void register_default_inserters(CellDevices& devices);

}  // namespace sc::app
