// voxelize on real captures: the occupied voxels and their means match a brute-force reference
// computed the way PCL's VoxelGrid places voxel boundaries (at multiples of the leaf size), and,
// when PCL is installed, PCL's VoxelGrid itself on the same in-grid points.
#include "sensorclouds/tools/voxelize.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <map>
#include <ostream>
#include <string>

#include "sensorclouds/io/pcd.hpp"
#ifdef SC_HAVE_PCL
#include "pcl_peer.hpp"
#endif

namespace sc {
namespace {

struct Sums {
  double x = 0, y = 0, z = 0;
  long n = 0;
};
using Key = std::array<long, 3>;

struct Case {
  std::string file;
  double resolution_m;
  int voxels;
  friend void PrintTo(const Case& c, std::ostream* os) {
    *os << c.file << " at " << c.resolution_m << " m";
  }
};

class VoxelizeRealFile : public ::testing::TestWithParam<Case> {};

TEST_P(VoxelizeRealFile, MatchesBruteForceVoxelGridOnThePointsInsideTheGrid) {
  const Case c = GetParam();
  const io::PcdCloud cloud = io::read_pcd(std::string(SC_SHARED_DATA_DIR) + "/pcl/" + c.file);
  const io::XyzColumns p = cloud.xyz();
  const GridConfig config{c.voxels, c.resolution_m, Origin::center()};
  const tools::VoxelizeResult r = tools::voxelize(p.x, p.y, p.z, config);

  // Reference: PCL's rule, floor(p * (1 / leaf)) in float, summed in double; the centred grid
  // spans voxel indices [-n/2, n/2) on each axis.
  const float inv = 1.0f / static_cast<float>(c.resolution_m);
  const long half = c.voxels / 2;
  std::map<Key, Sums> ref;
  std::size_t finite = 0, outside = 0;
  std::vector<float> in_x, in_y, in_z;
  for (std::size_t i = 0; i < p.x.size(); ++i) {
    if (!std::isfinite(p.x[i]) || !std::isfinite(p.y[i]) || !std::isfinite(p.z[i])) continue;
    ++finite;
    const Key k{static_cast<long>(std::floor(p.x[i] * inv)),
                static_cast<long>(std::floor(p.y[i] * inv)),
                static_cast<long>(std::floor(p.z[i] * inv))};
    if (k[0] < -half || k[0] >= half || k[1] < -half || k[1] >= half || k[2] < -half ||
        k[2] >= half) {
      ++outside;
      continue;
    }
    Sums& s = ref[k];
    s.x += p.x[i];
    s.y += p.y[i];
    s.z += p.z[i];
    ++s.n;
    in_x.push_back(p.x[i]);
    in_y.push_back(p.y[i]);
    in_z.push_back(p.z[i]);
  }
  EXPECT_EQ(r.points, p.x.size());
  EXPECT_EQ(r.non_finite, p.x.size() - finite);
  EXPECT_EQ(r.out_of_grid, outside);
  ASSERT_EQ(r.x.size(), ref.size());
  ASSERT_GT(ref.size(), 5000u);

  std::size_t matched = 0;
  for (std::size_t v = 0; v < r.x.size(); ++v) {
    const Key k{r.voxels[v].x - half, r.voxels[v].y - half, r.voxels[v].z - half};
    const auto it = ref.find(k);
    ASSERT_NE(it, ref.end()) << "voxel " << k[0] << "," << k[1] << "," << k[2]
                             << " is not occupied in the reference";
    const Sums& s = it->second;
    const auto n = static_cast<double>(s.n);
    EXPECT_NEAR(r.x[v], s.x / n, 1e-5);
    EXPECT_NEAR(r.y[v], s.y / n, 1e-5);
    EXPECT_NEAR(r.z[v], s.z / n, 1e-5);
    ++matched;
  }
  EXPECT_EQ(matched, ref.size());

#ifdef SC_HAVE_PCL
  // PCL's VoxelGrid on the same in-grid points: the same voxels, the same means.
  bench::PclVoxelGrid pcl(in_x, in_y, in_z, static_cast<float>(c.resolution_m),
                          bench::PclVoxelGrid::Kind::voxel_grid);
  ASSERT_EQ(pcl.run(), ref.size());
  const std::vector<float> out = pcl.output_xyz();
  // A centroid lies in its voxel, but rounding can put it on the voxel's upper face: look for
  // the reference voxel among the neighbours of the one the centroid falls in.
  std::size_t pcl_matched = 0;
  for (std::size_t v = 0; v < out.size() / 3; ++v) {
    const Key k{static_cast<long>(std::floor(out[3 * v] * inv)),
                static_cast<long>(std::floor(out[3 * v + 1] * inv)),
                static_cast<long>(std::floor(out[3 * v + 2] * inv))};
    bool found = false;
    for (long dx = -1; dx <= 1 && !found; ++dx) {
      for (long dy = -1; dy <= 1 && !found; ++dy) {
        for (long dz = -1; dz <= 1 && !found; ++dz) {
          const auto it = ref.find({k[0] + dx, k[1] + dy, k[2] + dz});
          if (it == ref.end()) continue;
          const double n = static_cast<double>(it->second.n);
          found = std::abs(out[3 * v] - it->second.x / n) < 1e-5 &&
                  std::abs(out[3 * v + 1] - it->second.y / n) < 1e-5 &&
                  std::abs(out[3 * v + 2] - it->second.z / n) < 1e-5;
        }
      }
    }
    pcl_matched += found;
  }
  EXPECT_EQ(pcl_matched, ref.size());
#endif
}

INSTANTIATE_TEST_SUITE_P(PclData, VoxelizeRealFile,
                         ::testing::Values(Case{"table_scene_mug_stereo_textured.pcd", 0.01, 512},
                                           Case{"five_people.pcd", 0.05, 512}),
                         [](const auto& p) {
                           return p.param.file.substr(0, p.param.file.find('_'));
                         });

TEST(Voxelize, ExplicitCornerNamesTheGridsMinimumCorner) {
  // Two points 1 cm apart straddle the boundary at 0.505 of a grid whose corner is 0.005.
  const std::vector<float> x{0.50f, 0.51f}, y{0.0f, 0.0f}, z{0.0f, 0.0f};
  const tools::VoxelizeResult r =
      tools::voxelize(x, y, z, GridConfig{64, 0.01, Origin::at({0.005, -0.3, -0.3})});
  ASSERT_EQ(r.x.size(), 2u);
  EXPECT_EQ(r.voxels[0].x, 49);  // floor((0.50 - 0.005) / 0.01)
  EXPECT_EQ(r.voxels[1].x, 50);
  EXPECT_EQ(r.voxels[0].y, 30);
}

}  // namespace
}  // namespace sc
