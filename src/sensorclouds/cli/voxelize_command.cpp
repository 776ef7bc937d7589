// sensorclouds voxelize: a PCD cloud to one point per occupied voxel (the mean of its points).
#include <fmt/core.h>

#include <charconv>
#include <stdexcept>
#include <string>

#include "sensorclouds/cli/commands.hpp"
#include "sensorclouds/cli/origin_option.hpp"
#include "sensorclouds/io/pcd.hpp"
#include "sensorclouds/tools/voxelize.hpp"

namespace sc::cli {

Command add_voxelize(CLI::App& app) {
  struct Options {
    std::string in, out, origin = "center";
    double resolution_m = 0.01;
    int voxels = 512;
  };
  auto o = std::make_shared<Options>();
  CLI::App* sub = app.add_subcommand(
      "voxelize",
      "Write one point per occupied voxel, the mean of its points (like PCL's VoxelGrid)");
  sub->add_option("input", o->in, "PCD v0.7 file (ascii, binary or binary_compressed)")->required();
  sub->add_option("--resolution", o->resolution_m, "voxel edge in metres")->capture_default_str();
  sub->add_option("--voxels", o->voxels, "voxels per axis, 8 to 4096")->capture_default_str();
  sub->add_option("--origin", o->origin,
                  "center, corner, or x,y,z: the grid's minimum corner in metres")
      ->capture_default_str();
  sub->add_option("--out", o->out, "output PCD (binary, xyz float32)")->required();
  sub->footer(
      "Example:\n  sensorclouds voxelize table.pcd --resolution 0.01 --voxels 512 --origin center "
      "--out table_1cm.pcd");

  return [o] {
    const GridConfig grid{o->voxels, o->resolution_m, parse_origin(o->origin)};
    const io::PcdCloud cloud = io::read_pcd(o->in);
    const io::XyzColumns xyz = cloud.xyz();
    const tools::VoxelizeResult r = tools::voxelize(xyz.x, xyz.y, xyz.z, grid);
    io::write_pcd(o->out, io::PcdCloud::from_xyz(r.x, r.y, r.z), io::PcdEncoding::kBinary);
    fmt::print("{}: {} points ({} not finite, {} outside the grid) -> {} voxels in {}\n", o->in,
               r.points, r.non_finite, r.out_of_grid, r.x.size(), o->out);
    return kOk;
  };
}

}  // namespace sc::cli
