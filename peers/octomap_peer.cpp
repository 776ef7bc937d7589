#include "octomap_peer.hpp"

#include <octomap/OcTree.h>
#include <octomap/Pointcloud.h>

namespace sc::bench {

struct OctomapPeer::Impl {
  explicit Impl(double resolution_m) : tree(resolution_m) {}
  octomap::OcTree tree;
  octomap::Pointcloud points;
};

OctomapPeer::OctomapPeer(double resolution_m) : impl_(std::make_unique<Impl>(resolution_m)) {}

OctomapPeer::~OctomapPeer() = default;

void OctomapPeer::set_points(std::span<const float> x, std::span<const float> y,
                             std::span<const float> z) {
  impl_->points.clear();
  impl_->points.reserve(x.size());
  for (std::size_t i = 0; i < x.size(); ++i) impl_->points.push_back(x[i], y[i], z[i]);
}

void OctomapPeer::insert_rays(double origin_x, double origin_y, double origin_z) {
  impl_->tree.insertPointCloud(
      impl_->points, octomap::point3d(static_cast<float>(origin_x), static_cast<float>(origin_y),
                                      static_cast<float>(origin_z)));
}

void OctomapPeer::update_nodes() {
  for (const octomap::point3d& p : impl_->points) impl_->tree.updateNode(p, true);
}

void OctomapPeer::clear() {
  impl_->tree.clear();
}

namespace {

// Calls f(x, y, z, occupied) for every finest-level voxel of every leaf.
template <class F>
void for_each_voxel(const octomap::OcTree& tree, F&& f) {
  const unsigned max_depth = tree.getTreeDepth();
  constexpr std::int32_t kCenter = 1 << 15;  // octomap's tree_max_val at depth 16
  for (auto it = tree.begin_leafs(), end = tree.end_leafs(); it != end; ++it) {
    const bool occupied = tree.isNodeOccupied(*it);
    // A pruned leaf of depth d covers span^3 finest voxels, from its index key (lowest corner).
    const octomap::OcTreeKey key = it.getIndexKey();
    const unsigned span = 1u << (max_depth - it.getDepth());
    for (unsigned dz = 0; dz < span; ++dz) {
      for (unsigned dy = 0; dy < span; ++dy) {
        for (unsigned dx = 0; dx < span; ++dx) {
          f(static_cast<std::int32_t>(key[0]) + static_cast<std::int32_t>(dx) - kCenter,
            static_cast<std::int32_t>(key[1]) + static_cast<std::int32_t>(dy) - kCenter,
            static_cast<std::int32_t>(key[2]) + static_cast<std::int32_t>(dz) - kCenter, occupied);
        }
      }
    }
  }
}

}  // namespace

std::vector<OctomapVoxel> OctomapPeer::classified() const {
  std::vector<OctomapVoxel> out;
  for_each_voxel(impl_->tree, [&](std::int32_t x, std::int32_t y, std::int32_t z, bool occ) {
    out.push_back({x, y, z, occ});
  });
  return out;
}

std::size_t OctomapPeer::occupied_voxels() const {
  std::size_t n = 0;
  for_each_voxel(impl_->tree,
                 [&](std::int32_t, std::int32_t, std::int32_t, bool occ) { n += occ ? 1 : 0; });
  return n;
}

std::size_t OctomapPeer::free_voxels() const {
  std::size_t n = 0;
  for_each_voxel(impl_->tree,
                 [&](std::int32_t, std::int32_t, std::int32_t, bool occ) { n += occ ? 0 : 1; });
  return n;
}

std::size_t OctomapPeer::memory_bytes() const {
  return impl_->tree.memoryUsage();
}

}  // namespace sc::bench
