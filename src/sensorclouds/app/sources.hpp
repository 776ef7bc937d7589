// Where a device's frames come from: the simulated cell, a recorded frame log, a sequence of
// point cloud files (PCD, PLY) or of depth images. A source fills the device's frame_to_fill()
// and publish()es it, so it can run on its own producer thread.
//
// Every source has a timeline: frame j is due at a time (seconds since the run's start) that
// next_time() tells. A stepped run publishes what is due at each cycle's time; a real-time
// producer sleeps until each frame is due and skips frames it is too late for.
#pragma once

#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sensorclouds/app/cell_devices.hpp"
#include "sensorclouds/core/device.hpp"
#include "sensorclouds/io/frame_log.hpp"

namespace sc::app {

class Source {
 public:
  virtual ~Source() = default;
  /// One line for describe(), e.g. "sim rgbd at 30 Hz".
  virtual std::string describe() const = 0;
  /// When the next frame is due, or nullopt once the source has no more frames.
  virtual std::optional<double> next_time() const = 0;
  /// Frames per second, where the source has a fixed rate (the monitor's staleness rule).
  virtual std::optional<double> rate_hz() const { return std::nullopt; }
  /// Fills and publishes the next frame, then advances.
  virtual void publish_next(Device& device) = 0;
  /// Real-time producers: how long before its timestamp the next frame is prepared (0: it is
  /// prepared and published at its timestamp).
  virtual double lead_s() const { return 0.0; }
  /// A live source (a topic) publishes frames as they arrive, from a thread of its own, with
  /// stamps on the wall clock's time line: it has no timeline, and a stepped run gets nothing
  /// from it.
  virtual bool live() const { return false; }
  /// Whether the source spends CPU time making its frames (a simulator does, a hardware driver
  /// mostly waits): its thread then runs at a lower priority than the cycle.
  virtual bool computes_frames() const { return false; }
  /// Real-time producers: prepare_next() fills the next frame, publish_prepared() hands it
  /// over at its timestamp and advances. By default both happen in publish_prepared().
  virtual void prepare_next(Device& /*device*/) {}
  virtual void publish_prepared(Device& device) { publish_next(device); }
  /// Stepped runs: publishes every frame due at or before t (the newest replaces the others).
  virtual void publish_due(Device& device, double t);
  /// Real-time producers that fell behind: frames due before t are skipped.
  virtual void skip_to(double t) = 0;
};

/// Frames at j / rate: the index of the newest frame due at t is floor(t * rate + 1e-9), as
/// CellDevices::publish_due counts.
std::uint64_t frames_due(double t, double rate_hz);

/// One of the simulated cell's sensors; the device is CellDevices' own. In real time it renders
/// each frame half a period ahead and publishes it at its timestamp, as a hardware sensor
/// delivers a frame it made without the host's CPU: the simulation's own rendering then stays
/// out of the cycles that take the frames before it.
class SimSource final : public Source {
 public:
  SimSource(CellDevices& cell, Device& device);
  std::string describe() const override;
  std::optional<double> rate_hz() const override { return rate_hz_; }
  std::optional<double> next_time() const override;
  void publish_next(Device& device) override;
  double lead_s() const override { return 0.5 / rate_hz_; }
  bool computes_frames() const override { return true; }
  void prepare_next(Device& device) override;
  void publish_prepared(Device& device) override;
  void publish_due(Device& device, double t) override;
  void skip_to(double t) override;

 private:
  CellDevices& cell_;
  double rate_hz_;
  std::uint64_t next_ = 0;
  bool prepared_ = false;  // frame next_ is rendered, not yet published
  bool publish_prepared_ = true;  // and is to be (an injected fault may hold it back)
};

/// A moving device's pose for each frame a recording took (DIR/poses.csv, written by the
/// recorder), so that a replay places every frame where the run placed it.
struct RecordedPoses {
  std::vector<double> stamps_s;  // strictly increasing
  std::vector<Eigen::Isometry3d> poses;
  /// The pose logged at `stamp_s`, else the last one before it (the first before them all).
  Eigen::Isometry3d at(double stamp_s) const;
};

/// poses.csv's header: the device, the frame, then T_world_sensor's top three rows.
inline constexpr std::string_view kPosesHeader =
    "device,sequence,stamp_s,r00,r01,r02,tx,r10,r11,r12,ty,r20,r21,r22,tz";
/// Reads DIR/poses.csv, by device; empty when the recording has none (no moving device, or a
/// recording made before poses were logged). Throws io::FileError naming the file and line.
std::map<std::string, RecordedPoses> read_recorded_poses(const std::filesystem::path& dir);

/// What a file sequence or a log says about its device.
struct SourceGeometry {
  FrameKind kind = FrameKind::points;
  std::vector<FieldDecl> fields;
  std::optional<PinholeIntrinsics> intrinsics;
  std::optional<LaserGeometry> laser;
  std::optional<Eigen::Isometry3d> T_world_sensor;
  /// A log's moving device: the pose of every frame it took (replaces any mount).
  std::shared_ptr<const RecordedPoses> poses;
};

/// Point clouds from PCD or PLY files: frame j is file j % n at j / rate (once through unless
/// looping), or, with stamps (one per file, strictly increasing: a recording), file j at
/// stamps_s[j], once through. Every file is read and checked at construction; their fields
/// (those a model field can hold: F4, F8, I4, U1, U2, U4, and F4 with COUNT 3 as vec3f) must
/// agree. The clouds stay in memory up to kKeptBytes in all; the files after are read again as
/// they are published (a long recording).
class CloudFilesSource final : public Source {
 public:
  enum class Format { pcd, ply };
  static constexpr std::size_t kKeptBytes = std::size_t{512} << 20;
  CloudFilesSource(Format format, std::vector<std::filesystem::path> files, double rate_hz,
                   bool loop);
  CloudFilesSource(Format format, std::vector<std::filesystem::path> files,
                   std::vector<double> stamps_s);
  const SourceGeometry& geometry() const { return geometry_; }
  std::string describe() const override;
  /// The rate given, or with stamps 1 / their median interval (none for a single frame).
  std::optional<double> rate_hz() const override;
  std::optional<double> next_time() const override;
  void publish_next(Device& device) override;
  void skip_to(double t) override;

