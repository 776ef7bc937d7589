#include "sensorclouds/sim/bvh.hpp"

#include <algorithm>
#include <numeric>

namespace sc::sim {
namespace {
constexpr std::int32_t kLeafSize = 2;
}

void Bvh::build(const std::vector<Aabb>& boxes, const std::vector<std::int32_t>& items) {
  nodes_.clear();
  items_.clear();
  order_.resize(boxes.size());
  std::iota(order_.begin(), order_.end(), 0);
  if (boxes.empty()) {
    return;
  }
  nodes_.reserve(2 * boxes.size());
  build_node(boxes, 0, static_cast<std::int32_t>(boxes.size()));
  items_.reserve(order_.size());
  for (const std::int32_t index : order_) {
    items_.push_back(items[static_cast<std::size_t>(index)]);
  }
}

// Median split keeps the tree balanced (depth ~log2 n, far below kMaxDepth for any scene size that
// fits in memory), which bounds the traversal stack.
std::int32_t Bvh::build_node(const std::vector<Aabb>& boxes, std::int32_t begin, std::int32_t end) {
  const auto self = static_cast<std::int32_t>(nodes_.size());
  nodes_.push_back({});
  Aabb box;
  Aabb centroids;
  for (std::int32_t i = begin; i < end; ++i) {
    const Aabb& b = boxes[static_cast<std::size_t>(order_[static_cast<std::size_t>(i)])];
    box.extend(b);
    centroids.extend(b.centre());
  }
  nodes_[static_cast<std::size_t>(self)].box = box;
  if (end - begin <= kLeafSize) {
    nodes_[static_cast<std::size_t>(self)].first = begin;
    nodes_[static_cast<std::size_t>(self)].count = end - begin;
    return self;
  }
  int axis = 0;
  (centroids.hi - centroids.lo).maxCoeff(&axis);
  const std::int32_t mid = begin + (end - begin) / 2;
  std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                   [&boxes, axis](std::int32_t l, std::int32_t r) {
                     return boxes[static_cast<std::size_t>(l)].centre()[axis] <
                            boxes[static_cast<std::size_t>(r)].centre()[axis];
                   });
  build_node(boxes, begin, mid);
  const std::int32_t right = build_node(boxes, mid, end);
  nodes_[static_cast<std::size_t>(self)].first = right;
  return self;
}

}  // namespace sc::sim
