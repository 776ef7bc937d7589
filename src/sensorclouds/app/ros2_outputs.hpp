// What an application puts out over DDS for ROS 2 nodes, after its cycles:
//   <prefix>/voxels     sensor_msgs/PointCloud2    the active voxels' centres (x, y, z) and the
//                                                  model's scalar fields, at most cloud_rate_hz
//   <prefix>/roi        sensor_msgs/PointCloud2    the voxels some safety sensor's deviation marks
//   <prefix>/safety     sensorclouds_msgs/SafetyState  every cycle: state, reason, fault, speed
//   /diagnostics        diagnostic_msgs/DiagnosticArray once a second: stage timings, sensors
// The cycle's thread only copies into buffers sized when the outputs are made (the clouds'
// voxels up to max_voxels, sampled evenly beyond), and skips the copy while the last one is
// still being sent; a thread of the outputs' own packs and writes the messages.
#pragma once

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/cycle_report.hpp"
#include "sensorclouds/ros2/dds.hpp"

namespace sc::app {

struct Ros2OutputOptions {
  std::string prefix = "/sensorclouds";
  std::string frame_id = "world";
  double cloud_rate_hz = 5.0;
  std::size_t max_voxels = 300000;
  double epoch_s = 0.0;  // added to data time for the stamps
};

struct Ros2OutputStats {
  std::uint64_t states = 0;   // SafetyState messages written
  std::uint64_t clouds = 0;   // voxel clouds written
  std::uint64_t skipped = 0;  // cycles whose copy was skipped: the last was being sent
  std::uint64_t diagnostics = 0;
};

class Ros2Outputs {
 public:
  Ros2Outputs(const Application& app, ros2::Participant& participant,
              const Ros2OutputOptions& options = {});
  ~Ros2Outputs();
  Ros2Outputs(const Ros2Outputs&) = delete;
  Ros2Outputs& operator=(const Ros2Outputs&) = delete;
  /// After every cycle, on the cycle's thread; returns at once.
  void on_cycle(const Application& app, const CycleReport& report);
  Ros2OutputStats stats() const;
  /// The voxel cloud's fields after x, y, z, in order.
  const std::vector<std::string>& fields() const;

  struct Capture;

 private:
  void loop();
  void send(Capture& c);
  Ros2OutputOptions options_;
  struct Writers;
  std::unique_ptr<Writers> writers_;
  std::unique_ptr<Capture> capture_;
  std::mutex mutex_;  // guards capture_ while the thread sends it
  std::condition_variable wake_;
  bool ready_ = false, stop_ = false;
  double next_cloud_s_ = -1e300, next_diag_s_ = -1e300;
  std::atomic<std::uint64_t> states_{0}, clouds_{0}, skipped_{0}, diagnostics_{0};
  std::thread thread_;
};

}  // namespace sc::app
