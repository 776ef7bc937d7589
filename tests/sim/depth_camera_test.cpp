// The depth camera against analytic depth, its noise and invalid-pixel model, determinism, and
// back-projection of hand-made images.

#include "sensorclouds/sim/depth_camera.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <random>

#include "sensorclouds/sim/back_projection.hpp"
#include "sensorclouds/sim/points.hpp"
#include "sensorclouds/sim/random.hpp"

namespace sc::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

PinholeIntrinsics vga() {
  return {640, 480, 525.0, 525.0, 319.5, 239.5};
}

// Identity pose: the optical axis is world +z. A wall facing it at distance_m.
Scene wall_at(double distance_m) {
  return Scene({{Plane{{0, 0, distance_m}, {0, 0, -1}}, Label::wall}});
}

DepthCamera ideal_camera() {
  DepthCamera camera;
  camera.intrinsics = vga();
  camera.noise.axial_sigma_coeff_per_m = 0.0;
  return camera;
}

TEST(DepthCamera, FrontoParallelPlaneGivesItsDistanceOnEveryPixel) {
  const DepthCamera camera = ideal_camera();
  const DepthImage image = camera.render_noiseless(wall_at(2.5));
  ASSERT_EQ(image.depth_m.size(), 640U * 480U);
  for (const float z : image.depth_m) {
    ASSERT_NEAR(z, 2.5, 1e-6);
  }
  for (const Label label : image.label) {
    ASSERT_EQ(label, Label::wall);
  }
  // With sigma = 0 and no dropout, the random path gives the same image.
  std::mt19937_64 rng(1);
  const DepthImage noisy = camera.render(wall_at(2.5), rng);
  EXPECT_EQ(
      std::memcmp(noisy.depth_m.data(), image.depth_m.data(), image.depth_m.size() * sizeof(float)),
      0);
}

