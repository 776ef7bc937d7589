// OctoMap behind a plain interface: this header names no OctoMap type, so the OctoMap-facing
// code compiles in its own target with the library's flags, like the PCL peer.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace sc::bench {

/// A finest-level voxel OctoMap classified, by its key relative to the world origin:
/// voxel (x, y, z) spans [x r, (x + 1) r) on each axis (OctoMap's key minus 2^15).
struct OctomapVoxel {
  std::int32_t x = 0, y = 0, z = 0;
  bool occupied = false;
};

class OctomapPeer {
 public:
  /// An empty octree of this resolution with OctoMap's default sensor model.
  explicit OctomapPeer(double resolution_m);
  ~OctomapPeer();
  OctomapPeer(const OctomapPeer&) = delete;
  OctomapPeer& operator=(const OctomapPeer&) = delete;

  /// Copies world points into the peer's own point cloud (outside any timing).
  void set_points(std::span<const float> x, std::span<const float> y, std::span<const float> z);
  /// octomap::OcTree::insertPointCloud(points, origin): rays from the sensor origin, free space
  /// along each ray, a hit at its end (occupied wins within one scan).
  void insert_rays(double origin_x, double origin_y, double origin_z);
  /// octomap::OcTree::updateNode(point, true) for every point: hits only, no rays.
  void update_nodes();
  /// Empties the tree.
  void clear();

  /// Every finest-level voxel the tree knows (pruned leaves expanded), with its class.
  std::vector<OctomapVoxel> classified() const;
  /// Counts of finest-level voxels (pruned leaves expanded).
  std::size_t occupied_voxels() const;
  std::size_t free_voxels() const;
  /// Bytes OctoMap reports for the tree (OcTree::memoryUsage()).
  std::size_t memory_bytes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sc::bench
