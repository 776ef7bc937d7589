#pragma once
// A fixed RGB-D camera for the cell: the DepthCamera's depth model, plus colour and ground truth.
//
// Depth follows DepthCamera exactly (same rays, same invalid-pixel rules, same noise and dropout
// draws), so a frame's depth equals DepthCamera::render of the full scene with the same
// generator; it is just computed faster, through a FixedRayCaster that casts the static scene
// once. Colour is the albedo of the surface hit (no lighting), also where the depth is invalid.

#include <random>
#include <span>
#include <vector>

#include "sensorclouds/sim/cell_caster.hpp"
#include "sensorclouds/sim/cell_surface.hpp"
#include "sensorclouds/sim/depth_camera.hpp"

namespace sc::sim {

struct RgbdFrame {
  DepthImage depth;               // z in the optical frame (NaN invalid) and label, per pixel
  std::vector<float> rgb;         // 3 per pixel (r, g, b at 3 * index); 0 where nothing is hit
  std::vector<ShapeId> shape_id;  // surface under the pixel; -1 where nothing is hit

  int width() const { return depth.width; }
  int height() const { return depth.height; }
};

// Not thread-safe: a camera renders one frame at a time (it reuses scratch buffers).
class RgbdCamera {
 public:
  // Validates the camera as DepthCamera::render does (std::invalid_argument) and casts the
  // static scene once.
  RgbdCamera(const DepthCamera& camera, double rate_hz, const Scene& static_scene);

  const DepthCamera& camera() const { return camera_; }
  const PinholeIntrinsics& intrinsics() const { return camera_.intrinsics; }
  const Eigen::Isometry3d& T_world_sensor() const { return camera_.T_world_sensor; }
  double rate_hz() const { return rate_hz_; }

  // `surfaces` holds one entry per shape id of the full scene: the static scene's, then the
  // moving shapes'. Throws std::invalid_argument when it is shorter than that.
  RgbdFrame render(const MovingShapes& moving, std::span<const Surface> surfaces,
                   std::mt19937_64& rng) const;
  // True depth with the deterministic invalid-pixel rules only, as DepthCamera::render_noiseless.
  RgbdFrame render_noiseless(const MovingShapes& moving, std::span<const Surface> surfaces) const;
  // The same, into `out`: no allocation once out has held a frame of this camera.
  void render(const MovingShapes& moving, std::span<const Surface> surfaces, std::mt19937_64& rng,
              RgbdFrame& out) const;
  void render_noiseless(const MovingShapes& moving, std::span<const Surface> surfaces,
                        RgbdFrame& out) const;

 private:
  DepthCamera camera_;
  double rate_hz_;
  double min_cos_incidence_;
  FixedRayCaster caster_;
  std::vector<float> static_depth_m_;  // deterministic depth of the static scene alone
  std::vector<ShapeId> static_shape_id_;
  std::vector<Label> static_labels_;      // per static shape id
  mutable std::vector<MovingHit> moved_;  // scratch, reused between frames
  mutable std::vector<Label> labels_;     // scratch: label of every shape id of a frame
};

}  // namespace sc::sim
