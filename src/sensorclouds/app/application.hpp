// A whole application from one YAML file: the grid, the pipeline's options, the devices (what
// their frames hold, where their frames come from, where they are mounted, their inserters), the
// aggregators, the processors and the outputs. The loader registers exactly what the C++ API
// would (SensorCloud, Device::register_inserter, register_aggregator, register_processor), in
// the file's order, and builds the pipeline.
//
//   grid: {voxels: 256, resolution: 0.025, origin: center}   # corner, or [x, y, z]
//   options: {threads: 1, block_capacity: 32768, active_capacity: 262144, rate: 30, seed: 1}
//   devices:
//     - name: rgbd
//       source: {sim: rgbd}            # or {pcd: [a.pcd, b.pcd], rate: 10, loop: true},
//                                      # {ply: [...]}, {depth_sequence: DIR}, {replay: DIR},
//                                      # {mcap: bag.mcap, topic: /points} (a rosbag2; an
//                                      # image's: camera_info: /cam/camera_info, field: depth)
//       mount: {position: [0, 0, 1], rpy_deg: [0, 0, 90]}   # or quaternion: [w, x, y, z];
//                                      # or {link: tool, position: ..., rpy_deg: ...}
//       inserters: [rgbd]              # or [{module: rgbd, min_depth: 0.3}]
//       pose: icp                      # scan: registered against the world built so far, from
//       icp: {fitness: 1e-3, max_distance: 0.05}   # the mount; merged only when it holds
//     - name: cam0                     # a recording: PCD files in time order, each frame at
//       source: {pcd: {files: "rec/cam0/*.pcd", stamps: rec/cam0/stamps.csv}}  # its CSV stamp
//                                      # (or rate: 30 instead of stamps; played once unless
//                                      # loop: true); see frame_stamps.hpp for the CSV
//       mount: viewpoint               # each frame's pose: its file's VIEWPOINT
//       inserters: [{module: points, points: points_cam0}]
//   aggregators: [{module: mean, fields: [x, y, z]}]
//   processors: [{module: thermal_filter, lo: 36.1, hi: 37.2}]
//   outputs:
//     events: events.jsonl
//     exports: [{path: "out/model_{cycle}.pcd", every: 1.0, fields: [x, y, z], select: human}]
//
// Devices may also state kind, fields ({name: type}), intrinsics ({width, height, fx, fy, cx,
// cy}), laser ({angle_min_deg, angle_increment_deg, beams, range_min, range_max}) and weight;
// what they leave out comes from the source. Input paths are relative to the file's folder,
// output paths to the working directory. Every error is a ConfigError naming file:line and key.
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "sensorclouds/app/cell_devices.hpp"
#include "sensorclouds/app/registry.hpp"
#include "sensorclouds/app/sources.hpp"
#include "sensorclouds/core/sensor_cloud.hpp"
#include "sensorclouds/safety/icp.hpp"
#include "sensorclouds/safety/monitor.hpp"
#include "sensorclouds/sim/arm.hpp"
#include "sensorclouds/sim/cell.hpp"

namespace sc::app {

struct LoadOptions {
  std::optional<int> threads;                // overrides options.threads
  std::optional<std::uint64_t> seed;         // overrides options.seed (the simulated cell's noise)
  std::filesystem::path replay_dir;          // non-empty: every device replays this frame log
  const ModuleRegistry* registry = nullptr;  // null: the built-in modules
  std::filesystem::path world;               // non-empty: overrides safety.world
  bool empty_cell = false;                   // the simulated cell without its person (scan)
  /// The simulated cell's variant (null: the default cell): the person's walk, injected sensor
  /// and joint faults (the validation kit's scenarios). empty_cell still takes the person away.
  std::shared_ptr<const CellScenario> scenario;
  /// Replaces a device's source once the device is made (its fields, geometry and mount stay):
  /// given the device and the source the file gives it, returns the one to use. A node that
  /// takes the simulated cell's frames from topics instead of rendering them uses this.
  std::function<std::unique_ptr<Source>(Device&, std::unique_ptr<Source>)> replace_source;
  /// Wraps the robot connection the monitor uses (after a scenario's faults): a node that also
  /// publishes every command it sends uses this. The application owns the wrapper.
  std::function<std::unique_ptr<robot::RobotConnection>(robot::RobotConnection&)> wrap_robot;
};

/// `pose: icp`: how the scan registers a device's frames (icp: {fitness, max_distance,
/// initial_distance, iterations, voxel}).
struct IcpRegistration {
  safety::IcpParams params;    // fitness: max_fitness_m2; max_distance: max_correspondence_m
  double voxel_m = 0.05;  // each frame thinned to one point per voxel first
};

/// A device of the application and where its frames come from.
struct AppDevice {
  Device* device = nullptr;  // owned by the application or its simulated cell
  std::unique_ptr<Source> source;
  std::string mount;  // how it is mounted, for describe()
  bool simulated = false;
  /// `pose: icp`: the mount is only the first guess; the scan registers each frame against the
  /// world built so far and merges only those that register (a fixed device only).
  std::optional<IcpRegistration> icp;
};

/// A periodic export of the model (or of an export processor's buffer) to PCD or PLY.
struct ExportOutput {
  enum class Format { pcd, ply };
  std::string path;  // "{cycle}" becomes the cycle number, zero-padded to 8 digits
  Format format = Format::pcd;
  double every_s = 1.0;
  std::vector<std::string> fields;  // written beside the voxel centres (x, y, z)
  std::string select;               // a u8 field: only voxels where it is non-zero
  std::string from;                 // an export processor's name: its buffer, not the model
};

struct Outputs {
  std::filesystem::path events;  // one JSON line per cycle; empty for none
  std::vector<ExportOutput> exports;
};

class Application {
 public:
  /// Reads, checks and builds; throws ConfigError.
  static std::unique_ptr<Application> load_file(const std::filesystem::path& file,
                                                const LoadOptions& options = {});
  /// The same from text; `file` names it in messages, input paths are relative to `base_dir`.
  static std::unique_ptr<Application> load_text(std::string text, std::string file,
                                                std::filesystem::path base_dir,
                                                const LoadOptions& options = {});
  ~Application();
  Application(const Application&) = delete;
  Application& operator=(const Application&) = delete;

