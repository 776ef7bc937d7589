// The masked-sensor rule: a depth camera whose view is suddenly much nearer than the static
// world over much of its image (a hand, a sheet of cardboard or dirt on the lens), or blind
// where the world has surfaces, can no longer see a person; the monitor must stop.
//
// The static world is seen from the camera once, at construction: every world voxel's centre
// projected into a coarse grid of image samples (one pixel every `step_px` in each direction),
// each sample keeping the nearest world depth (a z-buffer). Each frame, a sample with a world
// depth e is masked when its pixel has no valid depth or a depth below near_ratio * e. The
// camera is masked when more than masked_fraction of those samples are. A person walking by
// covers far less of the image (the empty-cell and story tests keep it below the threshold);
// a sheet over the lens covers nearly all of it.
#pragma once

#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "sensorclouds/core/grid.hpp"
#include "sensorclouds/core/intrinsics.hpp"

namespace sc::safety {

struct ViewMaskParams {
  std::uint32_t step_px = 4;     // one sample every 4 pixels in each direction
  double near_ratio = 0.5;       // nearer than half the world's depth
  double masked_fraction = 0.6;  // of the samples with a world depth
};

class ViewMask {
 public:
  ViewMask(const PinholeIntrinsics& k, const Eigen::Isometry3d& T_world_camera, const Grid& grid,
           std::span<const VoxelIndex> world, const ViewMaskParams& params = {});

  /// The fraction of the expected samples that are masked in this depth image (metres, NaN or
  /// <= 0 invalid, row-major, the camera's width x height); 1 for an image of another size.
  /// Allocates nothing.
  double masked_fraction(std::span<const float> depth_m, std::uint32_t width,
                         std::uint32_t height) const;
  bool masked(std::span<const float> depth_m, std::uint32_t width, std::uint32_t height) const {
    return masked_fraction(depth_m, width, height) > params_.masked_fraction;
  }
  /// What the camera shows of a world point in this depth image (the image of the same camera,
  /// as masked_fraction takes it).
  struct PointView {
    bool in_image = false;       // in front of the camera and inside its image
    bool seen_now = false;  // a depth at its pixel or 8 around it reaches it (less slack_m)
    bool seen_in_world = false;  // the static world leaves the point in view (less slack_m)
    bool hidden_by_valid = false;         // not seen, and a valid depth nearer than it ...
    Eigen::Vector3d hidden_by_world_m{};  // ... puts the first one of them here
  };
  /// Allocates nothing.
  PointView view_of(const Eigen::Vector3d& p_world, std::span<const float> depth_m,
                    std::uint32_t width, std::uint32_t height, double slack_m) const;

  /// Samples with a world depth (0: the camera sees none of the world; it is never masked).
  std::size_t expected_samples() const { return expected_; }
  const ViewMaskParams& params() const { return params_; }

 private:
  PinholeIntrinsics k_;
  Eigen::Isometry3d T_world_camera_;
  Eigen::Isometry3d T_camera_world_;
  ViewMaskParams params_;
  std::uint32_t cols_ = 0, rows_ = 0;
  std::vector<float> world_depth_m_;  // per sample; +inf: no world there
  std::size_t expected_ = 0;
};

}  // namespace sc::safety
