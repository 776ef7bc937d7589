// Static world files (.scw): the voxels of a scanned static world and the grid they belong to.
//
// Layout, little-endian:
//   "SCWORLD\0"                 8 bytes
//   version                     u32 (1)
//   voxels per axis n           i32
//   resolution                  f64, metres
//   minimum corner              3 x f64, metres
//   frames merged               u64
//   voxel count                 u64
//   voxels                      count x u64, x + n (y + n z), strictly ascending
//   CRC-32 of all of the above  u32
//
// Writing is atomic: the file is written beside its destination, flushed to disk and renamed
// over it, so a crash mid-write leaves the old file whole. Reading checks everything and says
// which check failed: not a world file, a version it does not know, damaged (the checksum),
// truncated, or made for another grid.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <vector>

#include "sensorclouds/core/grid.hpp"
#include "sensorclouds/io/pcd.hpp"  // FileError

namespace sc::io {

inline constexpr std::uint32_t kWorldFileVersion = 1;

struct WorldFile {
  int voxels_per_axis = 0;
  double resolution_m = 0.0;
  Eigen::Vector3d min_corner_m = Eigen::Vector3d::Zero();
  std::uint64_t frames = 0;
  std::vector<VoxelIndex> voxels;  // any order on writing; ascending on reading
};

/// Throws FileError (cannot write, or a voxel outside the grid). `on_bytes`, when set, is called
/// after each chunk with the bytes written so far (progress, and tests that crash mid-write).
void write_world(const std::filesystem::path& path, const WorldFile& world,
                 const std::function<void(std::size_t)>& on_bytes = {});

/// Reads and checks a world file; with `expected`, also that it was made for that grid.
/// Throws FileError naming the file and the problem.
WorldFile read_world(const std::filesystem::path& path,
                     const std::optional<Grid>& expected = std::nullopt);

}  // namespace sc::io
