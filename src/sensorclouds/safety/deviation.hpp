// Deviation, the thesis' region of interest: the voxels that hold points this cycle, lie
// farther than the tolerance from the static world, and are not the robot itself (its links as
// capsules, plus a margin, at the frame's time). A core processor over the active voxels.
//
// Without a static world every voxel with points is a deviation: doubt counts as a person.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>

#include "sensorclouds/core/module.hpp"
#include "sensorclouds/safety/segment_distance.hpp"
#include "sensorclouds/safety/static_world.hpp"

namespace sc::safety {

/// The robot's body for one cycle, in the world frame; filled before the cycle, read by it.
/// The box around every capsule (grown by its radius and the margin) turns most voxels away
/// before any capsule is measured.
class RobotBody {
 public:
  static constexpr std::size_t kMaxCapsules = 64;
  struct Link {
    Eigen::Vector3f a = Eigen::Vector3f::Zero(), b = Eigen::Vector3f::Zero();
    float radius_m = 0.0f;
  };

  /// Empties the body; capsules added later are grown by margin_m.
  void clear(float margin_m) {
    count_ = 0;
    margin_m_ = margin_m;
    lo_.setConstant(std::numeric_limits<float>::infinity());
    hi_.setConstant(-std::numeric_limits<float>::infinity());
  }
  /// Adds the capsule a-b of that radius; false (and nothing added) when the body is full.
  bool add(const Eigen::Vector3f& a, const Eigen::Vector3f& b, float radius_m) {
    if (count_ == kMaxCapsules) return false;
    links_[count_++] = {a, b, radius_m};
    const Eigen::Vector3f grow = Eigen::Vector3f::Constant(radius_m + margin_m_);
    lo_ = lo_.cwiseMin(a.cwiseMin(b) - grow);
    hi_ = hi_.cwiseMax(a.cwiseMax(b) + grow);
    return true;
  }
  std::size_t size() const { return count_; }
  const Link& link(std::size_t i) const { return links_[i]; }
  float margin_m() const { return margin_m_; }

  bool contains(const Eigen::Vector3f& p) const {
    if ((p.array() < lo_.array()).any() || (p.array() > hi_.array()).any()) return false;
    for (std::size_t i = 0; i < count_; ++i) {
      const float r = links_[i].radius_m + margin_m_;
      if (segment_distance_squared(p, links_[i].a, links_[i].b) <= r * r) return true;
    }
    return false;
  }

 private:
  std::array<Link, kMaxCapsules> links_{};
  std::size_t count_ = 0;
  float margin_m_ = 0.05f;
  Eigen::Vector3f lo_ = Eigen::Vector3f::Constant(std::numeric_limits<float>::infinity());
  Eigen::Vector3f hi_ = Eigen::Vector3f::Constant(-std::numeric_limits<float>::infinity());
};

struct Deviation {
  static constexpr std::string_view name = "deviation";
  using contract = Contract<ModelIn<"points", std::uint32_t>, ModelOut<"roi", std::uint8_t>>;

  std::string points = "points";  // a Count aggregator's output
  std::string roi = "roi";
  std::uint32_t min_points = 1;
  const StaticWorld* world = nullptr;  // null: no world, every voxel with points deviates
  const RobotBody* robot = nullptr;    // null: no robot to leave out

  Bindings bindings() const { return {{"points", points}, {"roi", roi}}; }

  template <class View>
  void operator()(View& v) const {
    const std::uint32_t n = v.template read<"points">();
    bool deviates = n >= min_points;
    if (deviates && world != nullptr) deviates = !world->near(v.index());
    if (deviates && robot != nullptr) deviates = !robot->contains(v.center());
    v.template write<"roi">(static_cast<std::uint8_t>(deviates));
  }
};

}  // namespace sc::safety
