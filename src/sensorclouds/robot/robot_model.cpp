#include "sensorclouds/robot/robot_model.hpp"

#include <console_bridge/console.h>
#include <urdf_parser/urdf_parser.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <kdl/chain.hpp>
#include <kdl/frames.hpp>
#include <kdl/joint.hpp>
#include <kdl/segment.hpp>
#include <limits>
#include <mutex>
#include <sstream>

namespace sc::robot {

struct RobotModel::Chain {
  KDL::Chain chain;
};

namespace {

// urdfdom reports why a file does not parse only through console_bridge's process-wide output
// handler; while one parse runs, its messages are collected instead of printed.
class CapturedUrdfLog : public console_bridge::OutputHandler {
 public:
  CapturedUrdfLog() {
    lock_ = std::unique_lock(mutex());
    console_bridge::useOutputHandler(this);
  }
  ~CapturedUrdfLog() override { console_bridge::restorePreviousOutputHandler(); }
  CapturedUrdfLog(const CapturedUrdfLog&) = delete;
  CapturedUrdfLog& operator=(const CapturedUrdfLog&) = delete;

  void log(const std::string& text, console_bridge::LogLevel level, const char* /*file*/,
           int /*line*/) override {
    if (level >= console_bridge::CONSOLE_BRIDGE_LOG_WARN && first_error_.empty())
      first_error_ = text;
  }
  const std::string& first_error() const { return first_error_; }

 private:
  static std::mutex& mutex() {
    static std::mutex m;
    return m;
  }
  std::unique_lock<std::mutex> lock_;
  std::string first_error_;
};

KDL::Vector to_kdl(const urdf::Vector3& v) {
  return {v.x, v.y, v.z};
}

KDL::Frame to_kdl(const urdf::Pose& p) {
  return {KDL::Rotation::Quaternion(p.rotation.x, p.rotation.y, p.rotation.z, p.rotation.w),
          to_kdl(p.position)};
}

Eigen::Isometry3d to_eigen(const KDL::Frame& f) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = f.M(r, c);
    T.translation()(r) = f.p(r);
  }
  return T;
}

// The segment a URDF joint makes: its joint turns about the axis (in the parent's frame)
// through the joint's origin, and the origin is the tip frame.
KDL::Segment to_segment(const urdf::Joint& j, const std::string& source) {
  const KDL::Frame origin = to_kdl(j.parent_to_joint_origin_transform);
  const KDL::Vector axis = origin.M * to_kdl(j.axis);
  switch (j.type) {
    case urdf::Joint::REVOLUTE:
    case urdf::Joint::CONTINUOUS:
      return KDL::Segment(j.child_link_name,
                          KDL::Joint(j.name, origin.p, axis, KDL::Joint::RotAxis), origin);
    case urdf::Joint::PRISMATIC:
      return KDL::Segment(j.child_link_name,
                          KDL::Joint(j.name, origin.p, axis, KDL::Joint::TransAxis), origin);
    case urdf::Joint::FIXED:
      return KDL::Segment(j.child_link_name, KDL::Joint(j.name, KDL::Joint::Fixed), origin);
    default:
      throw RobotModelError(source, "joint '" + j.name +
                                        "' is floating or planar; a chain takes revolute, "
                                        "continuous, prismatic and fixed joints");
  }
}

bool movable(const urdf::Joint& j) {
  return j.type == urdf::Joint::REVOLUTE || j.type == urdf::Joint::CONTINUOUS ||
         j.type == urdf::Joint::PRISMATIC;
}

// Links from the root down to `tip`, root first.
std::vector<urdf::LinkConstSharedPtr> path_to(const urdf::LinkConstSharedPtr& tip) {
  std::vector<urdf::LinkConstSharedPtr> path;
  for (urdf::LinkConstSharedPtr l = tip; l; l = l->getParent()) path.push_back(l);
  std::reverse(path.begin(), path.end());
  return path;
}

std::size_t movable_above(const std::vector<urdf::LinkConstSharedPtr>& path) {
  std::size_t n = 0;
  for (const auto& l : path) n += l->parent_joint && movable(*l->parent_joint);
  return n;
}

urdf::LinkConstSharedPtr choose_tip(const urdf::ModelInterface& model, std::string_view tip,
                                    const std::string& source) {
  if (!tip.empty()) {
    urdf::LinkConstSharedPtr l = model.getLink(std::string(tip));
    if (!l) throw RobotModelError(source, "no link named '" + std::string(tip) + "'");
    return l;
  }
  // links_ is a std::map: by name.
  urdf::LinkConstSharedPtr best;
  std::size_t best_joints = 0;
  for (const auto& [name, link] : model.links_) {
    if (!link->child_links.empty()) continue;
    const std::size_t n = movable_above(path_to(link));
    if (!best || n > best_joints) {
      best = link;
      best_joints = n;
    }
  }
  return best;
}

}  // namespace

