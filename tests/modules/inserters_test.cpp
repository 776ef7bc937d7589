// Each inserter against an analytic scene: a plane at a known depth and a box seen by a depth
// camera, a wall scanned by a laser, and a thermal image projected onto voxels with occlusion.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "sensorclouds/core/sensor_cloud.hpp"
#include "sensorclouds/modules/depth_inserter.hpp"
#include "sensorclouds/modules/laser_inserter.hpp"
#include "sensorclouds/modules/mean.hpp"
#include "sensorclouds/modules/points_inserter.hpp"
#include "sensorclouds/modules/range_filter.hpp"
#include "sensorclouds/modules/thermal_projection.hpp"

namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

Eigen::Isometry3d pose(double yaw, double pitch, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()) *
                Eigen::AngleAxisd(pitch, Eigen::Vector3d::UnitX()))
                   .toRotationMatrix();
  T.translation() = t;
  return T;
}

struct Means {
  std::vector<Eigen::Vector3d> points;  // the mean of every active voxel
  std::vector<sc::VoxelIndex> voxels;
};

// A point cloud to `geo` and a temperature image to `thermal`, both frame 1 at time 0.
void submit_points_and_image(sc::Device& geo, const std::vector<float>& x,
                             const std::vector<float>& y, const std::vector<float>& z,
                             sc::Device& thermal, const std::vector<float>& temperature,
                             const sc::PinholeIntrinsics& K) {
  const std::array<sc::FrameColumn, 3> pc = {sc::FrameColumn{"x", sc::FieldType::f32, x.data()},
                                             sc::FrameColumn{"y", sc::FieldType::f32, y.data()},
                                             sc::FrameColumn{"z", sc::FieldType::f32, z.data()}};
  const std::array<sc::FrameColumn, 1> tc = {
      sc::FrameColumn{"temperature", sc::FieldType::f32, temperature.data()}};
  geo.submit({0.0, 1, x.size(), pc});
  thermal.submit({0.0, 1, temperature.size(), tc, K.width, K.height});
}

Means means(const sc::Pipeline& p) {
  Means m;
  p.for_each_active([&](sc::VoxelIndex v) {
    m.voxels.push_back(v);
    m.points.emplace_back(*p.value<float>("x", v), *p.value<float>("y", v),
                          *p.value<float>("z", v));
  });
  return m;
}

// Every mean lies inside its voxel (a mean of points in the voxel).
void expect_inside_voxels(const sc::Grid& g, const Means& m) {
  for (std::size_t i = 0; i < m.points.size(); ++i) {
    const Eigen::Vector3d c = g.center_of(m.voxels[i]);
    EXPECT_LE((m.points[i] - c).cwiseAbs().maxCoeff(), 0.5 * g.resolution_m() + 1e-5);
  }
}

const sc::PinholeIntrinsics kCamera{64, 48, 50.0, 50.0, 31.5, 23.5};

std::array<sc::FrameColumn, 1> depth_columns(const std::vector<float>& depth) {
  return {sc::FrameColumn{"depth", sc::FieldType::f32, depth.data()}};
}