// Floor seen from height h: a point z m on pixel (u, v) is z * m, m = ((u-cx)/fx, (v-cy)/fy, 1),
// in the sensor frame; it lies on the floor when h + (R z m).z = 0, so z = -h / (r . m) with
// r = R^T e_z, the world up axis in sensor coordinates.
TEST(DepthCamera, TiltedFloorMatchesTheAnalyticDepth) {
  DepthCamera camera = ideal_camera();
  const double h = 1.7;
  camera.T_world_sensor = optical_pose_yaw_pitch({0.3, -0.2, h}, 20 * kDeg, 35 * kDeg);
  const Scene scene({{Plane{{0, 0, 0}, {0, 0, 1}}, Label::floor}});
  const DepthImage image = camera.render_noiseless(scene);
  const Eigen::Vector3d r = camera.T_world_sensor.linear().transpose() * Eigen::Vector3d::UnitZ();
  const PinholeIntrinsics& k = camera.intrinsics;
  for (int v = 0; v < k.height; v += 7) {
    for (int u = 0; u < k.width; u += 5) {
      const Eigen::Vector3d m((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
      ASSERT_LT(r.dot(m), 0.0);  // 35 deg down with a 49 deg vertical field: all below horizon
      ASSERT_NEAR(image.depth(u, v), -h / r.dot(m), 1e-5 * image.depth(u, v));
    }
  }
}

TEST(DepthCamera, OpticalPoseAxes) {
  // Yaw 0, no pitch: forward is world +x, right is world -y, down is world -z.
  const Eigen::Isometry3d T = optical_pose_yaw_pitch({1, 2, 3}, 0.0, 0.0);
  EXPECT_NEAR((T.linear().col(2) - Eigen::Vector3d::UnitX()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((T.linear().col(0) + Eigen::Vector3d::UnitY()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((T.linear().col(1) + Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((T.translation() - Eigen::Vector3d(1, 2, 3)).norm(), 0.0, 1e-12);
  const Eigen::Isometry3d P = optical_pose_yaw_pitch({0, 0, 0}, 45 * kDeg, 30 * kDeg);
  const Eigen::Vector3d forward(std::cos(30 * kDeg) * std::sqrt(0.5),
                                std::cos(30 * kDeg) * std::sqrt(0.5), -std::sin(30 * kDeg));
  EXPECT_NEAR((P.linear().col(2) - forward).norm(), 0.0, 1e-12);
  EXPECT_NEAR(P.linear().col(0).z(), 0.0, 1e-12);  // no roll
  EXPECT_NEAR(P.linear().determinant(), 1.0, 1e-12);
  EXPECT_NEAR((P.linear().transpose() * P.linear() - Eigen::Matrix3d::Identity()).norm(), 0.0,
              1e-12);
}

TEST(DepthCamera, PixelRayThroughPrincipalPointIsTheOpticalAxis) {
  DepthCamera camera = ideal_camera();
  camera.T_world_sensor = optical_pose_yaw_pitch({0, 0, 1}, 10 * kDeg, 20 * kDeg);
  double z_per_t = 0.0;
  const Ray ray = camera.pixel_ray_world(319.5, 239.5, &z_per_t);
  EXPECT_NEAR((ray.direction - camera.T_world_sensor.linear().col(2)).norm(), 0.0, 1e-12);
  EXPECT_NEAR(z_per_t, 1.0, 1e-12);
  camera.pixel_ray_world(319.5 + 525.0, 239.5, &z_per_t);  // 45 degrees off axis
  EXPECT_NEAR(z_per_t, std::sqrt(0.5), 1e-12);
}

// sigma_z = 1.5e-3 z^2: 1.5 mm at 1 m, 6 mm at 2 m, 13.5 mm at 3 m.
TEST(DepthCamera, NoiseStandardDeviationIsOnePointFiveMillimetresTimesZSquared) {
  DepthCamera camera;
  camera.intrinsics = vga();
  ASSERT_EQ(camera.noise.axial_sigma_coeff_per_m, 1.5e-3);
  std::mt19937_64 rng(42);
  for (const double z_m : {1.0, 2.0, 3.0}) {
    const DepthImage image = camera.render(wall_at(z_m), rng);
    double sum = 0.0;
    double sum_sq = 0.0;
    for (const float z : image.depth_m) {
      sum += z - z_m;
      sum_sq += (z - z_m) * (z - z_m);
    }
    const auto n = static_cast<double>(image.depth_m.size());
    const double mean = sum / n;
    const double sigma = std::sqrt(sum_sq / n - mean * mean);
    const double expected = 1.5e-3 * z_m * z_m;
    EXPECT_NEAR(sigma, expected, 0.1 * expected) << "z = " << z_m;
    EXPECT_NEAR(mean, 0.0, 5.0 * expected / std::sqrt(n)) << "z = " << z_m;
  }
}

TEST(Random, TruncatedNormalSourceStaysInBoundsWithTheTabulatedSd) {
  // sd of N(0, 1) truncated at +-3 is 0.98658 (Johnson, Kotz & Balakrishnan 1994, ch. 13).
  EXPECT_NEAR(truncated_normal_sd(3.0), 0.98658, 1e-5);
  EXPECT_EQ(truncated_normal_sd(std::numeric_limits<double>::infinity()), 1.0);
  std::mt19937_64 rng(9);
  NormalSource normal(3.0);
  double sum_sq = 0.0;
  constexpr int kSamples = 400000;
  for (int i = 0; i < kSamples; ++i) {
    const double n = normal(rng);
    ASSERT_LE(std::abs(n), 3.0);
    sum_sq += n * n;
  }
  EXPECT_NEAR(std::sqrt(sum_sq / kSamples), 0.98658, 0.005);
}

TEST(Random, NormalQuantileInvertsTheNormalCdf) {
  // Phi(x) = erfc(-x / sqrt 2) / 2, computed independently of the rational approximation; its
  // 1.2e-9 relative error in x is about x^2 * 1.2e-9 relative in p (3e-8 at p = 1e-6).
  for (const double p : {1e-9, 1e-6, 0.001, 0.02, 0.02425, 0.1, 0.3, 0.5, 0.7, 0.9, 0.97575, 0.99,
                         0.999999}) {
    const double x = normal_quantile(p);
    EXPECT_NEAR(0.5 * std::erfc(-x / std::sqrt(2.0)), p, 5e-8 * std::min(p, 1.0 - p)) << "p " << p;
  }
  EXPECT_EQ(normal_quantile(0.5), 0.0);
  EXPECT_NEAR(normal_quantile(0.975), 1.959963985, 1e-8);
}

TEST(DepthCamera, NoiseIsTruncatedAndIndependentOfTheNeighbouringPixel) {
  DepthCamera camera;
  camera.intrinsics = vga();
  camera.invalid.dropout_probability = 0.0;
  camera.noise.truncation_sigmas = 2.0;
  std::mt19937_64 rng(3);
  const DepthImage image = camera.render(wall_at(2.0), rng);
  const double sd = 1.5e-3 * 4.0 / truncated_normal_sd(2.0);  // the untruncated normal's sd
  double sum_xy = 0.0, sum_sq = 0.0;
  std::size_t pairs = 0;
  for (std::size_t i = 0; i + 1 < image.depth_m.size(); ++i) {
    const double a = image.depth_m[i] - 2.0, b = image.depth_m[i + 1] - 2.0;
    ASSERT_LE(std::abs(a), 2.0 * sd * (1.0 + 1e-5)) << i;
    sum_xy += a * b;
    sum_sq += a * a;
    ++pairs;
  }
  // Lag-1 correlation of independent samples: sd 1 / sqrt(n), about 0.0018 here.
  EXPECT_NEAR(sum_xy / sum_sq, 0.0, 0.01);
  // Another frame draws other noise.
  const DepthImage next = camera.render(wall_at(2.0), rng);
  std::size_t same = 0;
  for (std::size_t i = 0; i < next.depth_m.size(); ++i) same += next.depth_m[i] == image.depth_m[i];
  EXPECT_LT(same, next.depth_m.size() / 100);
  EXPECT_GT(pairs, 0U);
}

TEST(Random, UniformIsInTheHalfOpenUnitInterval) {
  std::mt19937_64 rng(10);
  double lo = 1.0;
  double hi = 0.0;
  for (int i = 0; i < 100000; ++i) {
    const double u = uniform01(rng);
    lo = std::min(lo, u);
    hi = std::max(hi, u);
  }
  EXPECT_GE(lo, 0.0);
  EXPECT_LT(hi, 1.0);
  EXPECT_LT(lo, 1e-3);
  EXPECT_GT(hi, 1.0 - 1e-3);
}

TEST(DepthCamera, BorderAndRandomDropoutInvalidatePixels) {
  DepthCamera camera = ideal_camera();
  camera.invalid.border_px = 4;
  camera.invalid.dropout_probability = 0.1;
  std::mt19937_64 rng(5);
  const DepthImage image = camera.render(wall_at(2.0), rng);
  std::size_t interior = 0;
  std::size_t interior_valid = 0;
  for (int v = 0; v < image.height; ++v) {
    for (int u = 0; u < image.width; ++u) {
      const bool border = u < 4 || v < 4 || u >= 636 || v >= 476;
      const bool valid = std::isfinite(image.depth(u, v));
      if (border) {
        ASSERT_FALSE(valid) << u << ", " << v;
      } else {
        ++interior;
        interior_valid += valid ? 1 : 0;
      }
      EXPECT_EQ(image.label[image.index(u, v)], Label::wall);  // labels stay ground truth
    }
  }
  EXPECT_EQ(interior, 632U * 472U);
  const double dropped = 1.0 - static_cast<double>(interior_valid) / static_cast<double>(interior);
  EXPECT_NEAR(dropped, 0.1, 0.005);  // binomial sd is 0.0006
  EXPECT_EQ(image.valid_count(), interior_valid);
}

TEST(DepthCamera, RangeLimitsInvalidatePixels) {
  DepthCamera camera = ideal_camera();
  camera.invalid.min_depth_m = 0.5;
  camera.invalid.max_depth_m = 4.0;
  EXPECT_EQ(camera.render_noiseless(wall_at(0.4)).valid_count(), 0U);
  EXPECT_EQ(camera.render_noiseless(wall_at(4.1)).valid_count(), 0U);
  EXPECT_EQ(camera.render_noiseless(wall_at(2.0)).valid_count(), 640U * 480U);
}

// A narrow camera looking at a plane tilted 60 degrees: every ray meets it at about 60 degrees
// from the normal, so a 50 degree limit drops all pixels and a 70 degree limit keeps all.
TEST(DepthCamera, GrazingIncidenceInvalidatesPixels) {
  DepthCamera camera;
  camera.intrinsics = {8, 8, 2000.0, 2000.0, 3.5, 3.5};
  camera.noise.axial_sigma_coeff_per_m = 0.0;
  const Eigen::Vector3d normal(0, std::sin(60 * kDeg), -std::cos(60 * kDeg));
  const Scene scene({{Plane{{0, 0, 2}, normal}, Label::floor}});
  camera.invalid.max_incidence_rad = 50 * kDeg;
  EXPECT_EQ(camera.render_noiseless(scene).valid_count(), 0U);
  camera.invalid.max_incidence_rad = 70 * kDeg;
  EXPECT_EQ(camera.render_noiseless(scene).valid_count(), 64U);
}

TEST(DepthCamera, MissedRaysAreInvalidAndLabelledNone) {
  const DepthCamera camera = ideal_camera();
  const Scene scene({{Sphere{{0, 0, 3}, 0.5}, Label::other}});
  const DepthImage image = camera.render_noiseless(scene);
  EXPECT_FALSE(std::isfinite(image.depth(0, 0)));
  EXPECT_EQ(image.label[image.index(0, 0)], Label::none);
  EXPECT_NEAR(image.depth(320, 240), 2.5, 1e-3);
  EXPECT_EQ(image.label[image.index(320, 240)], Label::other);
}

bool bit_identical(const DepthImage& a, const DepthImage& b) {
  return a.depth_m.size() == b.depth_m.size() &&
         std::memcmp(a.depth_m.data(), b.depth_m.data(), a.depth_m.size() * sizeof(float)) == 0 &&
         a.label == b.label;
}

TEST(DepthCamera, SameSeedIsBitIdenticalAndOtherSeedsDiffer) {
  DepthCamera camera;
  camera.intrinsics = vga();
  camera.invalid.dropout_probability = 0.02;
  const Scene scene = wall_at(2.0);
  std::mt19937_64 rng_a(123);
  std::mt19937_64 rng_b(123);
  std::mt19937_64 rng_c(124);
  const DepthImage a = camera.render(scene, rng_a);
  const DepthImage b = camera.render(scene, rng_b);
  const DepthImage c = camera.render(scene, rng_c);
  EXPECT_TRUE(bit_identical(a, b));
  EXPECT_FALSE(bit_identical(a, c));
  // The generator advances: the next frame differs from the first.
  EXPECT_FALSE(bit_identical(a, camera.render(scene, rng_a)));
}

// 3 x 2 image, fx = 2, fy = 4, cx = 1, cy = 0.5; pixel (1, 0) invalid.
// x = (u - cx) z / fx, y = (v - cy) z / fy.
TEST(BackProjection, SyntheticImageGivesHandComputedPoints) {
  const PinholeIntrinsics k{3, 2, 2.0, 4.0, 1.0, 0.5};
  DepthImage image;
  image.width = 3;
  image.height = 2;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  image.depth_m = {1.0f, nan, 2.0f, 4.0f, 0.5f, 8.0f};
  image.label = {Label::floor,  Label::wall,  Label::table,
                 Label::person, Label::robot, Label::other};
  PointsSoA p_sensor;
  std::vector<Label> labels;
  back_project(image, k, p_sensor, labels);
  ASSERT_EQ(p_sensor.size(), 5U);
  // (u, v, z) -> ((u - 1) z / 2, (v - 0.5) z / 4, z), in raster order.
  const float expected[5][3] = {
      {-0.5f, -0.125f, 1.0f},  // (0, 0, 1)
      {1.0f, -0.25f, 2.0f},    // (2, 0, 2)
      {-2.0f, 0.5f, 4.0f},     // (0, 1, 4)
      {0.0f, 0.0625f, 0.5f},   // (1, 1, 0.5)
      {4.0f, 1.0f, 8.0f},      // (2, 1, 8)
  };
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_FLOAT_EQ(p_sensor.x[i], expected[i][0]) << i;
    EXPECT_FLOAT_EQ(p_sensor.y[i], expected[i][1]) << i;
    EXPECT_FLOAT_EQ(p_sensor.z[i], expected[i][2]) << i;
  }
  EXPECT_EQ(labels, (std::vector<Label>{Label::floor, Label::table, Label::person, Label::robot,
                                        Label::other}));
  PointsSoA without_labels;
  back_project(image, k, without_labels);
  EXPECT_EQ(without_labels.x, p_sensor.x);
}

TEST(BackProjection, RoundTripsARenderedPlane) {
  const DepthCamera camera = ideal_camera();
  PointsSoA p_sensor;
  back_project(camera.render_noiseless(wall_at(3.0)), camera.intrinsics, p_sensor);
  ASSERT_EQ(p_sensor.size(), 640U * 480U);
  // Corner pixel (0, 0): ((0 - 319.5) 3 / 525, (0 - 239.5) 3 / 525, 3).
  EXPECT_NEAR(p_sensor.x[0], -319.5 * 3.0 / 525.0, 1e-5);
  EXPECT_NEAR(p_sensor.y[0], -239.5 * 3.0 / 525.0, 1e-5);
  for (const float z : p_sensor.z) {
    ASSERT_NEAR(z, 3.0, 1e-6);
  }
}

TEST(BackProjection, RejectsMismatchedIntrinsics) {
  DepthImage image;
  image.width = 2;
  image.height = 2;
  image.depth_m.assign(4, 1.0f);
  image.label.assign(4, Label::floor);
  PointsSoA out;
  EXPECT_THROW(back_project(image, PinholeIntrinsics{3, 2, 1, 1, 0, 0}, out),
               std::invalid_argument);
}

TEST(Subsample, RegularStrideIndices) {
  EXPECT_EQ(regular_stride_indices(10, 4), (std::vector<std::size_t>{0, 2, 5, 7}));
  EXPECT_EQ(regular_stride_indices(5, 5), (std::vector<std::size_t>{0, 1, 2, 3, 4}));
  EXPECT_TRUE(regular_stride_indices(5, 0).empty());
  EXPECT_THROW(regular_stride_indices(5, 6), std::invalid_argument);
  const PointsSoA points{
      {0, 1, 2, 3, 4, 5, 6}, {10, 11, 12, 13, 14, 15, 16}, {0, 0, 0, 0, 0, 0, 0}};
  const PointsSoA picked = subsample_regular(points, 3);  // floor(i * 7 / 3) = 0, 2, 4
  EXPECT_EQ(picked.x, (std::vector<float>{0, 2, 4}));
  EXPECT_EQ(picked.y, (std::vector<float>{10, 12, 14}));
  EXPECT_THROW(subsample_regular(points, 8), std::invalid_argument);
}

TEST(Points, TransformAppliesRotationThenTranslation) {
  const Eigen::Isometry3d T_b_a = Eigen::Translation3d(1, 2, 3) *
                                  Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ());
  const PointsSoA p_b = transform_points(T_b_a, PointsSoA{{1}, {0}, {0}});
  ASSERT_EQ(p_b.size(), 1U);
  EXPECT_NEAR(p_b.x[0], 1.0, 1e-6);  // (1, 0, 0) turns to (0, 1, 0), then shifts
  EXPECT_NEAR(p_b.y[0], 3.0, 1e-6);
  EXPECT_NEAR(p_b.z[0], 3.0, 1e-6);
}

}  // namespace
}  // namespace sc::sim
