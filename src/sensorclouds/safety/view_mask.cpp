#include "sensorclouds/safety/view_mask.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace sc::safety {

ViewMask::ViewMask(const PinholeIntrinsics& k, const Eigen::Isometry3d& T_world_camera,
                   const Grid& grid, std::span<const VoxelIndex> world,
                   const ViewMaskParams& params)
    : k_(k), params_(params) {
  if (!k.valid() || params.step_px == 0)
    throw std::invalid_argument("ViewMask: needs valid intrinsics and a step of at least 1 px");
  cols_ = (k.width + params.step_px - 1) / params.step_px;
  rows_ = (k.height + params.step_px - 1) / params.step_px;
  world_depth_m_.assign(std::size_t{cols_} * rows_, std::numeric_limits<float>::infinity());
  const Eigen::Isometry3d T_camera_world = T_world_camera.inverse();
  // A voxel covers about resolution * f / z pixels: splat it over the samples it covers, so
  // that a surface leaves no holes between its voxels' centres.
  const double step = params.step_px;
  for (const VoxelIndex& v : world) {
    const Eigen::Vector3d p = T_camera_world * grid.center_of(v);
    if (!(p.z() > 1e-3)) continue;
    const double u = k.fx * p.x() / p.z() + k.cx;
    const double w = k.fy * p.y() / p.z() + k.cy;
    const double half = 0.5 * grid.resolution_m() * k.fx / p.z();
    const auto lo = [&](double c) { return static_cast<long>(std::floor((c - half) / step + 0.5)); };
    const auto hi = [&](double c) { return static_cast<long>(std::floor((c + half) / step + 0.5)); };
    const long c0 = std::max(0L, lo(u)), c1 = std::min(static_cast<long>(cols_) - 1, hi(u));
    const long r0 = std::max(0L, lo(w)), r1 = std::min(static_cast<long>(rows_) - 1, hi(w));
    for (long r = r0; r <= r1; ++r) {
      for (long c = c0; c <= c1; ++c) {
        float& d = world_depth_m_[static_cast<std::size_t>(r) * cols_ + static_cast<std::size_t>(c)];
        d = std::min(d, static_cast<float>(p.z()));
      }
    }
  }
  expected_ = static_cast<std::size_t>(std::count_if(
      world_depth_m_.begin(), world_depth_m_.end(), [](float d) { return std::isfinite(d); }));
}

double ViewMask::masked_fraction(std::span<const float> depth_m, std::uint32_t width,
                                 std::uint32_t height) const {
  if (width != k_.width || height != k_.height || depth_m.size() < std::size_t{width} * height)
    return 1.0;
  if (expected_ == 0) return 0.0;
  std::size_t masked = 0;
  const auto near = static_cast<float>(params_.near_ratio);
  for (std::uint32_t r = 0; r < rows_; ++r) {
    const std::size_t row = std::size_t{std::min(height - 1, r * params_.step_px)} * width;
    for (std::uint32_t c = 0; c < cols_; ++c) {
      const float e = world_depth_m_[std::size_t{r} * cols_ + c];
      if (!std::isfinite(e)) continue;
      const float d = depth_m[row + std::min(width - 1, c * params_.step_px)];
      masked += !(d > 0.0f) || d < near * e;  // NaN compares false: invalid counts as masked
    }
  }
  return static_cast<double>(masked) / static_cast<double>(expected_);
}

}  // namespace sc::safety