TEST(DepthImageInserter, APlaneAtAKnownDepthLandsOnThePlaneWithEveryValidPixel) {
  const Eigen::Isometry3d T = pose(0.4, -2.2, {0.3, -0.2, 2.5});
  std::vector<float> depth(kCamera.pixel_count(), 2.0f);
  depth[0] = kNaN;
  depth[1] = 0.0f;    // invalid: no return
  depth[2] = 100.0f;  // beyond max_depth
  sc::Device cam("cam", {{"depth", sc::FieldType::f32}}, T);
  cam.set_kind(sc::FrameKind::depth_image).set_intrinsics(kCamera);
  cam.register_inserter(sc::DepthImageInserter(kCamera, 0.1f, 10.0f));
  sc::SensorCloud cloud(256, 0.02, sc::Origin::center());
  cloud.add_devices(cam).complete_device_registration().register_aggregator<sc::Mean>(
      {"x", "y", "z"});
  cloud.build_pipeline();
  const auto cols = depth_columns(depth);
  sc::PointFrame f{0.0, 1, depth.size(), cols, kCamera.width, kCamera.height};
  cam.submit(f);
  cloud.execute_pipeline();
  const sc::InsertCounts& n = cloud.pipeline().inserter_stats()[0].cycle;
  EXPECT_EQ(n.inserted, depth.size() - 3);
  EXPECT_EQ(n.non_finite, 1u);
  EXPECT_EQ(n.not_placed, 2u);
  // The plane z = 2 of the camera, in the world.
  const Eigen::Vector3d normal = T.linear().col(2);
  const double offset = normal.dot(T * Eigen::Vector3d(0, 0, 2.0));
  const Means m = means(cloud.pipeline());
  ASSERT_GT(m.points.size(), 500u);
  for (const auto& p : m.points) EXPECT_NEAR(normal.dot(p), offset, 1e-4);
  expect_inside_voxels(cloud.grid(), m);
  // The corner pixels back-project to the analytic corners of the footprint.
  double xmin = 1e9, xmax = -1e9;
  for (const auto& p : m.points) {
    const Eigen::Vector3d s = T.inverse() * p;
    xmin = std::min(xmin, s.x());
    xmax = std::max(xmax, s.x());
  }
  EXPECT_NEAR(xmin, (0 - 31.5) * 2.0 / 50.0, 0.03);
  EXPECT_NEAR(xmax, (63 - 31.5) * 2.0 / 50.0, 0.03);
}

