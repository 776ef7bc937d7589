#include "sensorclouds/core/device.hpp"

#include "sensorclouds/core/binding.hpp"

namespace sc {

std::string_view name_of(FrameKind kind) {
  switch (kind) {
    case FrameKind::points:
      return "points";
    case FrameKind::depth_image:
      return "depth_image";
    case FrameKind::laser_scan:
      return "laser_scan";
    case FrameKind::image:
      return "image";
  }
  return "unknown";
}

Device::Device(std::string name, std::vector<FieldDecl> fields,
               const Eigen::Isometry3d& T_world_sensor)
    : name_(std::move(name)), fields_(std::move(fields)), T_world_sensor_(T_world_sensor) {
  if (name_.empty()) throw BuildError("device: a device needs a name");
  for (std::size_t i = 0; i < fields_.size(); ++i) {
    for (std::size_t j = i + 1; j < fields_.size(); ++j) {
      if (fields_[i].name == fields_[j].name) {
        throw BuildError("device '" + name_ + "': field '" + fields_[i].name + "' declared twice");
      }
    }
  }
}

}  // namespace sc
