// Static world files (.scw): the voxels of a scanned static world, the grid they belong to, and
// the poses the scan registered by ICP for the devices marked `pose: icp`.
//
// Layout, little-endian:
//   "SCWORLD\0"                 8 bytes
//   version                     u32 (2; version 1 files, without the poses, are read too)
//   voxels per axis n           i32
//   resolution                  f64, metres
//   minimum corner              3 x f64, metres
//   frames merged               u64
//   voxel count                 u64
//   voxels                      count x u64, x + n (y + n z), strictly ascending
//   pose count                  u32 (version 2)
//   poses                       per pose: name length u32, the name (1 to 255 bytes), then
//                               T_world_sensor's top three rows, 12 x f64, row by row
//   CRC-32 of all of the above  u32
//
// Writing is atomic: the file is written beside its destination, flushed to disk and renamed
// over it, so a crash mid-write leaves the old file whole. Reading checks everything and says
// which check failed: not a world file, a version it does not know, damaged (the checksum),
// truncated, or made for another grid.
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sensorclouds/core/grid.hpp"
#include "sensorclouds/io/pcd.hpp"  // FileError

namespace sc::io {

inline constexpr std::uint32_t kWorldFileVersion = 2;

/// A device's pose as the scan registered it.
struct RegisteredPose {
  std::string device;
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
};

struct WorldFile {
  int voxels_per_axis = 0;
  double resolution_m = 0.0;
  Eigen::Vector3d min_corner_m = Eigen::Vector3d::Zero();
  std::uint64_t frames = 0;
  std::vector<VoxelIndex> voxels;  // any order on writing; ascending on reading
  std::vector<RegisteredPose> poses;  // distinct device names
  /// The registered pose of `device`, or null.
  const RegisteredPose* pose_of(std::string_view device) const;
};

/// Whether a pose read from a file is one: finite, its rotation orthonormal (to 1e-6) and
/// proper.
bool is_rigid(const Eigen::Isometry3d& T);

/// Throws FileError (cannot write, or a voxel outside the grid). `on_bytes`, when set, is called
/// after each chunk with the bytes written so far (progress, and tests that crash mid-write).
void write_world(const std::filesystem::path& path, const WorldFile& world,
                 const std::function<void(std::size_t)>& on_bytes = {});

/// Reads and checks a world file; with `expected`, also that it was made for that grid.
/// Throws FileError naming the file and the problem.
WorldFile read_world(const std::filesystem::path& path,
                     const std::optional<Grid>& expected = std::nullopt);

}  // namespace sc::io
