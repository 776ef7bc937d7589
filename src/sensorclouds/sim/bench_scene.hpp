#pragma once
// The project's benchmark cloud: one depth-camera frame of a robot cell.
//
// A 640x480 pinhole depth camera (fx = fy = 525, cx = 319.5, cy = 239.5) 2 m above the floor
// of a 6 x 6 x 3 m cell, pitched 30 degrees down, sees the floor, the walls at x = +3 and
// y = +3, a table and a standing person; depth noise sigma = 1.5 mm * z^2; invalid pixels are
// dropped. Everything is a pure function of the seed.

#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "sensorclouds/sim/depth_camera.hpp"
#include "sensorclouds/sim/label.hpp"
#include "sensorclouds/sim/points.hpp"
#include "sensorclouds/sim/scene.hpp"

namespace sc::sim {

inline constexpr std::size_t kBenchPoints = 43941;

struct BenchCloud {
  std::vector<float> x, y, z;  // sensor (optical) frame, metres
  std::vector<Label> label;    // ground truth surface of each point
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();

  std::size_t size() const { return x.size(); }
};

// The cell, table and person (world frame: z up, floor z = 0, cell x, y in [-3, 3], z in [0, 3]).
Scene make_bench_scene();
// The camera with its pose, noise and invalid-pixel model.
DepthCamera make_bench_camera();

// `points` valid points picked at a regular stride (index floor(i * M / points) of the M valid
// pixels in raster order). Throws std::invalid_argument if points > M.
BenchCloud make_bench_cloud(std::size_t points = kBenchPoints, std::uint64_t seed = 1);
// Every valid pixel (about 290,600 points: 4 px border, 2 % random dropout, depth <= 7.5 m).
BenchCloud make_bench_cloud_full(std::uint64_t seed = 1);

// The cloud's points in the world frame: p_world = T_world_sensor * p_sensor.
PointsSoA to_world(const BenchCloud& cloud);

}  // namespace sc::sim