  const std::string& file() const { return file_; }
  const std::string& text() const { return text_; }  // the file's text (a recording keeps it)
  SensorCloud& cloud() { return *cloud_; }
  const SensorCloud& cloud() const { return *cloud_; }
  Pipeline& pipeline() { return cloud_->pipeline(); }
  const Pipeline& pipeline() const { return cloud_->pipeline(); }
  std::span<AppDevice> devices() { return devices_; }
  std::span<const AppDevice> devices() const { return devices_; }
  std::span<const NamedExport> exports() const { return exports_; }
  const Outputs& outputs() const { return outputs_; }
  /// Cycles per second the file asks for (options.rate, default 30).
  double rate_hz() const { return rate_hz_; }
  /// The earliest time a device's source has a frame due, nullopt once none has frames left.
  /// Before a run, where its data starts: 0 for the simulated cell, a recording's first stamp.
  std::optional<double> next_frame_time() const;
  /// The simulated cell, when a device uses it.
  CellDevices* cell_devices() { return cell_devices_.get(); }
  const sim::RobotCell* robot_cell() const { return robot_cell_.get(); }
  /// The safety monitor, when the file has a safety: section.
  safety::Monitor* monitor() { return monitor_.get(); }
  const safety::Monitor* monitor() const { return monitor_.get(); }
  /// The index in devices() of each of the monitor's sensors.
  std::span<const std::size_t> monitor_devices() const { return monitor_devices_; }
  /// Room for the monitor's per-sensor frames each cycle (no allocation in the cycle).
  std::span<safety::SensorFrame> monitor_frames() { return monitor_frames_; }

  /// The application: devices with their sources, mounts and inserters, then the built
  /// pipeline (Pipeline::describe()) and the outputs.
  std::string describe() const;

 private:
  Application() = default;
  struct Loader;

  std::string file_, text_;
  double rate_hz_ = 30.0;
  std::unique_ptr<sim::RobotCell> robot_cell_;
  std::unique_ptr<CellDevices> cell_devices_;
  std::vector<std::unique_ptr<Device>> owned_devices_;
  std::vector<AppDevice> devices_;
  std::vector<NamedExport> exports_;
  Outputs outputs_;
  std::unique_ptr<robot::RobotModel> robot_model_;  // a URDF the file names
  std::unique_ptr<robot::RobotConnection> faulty_joints_;  // a scenario's NaN joints
  std::unique_ptr<robot::RobotConnection> wrapped_robot_;  // LoadOptions::wrap_robot's
  std::unique_ptr<safety::Monitor> monitor_;
  std::vector<std::size_t> monitor_devices_;
  std::vector<safety::SensorFrame> monitor_frames_;
  std::unique_ptr<SensorCloud> cloud_;  // last: destroyed before the devices it points to
};

/// The geometry a frame log's devices.yaml records per device.
std::map<std::string, SourceGeometry> read_log_devices(const std::filesystem::path& dir);
/// Writes devices.yaml for a recording: every device's kind, fields, intrinsics, laser geometry
/// and fixed pose, numbers written so they read back exactly.
std::string log_devices_yaml(const Application& app);

}  // namespace sc::app
