// A robot's kinematic chain from its URDF: the links from the root to one tip, the movable
// joints between them with their limits, and forward kinematics.
//
// The URDF is parsed by urdfdom and the chain is an orocos-kdl chain: each URDF joint becomes a
// KDL segment whose joint turns (or slides) about the URDF axis through the joint's origin, with
// the joint's origin as the segment's tip frame, so a child link's pose is
// T_parent_child(q) = origin * Rot(axis, q) as the URDF specification defines it.
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace sc::robot {

/// A URDF that cannot be read, parsed or turned into a chain: what() is "<file>: <problem>".
class RobotModelError : public std::runtime_error {
 public:
  RobotModelError(const std::string& source, const std::string& problem)
      : std::runtime_error(source + ": " + problem), source_(source), problem_(problem) {}
  const std::string& source() const { return source_; }
  const std::string& problem() const { return problem_; }

 private:
  std::string source_, problem_;
};

struct JointLimits {
  double lower_rad = 0.0;  // metres for a prismatic joint
  double upper_rad = 0.0;
  double velocity_radps = 0.0;  // 0: the URDF gives none
};

class RobotModel {
 public:
  /// `tip` names the chain's last link; empty: the leaf with the most movable joints above it
  /// (the first by name among equals). Throws RobotModelError.
  static RobotModel from_urdf_file(const std::filesystem::path& file, std::string_view tip = {});
  /// The same from text; `source` names it in messages.
  static RobotModel from_urdf_text(std::string_view text, const std::string& source,
                                   std::string_view tip = {});

  RobotModel(RobotModel&&) noexcept;
  RobotModel& operator=(RobotModel&&) noexcept;
  ~RobotModel();

  const std::string& name() const { return name_; }
  /// Movable joints along the chain, root to tip: the order of every joint vector q.
  std::size_t joint_count() const { return joint_names_.size(); }
  std::span<const std::string> joint_names() const { return joint_names_; }
  std::span<const JointLimits> limits() const { return limits_; }
  /// The chain's links, root first.
  std::size_t link_count() const { return link_names_.size(); }
  std::span<const std::string> link_names() const { return link_names_; }
  std::optional<std::size_t> link_index(std::string_view link) const;

  /// T_root_link of every link (out.size() == link_count()); q.size() == joint_count().
  /// Allocates nothing: for the real-time cycle.
  void link_poses(std::span<const double> q, std::span<Eigen::Isometry3d> out) const;
  std::vector<Eigen::Isometry3d> link_poses(std::span<const double> q) const;
  /// T_root_link of one link.
  Eigen::Isometry3d link_pose(std::span<const double> q, std::size_t link) const;

 private:
  RobotModel();
  struct Chain;
  template <class Each>
  void walk(std::span<const double> q, std::size_t last, Each&& each) const;

  std::string name_;
  std::vector<std::string> joint_names_;
  std::vector<JointLimits> limits_;
  std::vector<std::string> link_names_;
  std::unique_ptr<Chain> chain_;
};

/// The UR5 URDF the project ships (configs/robots/ur5.urdf), compiled in: `base` is the
/// controller's base frame (DH frame 0), `flange` the tool flange (DH frame 6).
std::string_view embedded_ur5_urdf();
/// RobotModel::from_urdf_text(embedded_ur5_urdf(), "ur5.urdf (built in)").
RobotModel embedded_ur5();

}  // namespace sc::robot
