// Critical regions: boxes, cylinders and capsules, fixed in the world or attached to a robot
// link, of a warning kind (the robot slows) or a protective kind (it stops), optionally grown by
// the ISO/TS 15066 protective separation distance at the robot's current speed.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>

#include "sensorclouds/safety/ssm.hpp"

namespace sc::safety {

enum class RegionKind : std::uint8_t { warning, protective };
std::string_view name_of(RegionKind k);

/// Axis-aligned in the region's frame.
struct Box {
  Eigen::Vector3d min_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d max_m = Eigen::Vector3d::Zero();
};
/// Axis along the region frame's z, from z_min_m to z_max_m, about (x, y) = centre.
struct Cylinder {
  Eigen::Vector2d centre_m = Eigen::Vector2d::Zero();
  double radius_m = 0.0;
  double z_min_m = 0.0, z_max_m = 0.0;
};
/// The points within radius_m of the segment a-b (region frame).
struct Capsule {
  Eigen::Vector3d a_m = Eigen::Vector3d::Zero();
  Eigen::Vector3d b_m = Eigen::Vector3d::Zero();
  double radius_m = 0.0;
};
using RegionShape = std::variant<Box, Cylinder, Capsule>;

/// How many ROI points make a violation, and how close together.
struct Density {
  std::uint32_t min_points = 70;  // the thesis' 70 points
  double cluster_m = 0.1;         // in a cubic decimetre
};

struct RegionSpec {
  std::string name;
  RegionKind kind = RegionKind::protective;
  RegionShape shape = Box{};
  std::string link;  // empty: fixed in the world; else the robot link it moves with
  Eigen::Isometry3d T_parent_region = Eigen::Isometry3d::Identity();  // world or link frame
  std::optional<SsmParams> ssm;  // grows the shape by S_p at the robot's speed
  Density density;
  /// The smallest object to detect (0.07 a leg, 0.2 a body): each sensor's own threshold is then
  /// the points it puts on such an object at the region's far side (detection capability), not
  /// density.min_points; the fused model keeps the density, and so does a sensor that has
  /// neither a camera's geometry nor a laser's (a point cloud device).
  std::optional<double> detect_m;
  int k = 1, n = 1;  // violated in k of the last n frames
};

/// Throws std::invalid_argument naming the region and what is wrong (empty box, radius <= 0,
/// k outside [1, n], n outside [1, 64], min_points 0, cluster_m <= 0, non-finite numbers).
void validate(const RegionSpec& spec);

/// A region placed for one cycle: its pose and its growth.
class PlacedRegion {
 public:
  PlacedRegion() = default;
  PlacedRegion(const RegionShape& shape, const Eigen::Isometry3d& T_world_region, double grow_m)
      : shape_(&shape), T_region_world_(T_world_region.inverse()), grow_m_(grow_m) {}

  bool contains(const Eigen::Vector3d& p_world) const;
  double grow_m() const { return grow_m_; }
  /// A world-frame box that holds the whole region.
  Box bounds() const;
  /// The shape before growing (null before placing) and where it stands.
  const RegionShape* shape() const { return shape_; }
  Eigen::Isometry3d T_world_region() const { return T_region_world_.inverse(); }

 private:
  const RegionShape* shape_ = nullptr;
  Eigen::Isometry3d T_region_world_ = Eigen::Isometry3d::Identity();
  double grow_m_ = 0.0;
};

}  // namespace sc::safety