RobotModel::RobotModel() : chain_(std::make_unique<Chain>()) {}
RobotModel::RobotModel(RobotModel&&) noexcept = default;
RobotModel& RobotModel::operator=(RobotModel&&) noexcept = default;
RobotModel::~RobotModel() = default;

RobotModel RobotModel::from_urdf_file(const std::filesystem::path& file, std::string_view tip) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw RobotModelError(file.string(), "cannot open the file");
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw RobotModelError(file.string(), "cannot read the file");
  return from_urdf_text(text.str(), file.string(), tip);
}

RobotModel RobotModel::from_urdf_text(std::string_view text, const std::string& source,
                                      std::string_view tip) {
  urdf::ModelInterfaceSharedPtr model;
  {
    CapturedUrdfLog log;
    try {
      model = urdf::parseURDF(std::string(text));
    } catch (const std::exception& e) {
      throw RobotModelError(source, std::string("not a valid URDF: ") + e.what());
    }
    if (!model) {
      throw RobotModelError(source, log.first_error().empty()
                                        ? std::string("not a valid URDF")
                                        : "not a valid URDF: " + log.first_error());
    }
  }
  const urdf::LinkConstSharedPtr tip_link = choose_tip(*model, tip, source);
  if (!tip_link) throw RobotModelError(source, "the robot has no links");

  RobotModel m;
  m.name_ = model->getName();
  const std::vector<urdf::LinkConstSharedPtr> path = path_to(tip_link);
  for (const auto& link : path) {
    m.link_names_.push_back(link->name);
    if (!link->parent_joint) continue;  // the root
    const urdf::Joint& j = *link->parent_joint;
    m.chain_->chain.addSegment(to_segment(j, source));
    if (!movable(j)) continue;
    if (!(std::isfinite(j.axis.x) && std::isfinite(j.axis.y) && std::isfinite(j.axis.z)) ||
        j.axis.x * j.axis.x + j.axis.y * j.axis.y + j.axis.z * j.axis.z < 1e-12) {
      throw RobotModelError(source, "joint '" + j.name + "' has no usable axis");
    }
    m.joint_names_.push_back(j.name);
    JointLimits lim;
    if (j.type == urdf::Joint::CONTINUOUS || !j.limits) {
      lim.lower_rad = -std::numeric_limits<double>::infinity();
      lim.upper_rad = std::numeric_limits<double>::infinity();
    } else {
      lim.lower_rad = j.limits->lower;
      lim.upper_rad = j.limits->upper;
    }
    if (j.limits) lim.velocity_radps = j.limits->velocity;
    m.limits_.push_back(lim);
  }
  return m;
}

std::optional<std::size_t> RobotModel::link_index(std::string_view link) const {
  for (std::size_t i = 0; i < link_names_.size(); ++i) {
    if (link_names_[i] == link) return i;
  }
  return std::nullopt;
}

// T_root_link for links 0 .. last, each handed to `each(link, T)`.
template <class Each>
void RobotModel::walk(std::span<const double> q, std::size_t last, Each&& each) const {
  KDL::Frame T = KDL::Frame::Identity();
  each(0, T);
  std::size_t j = 0;
  for (std::size_t s = 0; s < last; ++s) {
    const KDL::Segment& seg = chain_->chain.getSegment(static_cast<unsigned>(s));
    const double qs = seg.getJoint().getType() == KDL::Joint::Fixed ? 0.0 : q[j++];
    T = T * seg.pose(qs);
    each(s + 1, T);
  }
}

void RobotModel::link_poses(std::span<const double> q, std::span<Eigen::Isometry3d> out) const {
  if (q.size() != joint_count() || out.size() != link_count()) {
    throw std::invalid_argument("RobotModel::link_poses: joint or link count does not match");
  }
  walk(q, link_count() - 1, [&](std::size_t i, const KDL::Frame& T) { out[i] = to_eigen(T); });
}

std::vector<Eigen::Isometry3d> RobotModel::link_poses(std::span<const double> q) const {
  std::vector<Eigen::Isometry3d> out(link_count());
  link_poses(q, out);
  return out;
}

Eigen::Isometry3d RobotModel::link_pose(std::span<const double> q, std::size_t link) const {
  if (q.size() != joint_count() || link >= link_count()) {
    throw std::invalid_argument("RobotModel::link_pose: joint count or link does not match");
  }
  Eigen::Isometry3d out;
  walk(q, link, [&](std::size_t i, const KDL::Frame& T) {
    if (i == link) out = to_eigen(T);
  });
  return out;
}

RobotModel embedded_ur5() {
  return RobotModel::from_urdf_text(embedded_ur5_urdf(), "ur5.urdf (built in)");
}

}  // namespace sc::robot
