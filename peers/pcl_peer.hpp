// PCL's voxel filters and its point-to-plane ICP behind plain interfaces: this header names no
// PCL or Eigen type, so the PCL-facing code compiles in its own target with PCL's flags (see
// the Eigen alignment trap).
#pragma once

#include <array>
#include <cstddef>
#include <memory>
#include <span>
#include <vector>

namespace sc::bench {

class PclVoxelGrid {
 public:
  enum class Kind { voxel_grid, approximate_voxel_grid };
  PclVoxelGrid(std::span<const float> x, std::span<const float> y, std::span<const float> z,
               float leaf_m, Kind kind);
  ~PclVoxelGrid();
  /// Runs the filter once; returns the number of output points (voxels).
  std::size_t run();
  /// The output of the last run, as xyz triples.
  std::vector<float> output_xyz() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// PCL's IterativeClosestPointWithNormals (point-to-plane, linear least squares) on a target
/// whose normals are given, so that a race with another ICP on the same target compares the
/// alignment alone. Poses are 4 x 4 matrices, column-major, T_world_sensor.
class PclIcpWithNormals {
 public:
  struct Params {
    int max_iterations = 60;
    double max_correspondence_m = 0.05;
    double translation_epsilon_m = 1e-4;  // converged: an iteration moves less than both
    double rotation_epsilon_rad = 1e-4;
  };
  struct Result {
    std::array<double, 16> T_world_sensor{};
    bool converged = false;
    double fitness = 0.0;  // getFitnessScore over the pairs within max_correspondence_m
  };
  /// xyz triples; `target_normals` parallel to `target_xyz`.
  PclIcpWithNormals(std::span<const float> target_xyz, std::span<const float> target_normals,
                    std::span<const float> source_xyz);
  ~PclIcpWithNormals();
  Result align(const std::array<double, 16>& initial_world_sensor, const Params& params);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sc::bench
