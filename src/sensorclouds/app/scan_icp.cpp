#include "sensorclouds/app/scan_icp.hpp"

#include <cmath>

#include "sensorclouds/modules/depth_inserter.hpp"

namespace sc::app {
namespace {

const float* f32_column(const PointFrame& frame, std::string_view name) {
  const FrameColumn* c = frame.find(name);
  return c != nullptr && c->type == FieldType::f32 ? static_cast<const float*>(c->data) : nullptr;
}

}  // namespace

std::vector<Eigen::Vector3f> sensor_points(const PointFrame& frame, const Device& device) {
  std::vector<Eigen::Vector3f> out;
  switch (device.kind()) {
    case FrameKind::points: {
      const float* x = f32_column(frame, "x");
      const float* y = f32_column(frame, "y");
      const float* z = f32_column(frame, "z");
      if (x == nullptr || y == nullptr || z == nullptr) break;
      out.reserve(frame.count);
      for (std::size_t i = 0; i < frame.count; ++i) out.emplace_back(x[i], y[i], z[i]);
      break;
    }
    case FrameKind::depth_image: {
      const float* depth = f32_column(frame, "depth");
      const auto& k = device.intrinsics();
      if (depth == nullptr || !k || frame.count != k->pixel_count()) break;
      // The depth inserters' own back-projection, so the points are those the frame inserts.
      const BackProjection project(*k);
      out.reserve(frame.count);
      for (std::size_t i = 0; i < frame.count; ++i) {
        if (depth[i] > 0.0f && std::isfinite(depth[i])) out.push_back(project(i, depth[i]));
      }
      break;
    }
    case FrameKind::laser_scan: {
      const float* range = f32_column(frame, "range");
      const auto& g = device.laser();
      if (range == nullptr || !g) break;
      out.reserve(frame.count);
      for (std::size_t i = 0; i < frame.count; ++i) {
        const double r = range[i];
        if (!std::isfinite(r) || r < g->range_min_m || (g->range_max_m > 0.0 && r > g->range_max_m))
          continue;
        const double a = g->angle_min_rad + static_cast<double>(i) * g->angle_increment_rad;
        out.emplace_back(static_cast<float>(r * std::cos(a)), static_cast<float>(r * std::sin(a)),
                         0.0f);
      }
      break;
    }
    case FrameKind::image:
      break;
  }
  return out;
}

ScanIcp::ScanIcp(Application& app) {
  for (AppDevice& d : app.devices()) {
    if (!d.icp) continue;
    Entry e;
    e.device = d.device;
    e.registration = *d.icp;
    e.result.device = d.device->name();
    e.result.T_world_mount = d.device->T_world_sensor();
    devices_.push_back(std::move(e));
  }
}

bool ScanIcp::wants_world(std::size_t points) const {
  if (!target_) return points > 0;
  const double was = static_cast<double>(target_world_points_);
  return std::abs(static_cast<double>(points) - was) > 0.1 * was;
}

void ScanIcp::set_world(std::span<const Eigen::Vector3f> p_world) {
  // Not thinned: the fitness counts the distance to the nearest target point, and a sparser
  // target would score a frame in place as worse.
  target_.emplace(p_world);
  target_world_points_ = p_world.size();
}

void ScanIcp::register_frames() {
  for (Entry& e : devices_) {
    Device& dev = *e.device;
    const std::optional<PointFrame> frame = dev.take();
    if (!frame) continue;
    const std::vector<Eigen::Vector3f> points =
        safety::voxel_downsample(sensor_points(*frame, dev), e.registration.voxel_m);
    const safety::IcpResult r =
        target_ ? safety::align(*target_, points, e.result.T_world_mount, e.registration.params)
                : safety::IcpResult{};
    if (!r.accepted) {
      ++e.result.rejected;
      continue;
    }
    // The frame goes back to the device (copied: the view stays valid until the next take),
    // and the pipeline takes it at the registered pose.
    dev.set_pose(r.pose);
    dev.submit(*frame);
    ++e.result.merged;
    e.poses.push_back(r.pose);
    e.fitness_sum_m2 += r.fitness;
  }
}

std::vector<ScanRegistration> ScanIcp::results() const {
  std::vector<ScanRegistration> out;
  for (const Entry& e : devices_) {
    ScanRegistration g = e.result;
    if (!e.poses.empty()) {
      // A fixed device has one pose: the mean of its frames' registrations (each frame's noise
      // moves its own a little), the rotations' quaternions averaged on one hemisphere.
      const auto n = static_cast<double>(e.poses.size());
      Eigen::Vector3d t = Eigen::Vector3d::Zero();
      Eigen::Vector4d q = Eigen::Vector4d::Zero();
      const Eigen::Quaterniond first(e.poses.front().linear());
      for (const Eigen::Isometry3d& T : e.poses) {
        t += T.translation();
        const Eigen::Quaterniond r(T.linear());
        q += (r.dot(first) < 0.0 ? -1.0 : 1.0) * r.coeffs();
      }
      t /= n;
      Eigen::Isometry3d mean = Eigen::Isometry3d::Identity();
      mean.linear() = Eigen::Quaterniond(q.normalized()).toRotationMatrix();
      mean.translation() = t;
      double spread_m2 = 0.0;
      for (const Eigen::Isometry3d& T : e.poses) spread_m2 += (T.translation() - t).squaredNorm();
      g.T_world_sensor = mean;
      g.spread_m = std::sqrt(spread_m2 / n);
      g.fitness_m2 = e.fitness_sum_m2 / n;
    }
    out.push_back(std::move(g));
  }
  return out;
}

}  // namespace sc::app
