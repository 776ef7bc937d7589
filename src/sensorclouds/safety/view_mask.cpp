#include "sensorclouds/safety/view_mask.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

namespace sc::safety {

ViewMask::ViewMask(const PinholeIntrinsics& k, const Eigen::Isometry3d& T_world_camera,
                   const Grid& grid, std::span<const VoxelIndex> world,
                   const ViewMaskParams& params)
    : k_(k), T_world_camera_(T_world_camera), T_camera_world_(T_world_camera.inverse()),
      params_(params) {
  if (!k.valid() || params.step_px == 0)
    throw std::invalid_argument("ViewMask: needs valid intrinsics and a step of at least 1 px");
  cols_ = (k.width + params.step_px - 1) / params.step_px;
  rows_ = (k.height + params.step_px - 1) / params.step_px;
  world_depth_m_.assign(std::size_t{cols_} * rows_, std::numeric_limits<float>::infinity());
  const Eigen::Isometry3d& T_camera_world = T_camera_world_;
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

ViewMask::PointView ViewMask::view_of(const Eigen::Vector3d& p_world,
                                      std::span<const float> depth_m, std::uint32_t width,
                                      std::uint32_t height, double slack_m) const {
  PointView v;
  const Eigen::Vector3d p = T_camera_world_ * p_world;
  if (!(p.z() > 1e-3)) return v;
  const double u = k_.fx * p.x() / p.z() + k_.cx;
  const double w = k_.fy * p.y() / p.z() + k_.cy;
  if (!(u >= 0.0 && w >= 0.0 && u < k_.width && w < k_.height)) return v;
  v.in_image = true;
  const auto pu = static_cast<std::uint32_t>(u), pw = static_cast<std::uint32_t>(w);
  const auto nearest = [&](double c, std::uint32_t n) {
    return std::min(n - 1, static_cast<std::uint32_t>(c / params_.step_px + 0.5));
  };
  const std::size_t sample = std::size_t{nearest(w, rows_)} * cols_ + nearest(u, cols_);
  const double reach = p.z() - slack_m;
  v.seen_in_world = world_depth_m_[sample] >= reach;  // +inf: no world surface in front
  if (width != k_.width || height != k_.height || depth_m.size() < std::size_t{width} * height)
    return v;
  // The pixel and its 8 neighbours a sample apart: a dropped pixel does not hide a point.
  const auto step = static_cast<long>(params_.step_px);
  for (long dy = -step; dy <= step && !v.seen_now; dy += step) {
    for (long dx = -step; dx <= step && !v.seen_now; dx += step) {
      const long x = std::clamp(static_cast<long>(pu) + dx, 0L, static_cast<long>(width) - 1);
      const long y = std::clamp(static_cast<long>(pw) + dy, 0L, static_cast<long>(height) - 1);
      const float d = depth_m[static_cast<std::size_t>(y) * width + static_cast<std::size_t>(x)];
      if (!(d > 0.0f)) continue;  // no depth there: not seen through it
      v.seen_now = d >= reach;
      if (!v.seen_now && !v.hidden_by_valid) {
        v.hidden_by_valid = true;
        const double z = d;
        v.hidden_by_world_m = T_world_camera_ * Eigen::Vector3d(
                                                    (static_cast<double>(x) - k_.cx) / k_.fx * z,
                                                    (static_cast<double>(y) - k_.cy) / k_.fy * z, z);
      }
    }
  }
  return v;
}

}  // namespace sc::safety
