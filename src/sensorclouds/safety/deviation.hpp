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
#include <string>
#include <string_view>

#include "sensorclouds/core/module.hpp"
#include "sensorclouds/safety/segment_distance.hpp"
#include "sensorclouds/safety/static_world.hpp"

namespace sc::safety {

/// The robot's body for one cycle, in the world frame; filled before the cycle, read by it.
struct RobotBody {
  static constexpr std::size_t kMaxCapsules = 64;
  struct Link {
    Eigen::Vector3f a = Eigen::Vector3f::Zero(), b = Eigen::Vector3f::Zero();
    float radius_m = 0.0f;
  };
  std::array<Link, kMaxCapsules> links{};
  std::size_t count = 0;
  float margin_m = 0.05f;

  bool contains(const Eigen::Vector3f& p) const {
    for (std::size_t i = 0; i < count; ++i) {
      const float r = links[i].radius_m + margin_m;
      if (segment_distance_squared(p, links[i].a, links[i].b) <= r * r) return true;
    }
    return false;
  }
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
