#include "sensorclouds/tools/voxelize.hpp"

#include <algorithm>
#include <stdexcept>

#include "sensorclouds/core/sensor_cloud.hpp"
#include "sensorclouds/modules/export.hpp"
#include "sensorclouds/modules/mean.hpp"
#include "sensorclouds/modules/points_inserter.hpp"

namespace sc::tools {

VoxelizeResult voxelize(std::span<const float> x, std::span<const float> y,
                        std::span<const float> z, const GridConfig& grid) {
  if (x.size() != y.size() || x.size() != z.size())
    throw std::invalid_argument("voxelize: x, y, z differ in length");
  const std::size_t n = std::max<std::size_t>(x.size(), 1);
  // Sized for the worst case, every point in a voxel and block of its own.
  SensorCloud cloud(grid, PipelineOptions{.block_capacity = n, .active_capacity = n, .threads = 1});
  Device source("cloud", xyz_fields());
  source.register_inserter<PointsInserter>();
  ExportBuffer out(n);
  cloud.add_devices(source)
      .complete_device_registration()
      .register_aggregator<Mean>({"x", "y", "z"})
      .register_processor(ExportActive{.fields = {"x", "y", "z"}, .out = &out})
      .build_pipeline();

  const std::vector<FrameColumn> columns = {{"x", FieldType::f32, x.data()},
                                            {"y", FieldType::f32, y.data()},
                                            {"z", FieldType::f32, z.data()}};
  source.submit(PointFrame{0.0, 0, x.size(), columns});
  cloud.execute_pipeline();

  VoxelizeResult r;
  const InsertCounts& c = cloud.pipeline().inserter_stats().front().cycle;
  r.points = c.points;
  r.non_finite = c.non_finite;
  r.out_of_grid = c.out_of_grid;
  if (c.overflow != 0)
    throw std::logic_error("voxelize: the model overflowed although sized for every point");
  for (std::size_t i = 0; i < out.size(); ++i) {
    r.x.push_back(out.value<float>(0, i));
    r.y.push_back(out.value<float>(1, i));
    r.z.push_back(out.value<float>(2, i));
    r.voxels.push_back(out.voxel(i));
  }
  return r;
}

}  // namespace sc::tools
