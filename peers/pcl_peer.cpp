#include "pcl_peer.hpp"

#include <pcl/filters/approximate_voxel_grid.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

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

}  // namespace sc::bench