  /// Each file's VIEWPOINT (PCL's sensor origin and orientation) as T_world_sensor, in file
  /// order; throws io::FileError naming the first file whose header states none (a PLY file
  /// never does).
  std::vector<Eigen::Isometry3d> viewpoints() const;
  /// A device's pose from its frames' VIEWPOINTs: at a frame's stamp, the VIEWPOINT of the file
  /// that frame came from (the newest frame at or before the stamp; the first before them all).
  /// Throws as viewpoints().
  PoseSource viewpoint_poses() const;

 private:
  struct Cloud {
    std::uint32_t width = 0, height = 0;
    std::vector<std::vector<std::byte>> columns;  // parallel to geometry_.fields; empty: not kept
    std::optional<Eigen::Isometry3d> viewpoint;   // the header's, where it states one
  };
  Cloud read_cloud(std::size_t file);  // checks its fields against the first file's
  void read_all();
  double time_of(std::uint64_t frame) const;
  std::size_t file_of(std::uint64_t frame) const { return frame % clouds_.size(); }

  Format format_;
  std::vector<std::filesystem::path> files_;
  std::vector<Cloud> clouds_;
  SourceGeometry geometry_;
  double rate_hz_ = 0.0;
  std::vector<double> stamps_s_;  // empty: frames at j / rate
  bool loop_ = false;
  std::uint64_t next_ = 0;
};

/// A depth-image sequence folder (io::list_sequence_frames): depth in metres (0 -> NaN) and,
/// where every frame has one, the colour image as rgb in [0, 1]. Intrinsics from the first
/// frame's XML file unless given. Images are read as they are published.
class DepthSequenceSource final : public Source {
 public:
  DepthSequenceSource(const std::filesystem::path& dir, double rate_hz, bool loop,
                      std::optional<PinholeIntrinsics> intrinsics);
  const SourceGeometry& geometry() const { return geometry_; }
  std::string describe() const override;
  std::optional<double> rate_hz() const override { return rate_hz_; }
  std::optional<double> next_time() const override;
  void publish_next(Device& device) override;
  void skip_to(double t) override;

 private:
  std::filesystem::path dir_;
  std::vector<std::filesystem::path> depth_, rgb_;
  double depth_scale_m_ = 0.001;
  SourceGeometry geometry_;
  double rate_hz_;
  bool loop_;
  std::uint64_t next_ = 0;
};

/// The frames a log recorded for one device, each due at its stamp less the log's first stamp.
/// The log's devices.yaml gives the device's geometry (written by the recorder).
class ReplaySource final : public Source {
 public:
  ReplaySource(std::shared_ptr<const io::FrameLogReader> log, std::string device,
               SourceGeometry geometry);
  const SourceGeometry& geometry() const { return geometry_; }
  std::string describe() const override;
  /// 1 / the median interval between the device's logged frames (none for a single frame).
  std::optional<double> rate_hz() const override { return rate_hz_; }
  std::optional<double> next_time() const override;
  void publish_next(Device& device) override;
  void skip_to(double t) override;
  /// Publishes the frame with this sequence number (cycle-exact replay).
  void publish_sequence(Device& device, std::uint64_t sequence);
  std::size_t frame_count() const { return entries_.size(); }

 private:
  void publish_entry(Device& device, std::size_t log_index);

  std::shared_ptr<const io::FrameLogReader> log_;
  std::string device_;
  SourceGeometry geometry_;
  std::vector<std::size_t> entries_;  // log indices of this device's frames, in log order
  std::map<std::uint64_t, std::size_t> by_sequence_;
  double t0_ = 0.0;
  std::optional<double> rate_hz_;
  std::size_t next_ = 0;
};

/// Copies a logged frame into a device's next frame (reshaping it) and publishes it.
void publish_logged(const io::LoggedFrame& frame, Device& device);

}  // namespace sc::app
