#pragma once
// A small bounding-volume hierarchy over axis-aligned boxes, for nearest-hit ray queries.
//
// Built top-down by median split along the longest axis of the centroids; traversed front to back
// so that once a near hit is found the boxes behind it are skipped. For the few dozen shapes of a
// robot cell a rebuild takes microseconds, so moving shapes simply rebuild.

#include <array>
#include <cstdint>
#include <vector>

#include "sensorclouds/sim/aabb.hpp"
#include "sensorclouds/sim/ray.hpp"

namespace sc::sim {

class Bvh {
 public:
  // items[i] is the id reported to the leaf callback for boxes[i].
  void build(const std::vector<Aabb>& boxes, const std::vector<std::int32_t>& items);
  bool empty() const { return nodes_.empty(); }

  // Calls test(item) for every item whose box the ray enters before `t_max`; test returns the new
  // nearest hit distance (or t_max unchanged) so that later boxes are pruned against it.
  template <class TestItem>
  void traverse(const Ray& ray, double t_max, TestItem&& test) const;

 private:
  struct Node {
    Aabb box;
    std::int32_t first = 0;  // leaf: first index into items_; inner: index of the right child
    std::int32_t count = 0;  // leaf: number of items; inner: 0 (the left child is the next node)
  };
  static constexpr int kMaxDepth = 64;

  std::int32_t build_node(const std::vector<Aabb>& boxes, std::int32_t begin, std::int32_t end);

  std::vector<Node> nodes_;
  std::vector<std::int32_t> items_;
  std::vector<std::int32_t> order_;  // scratch: permutation of box indices during build
};

template <class TestItem>
void Bvh::traverse(const Ray& ray, double t_max, TestItem&& test) const {
  if (nodes_.empty()) {
    return;
  }
  const Eigen::Vector3d inv = safe_inverse_direction(ray.direction);
  struct Pending {
    std::int32_t node;
    double t_enter;
  };
  std::array<Pending, kMaxDepth> stack;
  int top = 0;
  const double t_root = slab_entry(nodes_[0].box, ray.origin, inv, ray.t_min, t_max);
  if (t_root == std::numeric_limits<double>::infinity()) {
    return;
  }
  stack[top++] = {0, t_root};
  while (top > 0) {
    const Pending pending = stack[--top];
    if (pending.t_enter >= t_max) {
      continue;  // a hit found since it was pushed lies in front
    }
    const Node& node = nodes_[static_cast<std::size_t>(pending.node)];
    if (node.count > 0) {
      for (std::int32_t i = node.first; i < node.first + node.count; ++i) {
        t_max = test(items_[static_cast<std::size_t>(i)]);
      }
      continue;
    }
    const std::int32_t left = pending.node + 1;
    const std::int32_t right = node.first;
    const double t_left =
        slab_entry(nodes_[static_cast<std::size_t>(left)].box, ray.origin, inv, ray.t_min, t_max);
    const double t_right =
        slab_entry(nodes_[static_cast<std::size_t>(right)].box, ray.origin, inv, ray.t_min, t_max);
    // Push the far child first so the near one is popped (and can shrink t_max) first.
    const bool left_first = t_left <= t_right;
    const Pending near{left_first ? left : right, left_first ? t_left : t_right};
    const Pending far{left_first ? right : left, left_first ? t_right : t_left};
    if (far.t_enter < t_max) {
      stack[top++] = far;
    }
    if (near.t_enter < t_max) {
      stack[top++] = near;
    }
  }
}

}  // namespace sc::sim
