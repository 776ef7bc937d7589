// A Device: a named source of frames with its pose in the world and the inserters that carry its
// frames into the model.
#pragma once

#include <Eigen/Geometry>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "sensorclouds/core/frame.hpp"
#include "sensorclouds/core/inserter_node.hpp"
#include "sensorclouds/core/ray_inserter_node.hpp"

namespace sc {

class Device {
 public:
  Device(std::string name, std::vector<FieldDecl> fields,
         const Eigen::Isometry3d& T_world_sensor = Eigen::Isometry3d::Identity());

  const std::string& name() const { return name_; }
  std::span<const FieldDecl> fields() const { return fields_; }

  const Eigen::Isometry3d& T_world_sensor() const { return T_world_sensor_; }
  void set_pose(const Eigen::Isometry3d& T_world_sensor) { T_world_sensor_ = T_world_sensor; }

  /// Trust in this device's readings, for trust-weighted aggregators (default 1).
  float weight() const { return weight_; }
  Device& set_weight(float weight) {
    weight_ = weight;
    return *this;
  }

  template <class I>
  requires PointInserterModule<I> || RayInserterModule<I> Device& register_inserter(
      const I& inserter = {}) {
    if constexpr (RayInserterModule<I>) {
      inserters_.push_back(std::make_shared<RayInserterNode<I>>(inserter));
    } else {
      inserters_.push_back(std::make_shared<PointInserterNode<I>>(inserter));
    }
    return *this;
  }
  std::span<const std::shared_ptr<const InserterNode>> inserters() const { return inserters_; }

  /// Offers a frame; it replaces one not yet consumed. Its data must stay valid until the cycle
  /// that takes it has finished.
  void submit(const PointFrame& frame) { pending_ = frame; }
  /// The newest frame not taken before, once.
  std::optional<PointFrame> take() {
    std::optional<PointFrame> f = pending_;
    pending_.reset();
    return f;
  }

 private:
  std::string name_;
  std::vector<FieldDecl> fields_;
  Eigen::Isometry3d T_world_sensor_;
  float weight_ = 1.0f;
  std::vector<std::shared_ptr<const InserterNode>> inserters_;
  std::optional<PointFrame> pending_;
};

/// The fields of a plain xyz float cloud.
inline std::vector<FieldDecl> xyz_fields() {
  return {{"x", FieldType::f32}, {"y", FieldType::f32}, {"z", FieldType::f32}};
}

}  // namespace sc
