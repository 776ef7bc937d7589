#include "pcl_peer.hpp"

#include <pcl/filters/approximate_voxel_grid.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

#include <cmath>

namespace sc::bench {

struct PclVoxelGrid::Impl {
  pcl::PointCloud<pcl::PointXYZ>::Ptr input{new pcl::PointCloud<pcl::PointXYZ>};
  pcl::PointCloud<pcl::PointXYZ> output;
  pcl::VoxelGrid<pcl::PointXYZ> grid;
  pcl::ApproximateVoxelGrid<pcl::PointXYZ> approximate;
  Kind kind = Kind::voxel_grid;
};

PclVoxelGrid::PclVoxelGrid(std::span<const float> x, std::span<const float> y,
                           std::span<const float> z, float leaf_m, Kind kind)
    : impl_(std::make_unique<Impl>()) {
  impl_->kind = kind;
  impl_->input->reserve(x.size());
  for (std::size_t i = 0; i < x.size(); ++i)
    impl_->input->push_back(pcl::PointXYZ(x[i], y[i], z[i]));
  impl_->grid.setInputCloud(impl_->input);
  impl_->grid.setLeafSize(leaf_m, leaf_m, leaf_m);
  impl_->approximate.setInputCloud(impl_->input);
  impl_->approximate.setLeafSize(leaf_m, leaf_m, leaf_m);
}

PclVoxelGrid::~PclVoxelGrid() = default;

std::size_t PclVoxelGrid::run() {
  if (impl_->kind == Kind::voxel_grid) {
    impl_->grid.filter(impl_->output);
  } else {
    impl_->approximate.filter(impl_->output);
  }
  return impl_->output.size();
}

std::vector<float> PclVoxelGrid::output_xyz() const {
  std::vector<float> out;
  out.reserve(impl_->output.size() * 3);
  for (const auto& p : impl_->output) {
    out.push_back(p.x);
    out.push_back(p.y);
    out.push_back(p.z);
  }
  return out;
}

struct PclIcpWithNormals::Impl {
  pcl::PointCloud<pcl::PointNormal>::Ptr target{new pcl::PointCloud<pcl::PointNormal>};
  pcl::PointCloud<pcl::PointNormal>::Ptr source{new pcl::PointCloud<pcl::PointNormal>};
  pcl::PointCloud<pcl::PointNormal> output;
  pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> icp;
};

PclIcpWithNormals::PclIcpWithNormals(std::span<const float> target_xyz,
                                     std::span<const float> target_normals,
                                     std::span<const float> source_xyz)
    : impl_(std::make_unique<Impl>()) {
  const auto point = [](std::span<const float> xyz, std::span<const float> n, std::size_t i) {
    pcl::PointNormal p;
    p.x = xyz[3 * i];
    p.y = xyz[3 * i + 1];
    p.z = xyz[3 * i + 2];
    // The point-to-plane objective reads the target's normals only.
    p.normal_x = n.empty() ? 0.0f : n[3 * i];
    p.normal_y = n.empty() ? 0.0f : n[3 * i + 1];
    p.normal_z = n.empty() ? 0.0f : n[3 * i + 2];
    p.curvature = 0.0f;
    return p;
  };
  for (std::size_t i = 0; i < target_xyz.size() / 3; ++i)
    impl_->target->push_back(point(target_xyz, target_normals, i));
  for (std::size_t i = 0; i < source_xyz.size() / 3; ++i)
    impl_->source->push_back(point(source_xyz, {}, i));
  impl_->icp.setInputTarget(impl_->target);
  impl_->icp.setInputSource(impl_->source);
}

PclIcpWithNormals::~PclIcpWithNormals() = default;

PclIcpWithNormals::Result PclIcpWithNormals::align(const std::array<double, 16>& initial,
                                                   const Params& params) {
  auto& icp = impl_->icp;
  icp.setMaximumIterations(params.max_iterations);
  icp.setMaxCorrespondenceDistance(params.max_correspondence_m);
  // PCL compares the squared translation, and the cosine of the rotation's angle.
  icp.setTransformationEpsilon(params.translation_epsilon_m * params.translation_epsilon_m);
  icp.setTransformationRotationEpsilon(std::cos(params.rotation_epsilon_rad));
  Eigen::Matrix4f guess;
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r)
      guess(r, c) = static_cast<float>(initial[static_cast<std::size_t>(4 * c + r)]);
  }
  icp.align(impl_->output, guess);
  Result out;
  const Eigen::Matrix4f T = icp.getFinalTransformation();
  for (int c = 0; c < 4; ++c) {
    for (int r = 0; r < 4; ++r) out.T_world_sensor[static_cast<std::size_t>(4 * c + r)] = T(r, c);
  }
  out.converged = icp.hasConverged();
  // getFitnessScore's bound is on the squared distance.
  out.fitness = icp.getFitnessScore(params.max_correspondence_m * params.max_correspondence_m);
  return out;
}

}  // namespace sc::bench