// Ray/box intersection by slabs, for the analytic depth image.
double ray_box(const Eigen::Vector3d& o, const Eigen::Vector3d& d, const Eigen::Vector3d& lo,
               const Eigen::Vector3d& hi) {
  double t0 = 0.0, t1 = 1e9;
  for (int i = 0; i < 3; ++i) {
    double a = (lo[i] - o[i]) / d[i], b = (hi[i] - o[i]) / d[i];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  return t0 <= t1 ? t0 : -1.0;
}

double box_distance(const Eigen::Vector3d& p, const Eigen::Vector3d& lo,
                    const Eigen::Vector3d& hi) {
  // Distance to the box's surface (inside: to the nearest face).
  const Eigen::Vector3d c = (lo + hi) / 2, h = (hi - lo) / 2;
  const Eigen::Vector3d q = (p - c).cwiseAbs() - h;
  const double outside = q.cwiseMax(0.0).norm();
  return outside > 0 ? outside : -q.maxCoeff();
}

TEST(DepthImageInserter, ABoxSeenFromAboveLandsOnItsSurface) {
  const Eigen::Isometry3d T = pose(0.3, -2.6, {0.0, -1.6, 2.2});  // looking down at the box
  const Eigen::Vector3d lo(-0.4, -0.3, 0.0), hi(0.4, 0.3, 0.5);
  std::vector<float> depth(kCamera.pixel_count(), kNaN);
  std::size_t hits = 0;
  for (std::uint32_t v = 0; v < kCamera.height; ++v)
    for (std::uint32_t u = 0; u < kCamera.width; ++u) {
      const Eigen::Vector3d ray_s((u - kCamera.cx) / kCamera.fx, (v - kCamera.cy) / kCamera.fy, 1);
      const double t = ray_box(T.translation(), T.linear() * ray_s, lo, hi);
      if (t > 0) {
        depth[v * kCamera.width + u] = static_cast<float>(t);  // z = t for a ray with z = 1
        ++hits;
      }
    }
  ASSERT_GT(hits, 200u);
  sc::Device cam("cam", {{"depth", sc::FieldType::f32}}, T);
  cam.register_inserter(sc::DepthImageInserter(kCamera));
  sc::SensorCloud cloud(256, 0.02, sc::Origin::center());
  cloud.add_devices(cam).complete_device_registration().register_aggregator<sc::Mean>(
      {"x", "y", "z"});
  cloud.build_pipeline();
  const auto cols = depth_columns(depth);
  cam.submit({0.0, 1, depth.size(), cols, kCamera.width, kCamera.height});
  cloud.execute_pipeline();
  EXPECT_EQ(cloud.pipeline().inserter_stats()[0].cycle.inserted, hits);
  const Means m = means(cloud.pipeline());
  // A voxel's mean is an average of surface points: within half a voxel diagonal of the surface.
  for (const auto& p : m.points) EXPECT_LT(std::abs(box_distance(p, lo, hi)), 0.02);
  expect_inside_voxels(cloud.grid(), m);
}

TEST(LaserScanInserter, AWallScannedByTheLaserLandsOnTheWall) {
  const sc::LaserGeometry g{-2.0, 0.01, 401, 0.05, 20.0};
  const Eigen::Isometry3d T = pose(0.5, 0.0, {-1.0, 0.5, 0.25});
  std::vector<float> range(g.beams, kNaN);
  std::size_t valid = 0;
  for (std::uint32_t i = 0; i < g.beams; ++i) {
    const double a = g.angle_min_rad + i * g.angle_increment_rad;
    if (std::abs(a) < 1.2) {  // the wall x = 2.5 in the scanner's frame
      range[i] = static_cast<float>(2.5 / std::cos(a));
      ++valid;
    }
  }
  range[200] = 0.01f;  // below range_min: not placed
  --valid;
  sc::Device laser("laser", {{"range", sc::FieldType::f32}}, T);
  laser.set_kind(sc::FrameKind::laser_scan).set_laser(g);
  laser.register_inserter(sc::LaserScanInserter(g));
  sc::SensorCloud cloud(1024, 0.02, sc::Origin::center());
  cloud.add_devices(laser).complete_device_registration().register_aggregator<sc::Mean>(
      {"x", "y", "z"});
  cloud.build_pipeline();
  const std::array<sc::FrameColumn, 1> cols = {
      sc::FrameColumn{"range", sc::FieldType::f32, range.data()}};
  laser.submit({0.0, 1, range.size(), cols, g.beams, 1});
  cloud.execute_pipeline();
  const sc::InsertCounts& n = cloud.pipeline().inserter_stats()[0].cycle;
  EXPECT_EQ(n.inserted, valid);
  EXPECT_EQ(n.not_placed, 1u);
  const Means m = means(cloud.pipeline());
  ASSERT_GT(m.points.size(), 200u);
  for (const auto& p : m.points) {
    const Eigen::Vector3d s = T.inverse() * p;
    EXPECT_NEAR(s.x(), 2.5, 1e-4);
    EXPECT_NEAR(s.z(), 0.0, 1e-4);
    EXPECT_LE(std::abs(s.y()), 2.5 * std::tan(1.2) + 1e-3);
  }
}

// Points of a wall at z = 4 and of a box face at z = 2 in front of it (camera frame), fused by a
// mean; a thermal camera at the origin sees 36.5 C on the box face and 22 C elsewhere.
TEST(ThermalProjection, VisibleVoxelsGetTheirPixelsTemperatureAndHiddenOnesNone) {
  const Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  std::vector<float> x, y, z;
  for (double a = -1.6; a <= 1.6; a += 0.01)
    for (double b = -1.2; b <= 1.2; b += 0.01) {
      x.push_back(static_cast<float>(a));
      y.push_back(static_cast<float>(b));
      z.push_back(4.0f);
    }
  for (double a = -0.4; a <= 0.4; a += 0.005)
    for (double b = -0.3; b <= 0.3; b += 0.005) {
      x.push_back(static_cast<float>(a));
      y.push_back(static_cast<float>(b));
      z.push_back(2.0f);
    }
  const sc::PinholeIntrinsics K{160, 120, 100.0, 100.0, 79.5, 59.5};
  std::vector<float> temperature(K.pixel_count(), 22.0f);
  for (std::uint32_t v = 0; v < K.height; ++v)
    for (std::uint32_t u = 0; u < K.width; ++u) {
      const double rx = (u - K.cx) / K.fx * 2.0, ry = (v - K.cy) / K.fy * 2.0;
      if (std::abs(rx) <= 0.4 && std::abs(ry) <= 0.3) temperature[v * K.width + u] = 36.5f;
    }
  sc::Device geo("geo", sc::xyz_fields(), T);
  geo.register_inserter<sc::PointsInserter>();
  sc::Device thermal("thermal", {{"temperature", sc::FieldType::f32}}, T);
  thermal.set_kind(sc::FrameKind::image).set_intrinsics(K);
  thermal.register_inserter(sc::ThermalProjection{.intrinsics = K});
  sc::SensorCloud cloud(512, 0.025, sc::Origin::center(),
                        sc::PipelineOptions{.block_capacity = 16384, .active_capacity = 131072});
  cloud.add_devices(geo, thermal)
      .complete_device_registration()
      .register_aggregator<sc::Mean>({"x", "y", "z"})
      .register_processor(sc::thermal_filter(36.1f, 37.2f));
  cloud.build_pipeline();
  // The projection runs after the mean that gives it positions, the filter after it.
  const auto steps = cloud.pipeline().steps();
  std::vector<std::string> names;
  for (const auto& s : steps) names.push_back(s.name);
  ASSERT_EQ(names.size(), 4u);
  EXPECT_EQ(names[0], "geo/points");
  EXPECT_EQ(names[1], "mean(x,y,z)");
  EXPECT_EQ(names[2], "thermal/thermal_projection");
  EXPECT_EQ(names[3], "range_filter");

  submit_points_and_image(geo, x, y, z, thermal, temperature, K);
  cloud.execute_pipeline();
  const sc::Pipeline& p = cloud.pipeline();
  std::size_t box = 0, wall_hidden = 0, wall_seen = 0, wrong = 0;
  p.for_each_active([&](sc::VoxelIndex v) {
    const Eigen::Vector3d c(*p.value<float>("x", v), *p.value<float>("y", v),
                            *p.value<float>("z", v));
    const float t = *p.value<float>("temperature", v);
    const std::uint8_t human = *p.value<std::uint8_t>("human", v);
    if (c.z() < 3.0) {  // the box face
      // Its outer rim may sample a wall pixel; the inside must read the box.
      if (std::abs(c.x()) < 0.36 && std::abs(c.y()) < 0.26) {
        ++box;
        wrong += !(t == 36.5f && human == 1);
      }
      return;
    }
    // The wall: a voxel is behind the box when its line of sight crosses the box face.
    const double sx = c.x() / 2.0, sy = c.y() / 2.0;
    if (std::abs(sx) < 0.36 && std::abs(sy) < 0.26) {
      ++wall_hidden;
      wrong += !std::isnan(t) || human != 0;
    } else if (std::abs(sx) > 0.46 || std::abs(sy) > 0.36) {
      if (std::abs(c.x()) < 1.55 && std::abs(c.y()) < 1.15) {
        ++wall_seen;
        wrong += !(t == 22.0f && human == 0);
      }
    }
  });
  EXPECT_GT(box, 300u);
  EXPECT_GT(wall_hidden, 300u);
  EXPECT_GT(wall_seen, 3000u);
  EXPECT_EQ(wrong, 0u);
  const auto& counts = static_cast<const sc::ProjectionNode&>(*thermal.projections()[0]).counts();
  EXPECT_GE(counts.occluded, wall_hidden);
  EXPECT_GT(counts.sampled, box + wall_seen);
}

// Against a brute-force projection: each voxel's footprint is every pixel of the image whose
// centre lies within half a voxel of the voxel's projection on both axes (and at least its own
// pixel), tested pixel by pixel; the nearest depth of each pixel over all footprints; a voxel in
// view is sampled unless it lies behind the nearest depth at its own pixel by more than the
// margin. The voxels lie between 0.2 m (footprints up to 8 x 8 pixels) and 3 m (one pixel), many
// at 0.5 - 1.2 m (two and three pixels), and behind the camera and beside the image; the camera
// sits at the origin, so its frame is the world's and the projection's arithmetic is reproduced
// exactly.
class ThermalProjectionBruteForce : public ::testing::TestWithParam<int> {};

TEST_P(ThermalProjectionBruteForce, EveryVoxelsTemperatureAndTheCountsMatch) {
  const sc::PinholeIntrinsics K{40, 30, 30.0, 30.0, 19.5, 14.5};
  constexpr float kMargin = 0.1f;
  constexpr double kResolution = 0.05;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> lateral(-2.0f, 2.0f), depth(-0.5f, 3.0f);
  std::uniform_real_distribution<float> warmth(20.0f, 40.0f);
  std::vector<float> x, y, z;
  for (int i = 0; i < 6000; ++i) {
    x.push_back(lateral(rng));
    y.push_back(0.75f * lateral(rng));
    z.push_back(depth(rng));
  }
  std::uniform_real_distribution<float> close(0.15f, 0.45f), across(0.0f, 0.25f);
  for (int i = 0; i < 100; ++i) {  // near the camera, in a corner of the view
    z.push_back(close(rng));
    x.push_back((across(rng) - 0.6f) * z.back());
    y.push_back((across(rng) - 0.45f) * z.back());
  }
  std::uniform_real_distribution<float> middle(0.5f, 1.2f), inside(-0.4f, 0.4f);
  for (int i = 0; i < 600; ++i) {  // footprints two and three pixels wide, across the view
    z.push_back(middle(rng));
    x.push_back(inside(rng) * z.back());
    y.push_back(0.75f * inside(rng) * z.back());
  }
  std::vector<float> temperature(K.pixel_count());
  for (float& t : temperature) t = warmth(rng);

  sc::Device geo("geo", sc::xyz_fields());
  geo.register_inserter<sc::PointsInserter>();
  sc::Device thermal("thermal", {{"temperature", sc::FieldType::f32}});
  thermal.set_kind(sc::FrameKind::image).set_intrinsics(K);
  thermal.register_inserter(sc::ThermalProjection{.intrinsics = K, .occlusion_margin_m = kMargin});
  sc::SensorCloud cloud(128, kResolution, sc::Origin::center(),
                        sc::PipelineOptions{.threads = GetParam()});
  cloud.add_devices(geo, thermal)
      .complete_device_registration()
      .register_aggregator<sc::Mean>({"x", "y", "z"});
  cloud.build_pipeline();
  submit_points_and_image(geo, x, y, z, thermal, temperature, K);
  cloud.execute_pipeline();
  const sc::Pipeline& p = cloud.pipeline();

  // The reference, voxel by voxel and pixel by pixel.
  struct Seen {
    sc::VoxelIndex voxel;
    float z;
    int pixel;  // -1: out of view
  };
  std::vector<Seen> voxels;
  std::vector<float> nearest(K.pixel_count(), std::numeric_limits<float>::infinity());
  const auto w = static_cast<int>(K.width), h = static_cast<int>(K.height);
  const auto fx = static_cast<float>(K.fx), fy = static_cast<float>(K.fy);
  const auto cx = static_cast<float>(K.cx), cy = static_cast<float>(K.cy);
  const float half_voxel = static_cast<float>(kResolution) * 0.5f * std::max(fx, fy);
  // Footprints two, three and more than three pixels wide (the projection splats each kind
  // its own way).
  std::size_t two_wide = 0, three_wide = 0, near_ones = 0;
  p.for_each_active([&](sc::VoxelIndex v) {
    const float px = *p.value<float>("x", v), py = *p.value<float>("y", v);
    const float pz = *p.value<float>("z", v);
    Seen s{v, pz, -1};
    if (pz > 0.0f) {
      const float inv_z = 1.0f / pz;
      const float u = std::clamp(fx * px * inv_z + cx, -2.0f, static_cast<float>(w) + 2.0f);
      const float r = std::clamp(fy * py * inv_z + cy, -2.0f, static_cast<float>(h) + 2.0f);
      const int pu = static_cast<int>(std::floor(u + 0.5f));
      const int pv = static_cast<int>(std::floor(r + 0.5f));
      if (pu >= 0 && pv >= 0 && pu < w && pv < h) {
        s.pixel = pv * w + pu;
        const float half = half_voxel * inv_z;
        int covered_columns = 0;
        for (int row = 0; row < h; ++row) {
          for (int col = 0; col < w; ++col) {
            const bool in_u =
                (static_cast<float>(col) >= u - half && static_cast<float>(col) <= u + half) ||
                col == pu;
            const bool in_v =
                (static_cast<float>(row) >= r - half && static_cast<float>(row) <= r + half) ||
                row == pv;
            if (in_u && in_v) {
              nearest[row * w + col] = std::min(nearest[row * w + col], pz);
              covered_columns += row == pv;
            }
          }
        }
        two_wide += covered_columns == 2;
        three_wide += covered_columns == 3;
        near_ones += covered_columns > 3;
      }
    }
    voxels.push_back(s);
  });
  std::size_t sampled = 0, occluded = 0, outside = 0, wrong = 0;
  for (const Seen& s : voxels) {
    const float t = *p.value<float>("temperature", s.voxel);
    if (s.pixel < 0) {
      ++outside;
      wrong += !std::isnan(t);
    } else if (s.z > nearest[static_cast<std::size_t>(s.pixel)] + kMargin) {
      ++occluded;
      wrong += !std::isnan(t);
    } else {
      ++sampled;
      wrong += t != temperature[static_cast<std::size_t>(s.pixel)];
    }
  }
  EXPECT_EQ(wrong, 0u);
  // The scene exercises every case.
  EXPECT_GT(two_wide, 100u);
  EXPECT_GT(three_wide, 50u);
  EXPECT_GT(near_ones, 20u);
  EXPECT_GT(outside, 500u);
  EXPECT_GT(occluded, 500u);
  EXPECT_GT(sampled, 200u);
  const auto& counts = static_cast<const sc::ProjectionNode&>(*thermal.projections()[0]).counts();
  EXPECT_EQ(counts.sampled, sampled);
  EXPECT_EQ(counts.occluded, occluded);
  EXPECT_EQ(counts.outside, outside);
}

INSTANTIATE_TEST_SUITE_P(Threads, ThermalProjectionBruteForce, ::testing::Values(1, 2));

TEST(ThermalProjection, ACycleWithoutAThermalFrameLeavesNoTemperature) {
  const sc::PinholeIntrinsics K{16, 12, 10.0, 10.0, 7.5, 5.5};
  std::vector<float> x = {0.0f}, y = {0.0f}, z = {1.0f}, temperature(K.pixel_count(), 36.5f);
  sc::Device geo("geo", sc::xyz_fields());
  geo.register_inserter<sc::PointsInserter>();
  sc::Device thermal("thermal", {{"temperature", sc::FieldType::f32}});
  thermal.register_inserter(sc::ThermalProjection{.intrinsics = K});
  sc::SensorCloud cloud(64, 0.05, sc::Origin::center());
  cloud.add_devices(geo, thermal)
      .complete_device_registration()
      .register_aggregator<sc::Mean>({"x", "y", "z"});
  cloud.build_pipeline();
  const std::array<sc::FrameColumn, 3> pc = {sc::FrameColumn{"x", sc::FieldType::f32, x.data()},
                                             sc::FrameColumn{"y", sc::FieldType::f32, y.data()},
                                             sc::FrameColumn{"z", sc::FieldType::f32, z.data()}};
  const std::array<sc::FrameColumn, 1> tc = {
      sc::FrameColumn{"temperature", sc::FieldType::f32, temperature.data()}};
  geo.submit({0.0, 1, 1, pc});
  thermal.submit({0.0, 1, temperature.size(), tc, K.width, K.height});
  cloud.execute_pipeline();
  sc::VoxelIndex v;
  ASSERT_TRUE(cloud.grid().voxel_of({0.0f, 0.0f, 1.0f}, v));
  EXPECT_EQ(*cloud.pipeline().value<float>("temperature", v), 36.5f);
  geo.submit({0.1, 2, 1, pc});
  cloud.execute_pipeline();  // no new thermal frame
  EXPECT_TRUE(std::isnan(*cloud.pipeline().value<float>("temperature", v)));
  // A thermal frame of the wrong size is rejected, not read out of bounds.
  geo.submit({0.2, 3, 1, pc});
  thermal.submit({0.2, 2, 5, tc, 5, 1});
  cloud.execute_pipeline();
  EXPECT_EQ(
      static_cast<const sc::ProjectionNode&>(*thermal.projections()[0]).counts().frames_rejected,
      1u);
}

}  // namespace
