// The scan's devices marked `pose: icp` (the thesis' CloudBuilder): each new frame is registered
// by point-to-plane ICP against the world built so far, starting from the device's mount (the
// config's mount is only the first guess), and reaches the pipeline at the registered pose only
// when ICP converged with a fitness below the device's threshold. A frame that does not
// register is held back: that cycle runs without it, and nothing of it enters the world.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/safety/icp.hpp"

namespace sc::app {

/// What the scan did with a device registered by ICP.
struct ScanRegistration {
  std::string device;
  std::uint64_t merged = 0;    // frames registered and merged
  std::uint64_t rejected = 0;  // frames held back (not converged, or fitness too high)
  /// The merged frames' registered poses, averaged; none when no frame was merged.
  std::optional<Eigen::Isometry3d> T_world_sensor;
  double spread_m = 0.0;  // RMS distance of the frames' positions from that mean
  double fitness_m2 = std::numeric_limits<double>::infinity();      // the merged frames' mean
  Eigen::Isometry3d T_world_mount = Eigen::Isometry3d::Identity();  // the first guess
};

/// A frame's points in its sensor's frame: the x, y, z columns of a points frame, a depth
/// image's valid pixels back-projected with the device's intrinsics, or a laser scan's returns
/// within its range limits. Empty when the frame lacks what its kind needs.
std::vector<Eigen::Vector3f> sensor_points(const PointFrame& frame, const Device& device);

class ScanIcp {
 public:
  /// The application's devices with `pose: icp` (none: every call does nothing).
  explicit ScanIcp(Application& app);
  bool empty() const { return devices_.empty(); }

  /// Whether the target should be rebuilt for a world of `points` points: it has none yet, or
  /// the world grew or shrank by more than a tenth since it was built.
  bool wants_world(std::size_t points) const;
  /// The world built so far, in world coordinates (one point per voxel).
  void set_world(std::span<const Eigen::Vector3f> p_world);

  /// After the sources published a cycle's frames, before the pipeline runs: takes each
  /// device's new frame, registers it, and hands it back to the device at the registered pose
  /// when it holds.
  void register_frames();

  std::vector<ScanRegistration> results() const;

 private:
  struct Entry {
    Device* device = nullptr;
    IcpRegistration registration;
    ScanRegistration result;
    std::vector<Eigen::Isometry3d> poses;  // of the merged frames
    double fitness_sum_m2 = 0.0;
  };
  std::vector<Entry> devices_;
  std::optional<safety::IcpTarget> target_;
  std::size_t target_world_points_ = 0;
};

}  // namespace sc::app
