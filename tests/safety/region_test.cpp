#include "sensorclouds/safety/region.hpp"

#include <gtest/gtest.h>

#include <random>

namespace sc::safety {
namespace {

TEST(Region, ABoxGrownByAMarginHoldsThePointsWithinThatDistanceOfIt) {
  const RegionShape box = Box{{0, 0, 0}, {1, 2, 3}};
  const PlacedRegion plain(box, Eigen::Isometry3d::Identity(), 0.0);
  EXPECT_TRUE(plain.contains({0.5, 1.0, 1.5}));
  EXPECT_TRUE(plain.contains({1.0, 2.0, 3.0}));
  EXPECT_FALSE(plain.contains({1.01, 1.0, 1.0}));
  const PlacedRegion grown(box, Eigen::Isometry3d::Identity(), 0.1);
  EXPECT_TRUE(grown.contains({1.09, 1.0, 1.0}));
  EXPECT_FALSE(grown.contains({1.11, 1.0, 1.0}));
  // Near a corner the grown box is rounded: (1.08, 2.08, 3.0) is 0.113 m from the corner.
  EXPECT_FALSE(grown.contains({1.08, 2.08, 3.0}));
  EXPECT_TRUE(grown.contains({1.07, 2.07, 3.0}));
}

TEST(Region, ShapesAgreeWithTheirDistanceFunctionsOnRandomPoints) {
  // Each shape against a brute-force distance: the minimum over a dense sampling of its solid.
  const Cylinder cyl{{0.2, -0.1}, 0.3, 0.0, 1.0};
  const Capsule cap{{0, 0, 0}, {0.5, 0.5, 0.2}, 0.15};
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.rotate(Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()));
  T.pretranslate(Eigen::Vector3d(0.4, 0.1, -0.2));
  const RegionShape s_cyl = cyl, s_cap = cap;
  const PlacedRegion p_cyl(s_cyl, T, 0.05), p_cap(s_cap, T, 0.05);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.5);
  int inside_cyl = 0, inside_cap = 0;
  for (int i = 0; i < 4000; ++i) {
    const Eigen::Vector3d p_world(u(rng), u(rng), u(rng));
    const Eigen::Vector3d p = T.inverse() * p_world;
    // Cylinder: distance to the solid by its radial and axial excess.
    const double r = (p.head<2>() - cyl.centre_m).norm();
    const double dr = std::max(0.0, r - cyl.radius_m);
    const double dz = std::max({0.0, cyl.z_min_m - p.z(), p.z() - cyl.z_max_m});
    const double d_cyl = std::hypot(dr, dz);
    // Capsule: sampled along the segment.
    double d_seg = 1e9;
    for (int k = 0; k <= 2000; ++k) {
      const double t = k / 2000.0;
      d_seg = std::min(d_seg, (p - (cap.a_m + t * (cap.b_m - cap.a_m))).norm());
    }
    const double d_cap = d_seg - cap.radius_m;
    if (std::abs(d_cyl - 0.05) > 1e-6) {
      EXPECT_EQ(p_cyl.contains(p_world), d_cyl <= 0.05) << p_world.transpose();
      inside_cyl += d_cyl <= 0.05;
    }
    if (std::abs(d_cap - 0.05) > 1e-4) {
      EXPECT_EQ(p_cap.contains(p_world), d_cap <= 0.05) << p_world.transpose();
      inside_cap += d_cap <= 0.05;
    }
  }
  EXPECT_GT(inside_cyl, 20);  // the sample reached inside both
  EXPECT_GT(inside_cap, 5);
}

TEST(Region, BoundsHoldTheWholeRegion) {
  const RegionShape cap = Capsule{{0, 0, 0}, {1, 0, 0}, 0.2};
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.rotate(Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()));
  const PlacedRegion r(cap, T, 0.1);
  const Box b = r.bounds();
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 2.0);
  for (int i = 0; i < 20000; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    if (!r.contains(p)) continue;
    EXPECT_TRUE((p.array() >= b.min_m.array()).all() && (p.array() <= b.max_m.array()).all());
  }
}

std::string error_of(const RegionSpec& s) {
  try {
    validate(s);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "valid";
}

TEST(Region, AMalformedRegionIsRefusedWithItsNameAndTheProblem) {
  RegionSpec s;
  s.name = "door";
  s.shape = Box{{0, 0, 0}, {1, 1, 1}};
  EXPECT_EQ(error_of(s), "valid");
  s.shape = Box{{0, 0, 0}, {1, -1, 1}};
  EXPECT_EQ(error_of(s), "region 'door': box min must be below max on every axis");
  s.shape = Cylinder{{0, 0}, 0.0, 0, 1};
  EXPECT_EQ(error_of(s), "region 'door': cylinder radius must be > 0");
  s.shape = Capsule{{0, 0, 0}, {std::nan(""), 0, 0}, 0.1};
  EXPECT_EQ(error_of(s), "region 'door': capsule numbers must be finite");
  s.shape = Box{{0, 0, 0}, {1, 1, 1}};
  s.k = 3;
  s.n = 2;
  EXPECT_EQ(error_of(s), "region 'door': k must be in [1, n]");
  s.k = 1;
  s.density.min_points = 0;
  EXPECT_EQ(error_of(s), "region 'door': min_points must be at least 1");
}

}  // namespace
}  // namespace sc::safety
