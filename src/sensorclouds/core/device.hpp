// A Device: a named source of frames, its geometry (intrinsics, mount) and the inserters that
// carry its frames into the model.
//
// Frames reach the pipeline through a latest-value buffer: a producer thread (a driver, the
// simulator, a replay) fills frame_to_fill() and publish()es it without ever waiting; each
// cycle takes the newest frame published since the last cycle, or none.
#pragma once

#include <Eigen/Geometry>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "sensorclouds/core/frame.hpp"
#include "sensorclouds/core/frame_buffer.hpp"
#include "sensorclouds/core/inserter_node.hpp"
#include "sensorclouds/core/intrinsics.hpp"
#include "sensorclouds/core/projection_node.hpp"
#include "sensorclouds/core/ray_inserter_node.hpp"

namespace sc {

/// What a device's frames hold.
enum class FrameKind {
  points,       // xyz (+ any fields), organized or not
  depth_image,  // "depth" in metres (f32, NaN invalid), width x height, pinhole intrinsics
  laser_scan,   // "range" in metres (f32, NaN no return), one row, laser geometry
  image,        // any per-pixel fields (e.g. "temperature" in degC), pinhole intrinsics
};
std::string_view name_of(FrameKind kind);

/// Where a device sits: its pose at a frame's timestamp.
using PoseSource = std::function<Eigen::Isometry3d(double stamp_s)>;

class Device {
 public:
  Device(std::string name, std::vector<FieldDecl> fields,
         const Eigen::Isometry3d& T_world_sensor = Eigen::Isometry3d::Identity());

  const std::string& name() const { return name_; }
  std::span<const FieldDecl> fields() const { return fields_; }

  FrameKind kind() const { return kind_; }
  Device& set_kind(FrameKind kind) {
    kind_ = kind;
    return *this;
  }
  const std::optional<PinholeIntrinsics>& intrinsics() const { return intrinsics_; }
  Device& set_intrinsics(const PinholeIntrinsics& k) {
    intrinsics_ = k;
    return *this;
  }
  const std::optional<LaserGeometry>& laser() const { return laser_; }
  Device& set_laser(const LaserGeometry& g) {
    laser_ = g;
    return *this;
  }

  /// Fixed mount: the sensor's pose in the world.
  const Eigen::Isometry3d& T_world_sensor() const { return T_world_sensor_; }
  void set_pose(const Eigen::Isometry3d& T_world_sensor) {
    T_world_sensor_ = T_world_sensor;
    pose_source_ = nullptr;
  }
  /// Moving mount (a robot link): the pose comes from `source` at each frame's timestamp.
  /// The source is called on the pipeline's thread and must not allocate.
  void set_pose_source(PoseSource source) { pose_source_ = std::move(source); }
  bool moving() const { return static_cast<bool>(pose_source_); }
  Eigen::Isometry3d pose_at(double stamp_s) const {
    return pose_source_ ? pose_source_(stamp_s) : T_world_sensor_;
  }

  /// Trust in this device's readings, for trust-weighted aggregators (default 1).
  float weight() const { return weight_; }
  Device& set_weight(float weight) {
    weight_ = weight;
    return *this;
  }

  template <class I>
  requires PointInserterModule<I> || RayInserterModule<I> || ProjectionInserterModule<I> Device&
  register_inserter(const I& inserter = {}) {
    if constexpr (ProjectionInserterModule<I>) {
      projections_.push_back(std::make_shared<ProjectionNodeImpl<I>>(inserter));
    } else if constexpr (RayInserterModule<I>) {
      inserters_.push_back(std::make_shared<RayInserterNode<I>>(inserter));
    } else {
      inserters_.push_back(std::make_shared<PointInserterNode<I>>(inserter));
    }
    return *this;
  }
  /// Point-driven (and ray) inserters: run over each frame's points.
  std::span<const std::shared_ptr<const InserterNode>> inserters() const { return inserters_; }
  /// Voxel-driven inserters: visit the model's voxels and sample this device's image. They run
  /// after the fields they read are final, in the pipeline's processor order.
  std::span<const std::shared_ptr<ProjectionNode>> projections() const { return projections_; }

  // --- the producer's side (one thread) ----------------------------------------------------
  /// The frame to fill next; publish() hands it over.
  OwnedFrame& frame_to_fill() { return buffer_.back(); }
  void publish() { buffer_.publish(); }
  /// Sizes the frame buffers for frames of up to `max_points` points of the declared fields, so
  /// that handing frames over allocates nothing afterwards.
  void reserve_frames(std::size_t max_points) { buffer_.reserve(fields_, max_points); }
  /// Copies a frame in and publishes it (allocating only while the buffers grow).
  void submit(const PointFrame& frame) {
    buffer_.back().assign(frame);
    buffer_.publish();
  }

  // --- the pipeline's side ----------------------------------------------------------------
  /// The newest frame published since the last take, once; it stays valid until the next take
  /// that returns a frame.
  std::optional<PointFrame> take() {
    const OwnedFrame* f = buffer_.take();
    if (f == nullptr) return std::nullopt;
    return f->view();
  }
  /// Frames taken so far (the pipeline's side): a change means a new frame this cycle, even one
  /// that repeats the last frame's sequence and stamp.
  std::uint64_t frames_taken() const { return buffer_.takes(); }
  /// The last frame taken (for inserters that may reuse a recent image), or nullopt.
  std::optional<PointFrame> current() const {
    const OwnedFrame* f = buffer_.current();
    if (f == nullptr) return std::nullopt;
    return f->view();
  }

 private:
  std::string name_;
  std::vector<FieldDecl> fields_;
  Eigen::Isometry3d T_world_sensor_;
  PoseSource pose_source_;
  FrameKind kind_ = FrameKind::points;
  std::optional<PinholeIntrinsics> intrinsics_;
  std::optional<LaserGeometry> laser_;
  float weight_ = 1.0f;
  std::vector<std::shared_ptr<const InserterNode>> inserters_;
  std::vector<std::shared_ptr<ProjectionNode>> projections_;
  LatestFrame buffer_;
};

/// The fields of a plain xyz float cloud.
inline std::vector<FieldDecl> xyz_fields() {
  return {{"x", FieldType::f32}, {"y", FieldType::f32}, {"z", FieldType::f32}};
}

}  // namespace sc
