// Ray/primitive intersections against closed-form answers and brute-force sampling.

#include "sensorclouds/sim/shapes.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

namespace sc::sim {
namespace {

Ray ray_from(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) {
  Ray ray;
  ray.origin = origin;
  ray.direction = direction.normalized();
  return ray;
}

TEST(Plane, HitsAtSignedDistanceOverCosine) {
  const Plane plane{{0, 0, 2}, {0, 0, 1}};
  const auto hit = intersect(plane, ray_from({0, 0, 0}, {0, 0, 1}));
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t, 2.0, 1e-12);
  // At 60 degrees from the normal the path is distance / cos 60 = 4.
  const double a = std::numbers::pi / 3.0;
  const auto slanted = intersect(plane, ray_from({0, 0, 0}, {std::sin(a), 0, std::cos(a)}));
  ASSERT_TRUE(slanted);
  EXPECT_NEAR(slanted->t, 4.0, 1e-12);
}

TEST(Plane, MissesWhenParallelBehindOrBeyondTmax) {
  const Plane plane{{0, 0, 2}, {0, 0, 1}};
  EXPECT_FALSE(intersect(plane, ray_from({0, 0, 0}, {1, 0, 0})));
  EXPECT_FALSE(intersect(plane, ray_from({0, 0, 0}, {0, 0, -1})));
  Ray short_ray = ray_from({0, 0, 0}, {0, 0, 1});
  short_ray.t_max = 1.5;
  EXPECT_FALSE(intersect(plane, short_ray));
}

TEST(Rectangle, HitsInsideItsBoundsOnly) {
  const Rectangle rect({0, 0, 3}, {1, 0, 0}, {0, 1, 0}, 1.0, 0.5);
  EXPECT_TRUE(intersect(rect, ray_from({0.9, 0.4, 0}, {0, 0, 1})));
  EXPECT_FALSE(intersect(rect, ray_from({1.1, 0.0, 0}, {0, 0, 1})));
  EXPECT_FALSE(intersect(rect, ray_from({0.0, 0.6, 0}, {0, 0, 1})));
  const auto hit = intersect(rect, ray_from({0.2, -0.3, 0}, {0, 0, 1}));
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t, 3.0, 1e-12);
  EXPECT_NEAR((hit->normal - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);
}

TEST(Rectangle, OrthonormalisesItsAxes) {
  const Rectangle rect({0, 0, 0}, {2, 0, 0}, {1, 1, 0}, 1.0, 1.0);
  EXPECT_NEAR(rect.axis_u().norm(), 1.0, 1e-12);
  EXPECT_NEAR(rect.axis_v().norm(), 1.0, 1e-12);
  EXPECT_NEAR(rect.axis_u().dot(rect.axis_v()), 0.0, 1e-12);
  EXPECT_NEAR((rect.normal() - Eigen::Vector3d::UnitZ()).norm(), 0.0, 1e-12);
}

TEST(Box, AxisAlignedEntryAndExitDistances) {
  const Box box = make_aabb_box({-1, -1, -1}, {1, 1, 1});
  const auto entry = intersect(box, ray_from({-5, 0.2, 0.3}, {1, 0, 0}));
  ASSERT_TRUE(entry);
  EXPECT_NEAR(entry->t, 4.0, 1e-12);
  EXPECT_NEAR((entry->normal - Eigen::Vector3d(-1, 0, 0)).norm(), 0.0, 1e-12);
  // From inside, the hit is the exit face, with the outward normal.
  const auto exit = intersect(box, ray_from({0, 0, 0.5}, {0, 0, 1}));
  ASSERT_TRUE(exit);
  EXPECT_NEAR(exit->t, 0.5, 1e-12);
  EXPECT_NEAR((exit->normal - Eigen::Vector3d(0, 0, 1)).norm(), 0.0, 1e-12);
  // From (-4, -3.5, -3.5) along (1, 1, 1)/sqrt(3), x reaches -1 after 3 units of travel per
  // axis and y, z after 2.5: the last slab entered (the face hit) is x = -1, at t = 3 sqrt(3).
  const auto diagonal = intersect(box, ray_from({-4, -3.5, -3.5}, {1, 1, 1}));
  ASSERT_TRUE(diagonal);
  EXPECT_NEAR(diagonal->t, 3.0 * std::sqrt(3.0), 1e-12);
  EXPECT_NEAR((diagonal->normal - Eigen::Vector3d(-1, 0, 0)).norm(), 0.0, 1e-12);
}

TEST(Box, MissesBesideAndParallelOutside) {
  const Box box = make_aabb_box({-1, -1, -1}, {1, 1, 1});
  EXPECT_FALSE(intersect(box, ray_from({-5, 1.5, 0}, {1, 0, 0})));
  EXPECT_FALSE(intersect(box, ray_from({-5, 0, 0}, {-1, 0, 0})));
  EXPECT_FALSE(intersect(box, ray_from({-5, 0, 0}, {1, 1, 0})));
  // Parallel to the y and z slabs but inside them: a hit.
  EXPECT_TRUE(intersect(box, ray_from({-5, 0.99, -0.99}, {1, 0, 0})));
}

TEST(Box, OrientedBoxFaceDistance) {
  // A unit cube at (3, 0, 0) turned 45 degrees about z presents the face with normal
  // (-1, 1, 0)/sqrt(2) to a ray along +x at y = 0.2. Points on it satisfy
  // (p - c) . n = 0.5, i.e. -(x - 3) + y = 0.5 sqrt(2), so x = 3 + 0.2 - sqrt(2)/2.
  Box box;
  box.T_world_box = Eigen::Translation3d(3, 0, 0) *
                    Eigen::AngleAxisd(std::numbers::pi / 4.0, Eigen::Vector3d::UnitZ());
  box.half_extents_m = Eigen::Vector3d::Constant(0.5);
  const auto hit = intersect(box, ray_from({0, 0.2, 0}, {1, 0, 0}));
  ASSERT_TRUE(hit);
  EXPECT_NEAR(hit->t, 3.2 - std::sqrt(0.5), 1e-12);
  EXPECT_NEAR((hit->normal - Eigen::Vector3d(-1, 1, 0).normalized()).norm(), 0.0, 1e-12);
  // Along the diagonal the nearest point is the vertical edge at distance sqrt(2)/2.
  const auto edge = intersect(box, ray_from({0, 0, 0}, {1, 0, 0}));
  ASSERT_TRUE(edge);
  EXPECT_NEAR(edge->t, 3.0 - std::sqrt(0.5), 1e-12);
}

TEST(Sphere, EntryAndExit) {
  const Sphere sphere{{0, 0, 5}, 1.0};
  const auto entry = intersect(sphere, ray_from({0, 0, 0}, {0, 0, 1}));
  ASSERT_TRUE(entry);
  EXPECT_NEAR(entry->t, 4.0, 1e-12);
  EXPECT_NEAR((entry->normal - Eigen::Vector3d(0, 0, -1)).norm(), 0.0, 1e-12);
  const auto exit = intersect(sphere, ray_from({0, 0, 5}, {1, 0, 0}));
  ASSERT_TRUE(exit);
  EXPECT_NEAR(exit->t, 1.0, 1e-12);
  // Chord at offset 0.6 from the centre: entry 4 + (1 - sqrt(1 - 0.36)) = 4.2.
  const auto offset = intersect(sphere, ray_from({0.6, 0, 0}, {0, 0, 1}));
  ASSERT_TRUE(offset);
  EXPECT_NEAR(offset->t, 4.2, 1e-12);
  EXPECT_FALSE(intersect(sphere, ray_from({1.01, 0, 0}, {0, 0, 1})));
}

TEST(Capsule, AlongTheAxisHitsTheCap) {
  const Capsule capsule{{0, 0, 0}, {0, 0, 1}, 0.2};
  const auto on_axis = intersect(capsule, ray_from({0, 0, -5}, {0, 0, 1}));
  ASSERT_TRUE(on_axis);
  EXPECT_NEAR(on_axis->t, 4.8, 1e-12);
  // Parallel to the axis at offset 0.1: the cap sphere is met at z = -sqrt(0.2^2 - 0.1^2).
  const auto off_axis = intersect(capsule, ray_from({0.1, 0, -5}, {0, 0, 1}));
  ASSERT_TRUE(off_axis);
  EXPECT_NEAR(off_axis->t, 5.0 - std::sqrt(0.03), 1e-12);
  EXPECT_FALSE(intersect(capsule, ray_from({0.3, 0, -5}, {0, 0, 1})));
}

TEST(Capsule, SideHitAndExitFromInside) {
  const Capsule capsule{{0, 0, 0}, {0, 0, 1}, 0.2};
  const auto side = intersect(capsule, ray_from({-3, 0, 0.5}, {1, 0, 0}));
  ASSERT_TRUE(side);
  EXPECT_NEAR(side->t, 2.8, 1e-12);
  EXPECT_NEAR((side->normal - Eigen::Vector3d(-1, 0, 0)).norm(), 0.0, 1e-12);
  const auto exit = intersect(capsule, ray_from({0, 0, 0.5}, {0, 0, 1}));
  ASSERT_TRUE(exit);
  EXPECT_NEAR(exit->t, 0.7, 1e-12);
}

TEST(Capsule, DegenerateSegmentIsASphere) {
  const Capsule capsule{{1, 2, 3}, {1, 2, 3}, 0.5};
  const Sphere sphere{{1, 2, 3}, 0.5};
  const Ray ray = ray_from({0, 0, 0}, {1, 2, 3});
  const auto a = intersect(capsule, ray);
  const auto b = intersect(sphere, ray);
  ASSERT_TRUE(a && b);
  EXPECT_NEAR(a->t, b->t, 1e-12);
}

double distance_to_segment(const Eigen::Vector3d& p, const Capsule& c) {
  const Eigen::Vector3d ab = c.b - c.a;
  const double s = std::clamp((p - c.a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
  return (p - (c.a + s * ab)).norm();
}

// Reference: march along the ray until the distance to the segment drops below the radius,
// then bisect. Distance to a segment is convex along a line, so the inside is one interval.
struct Sampled {
  bool hit = false;
  double t = 0.0;
  double min_distance = 1e9;
};
Sampled sample_capsule(const Capsule& capsule, const Ray& ray, double t_end) {
  constexpr double kStep = 1e-3;
  Sampled out;
  double previous_t = 0.0;
  for (double t = 0.0; t <= t_end; t += kStep) {
    const double d = distance_to_segment(ray.at(t), capsule);
    out.min_distance = std::min(out.min_distance, d);
    if (d <= capsule.radius_m && !out.hit) {
      double lo = previous_t;
      double hi = t;
      for (int i = 0; i < 60; ++i) {
        const double mid = 0.5 * (lo + hi);
        (distance_to_segment(ray.at(mid), capsule) <= capsule.radius_m ? hi : lo) = mid;
      }
      out.hit = true;
      out.t = hi;
    }
    previous_t = t;
  }
  return out;
}

TEST(Capsule, MatchesBruteForceSampling) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  const Capsule capsule{{0.3, -0.2, 0.1}, {-0.4, 0.5, 1.2}, 0.25};
  int hits = 0;
  int misses = 0;
  for (int trial = 0; trial < 300; ++trial) {
    // Origins on a shell around the capsule, aimed at points near it: a mix of hits and misses.
    const Eigen::Vector3d origin =
        Eigen::Vector3d(unit(rng), unit(rng), unit(rng)).normalized() * 3.0;
    const Eigen::Vector3d target =
        0.5 * (capsule.a + capsule.b) + Eigen::Vector3d(unit(rng), unit(rng), unit(rng)) * 0.6;
    const Ray ray = ray_from(origin, target - origin);
    const Sampled reference = sample_capsule(capsule, ray, 6.0);
    // Skip near-tangent rays, where a sampled reference cannot be trusted.
    if (std::abs(reference.min_distance - capsule.radius_m) < 2e-3) {
      continue;
    }
    const auto hit = intersect(capsule, ray);
    ASSERT_EQ(hit.has_value(), reference.hit) << "trial " << trial;
    if (!hit) {
      ++misses;
      continue;
    }
    ++hits;
    EXPECT_NEAR(hit->t, reference.t, 1e-9) << "trial " << trial;
    EXPECT_NEAR(hit->normal.norm(), 1.0, 1e-9);
    EXPECT_LT(hit->normal.dot(ray.direction), 0.0);  // outward normal faces the incoming ray
  }
  EXPECT_GT(hits, 50);
  EXPECT_GT(misses, 50);
}

TEST(Bounds, ContainEveryHitPoint) {
  Box box;
  box.T_world_box = Eigen::Translation3d(0.5, 0, 0.2) *
                    Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized());
  box.half_extents_m = {0.3, 0.2, 0.1};
  const std::vector<Shape> shapes = {
      {box, Label::table},
      {Capsule{{0, 0, 0}, {0.3, 0.4, 0.5}, 0.1}, Label::person},
      {Sphere{{0.1, 0.2, 0.3}, 0.2}, Label::other},
      {Rectangle({0, 0, 0}, {1, 1, 0}, {0, 0, 1}, 0.4, 0.3), Label::wall},
  };
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  for (const Shape& shape : shapes) {
    const Aabb box_bounds = bounds(shape).value();
    int hits = 0;
    for (int i = 0; i < 2000; ++i) {
      const Eigen::Vector3d origin = Eigen::Vector3d(unit(rng), unit(rng), unit(rng)) * 3.0;
      const Eigen::Vector3d target = Eigen::Vector3d(unit(rng), unit(rng), unit(rng)) * 0.5;
      const Ray ray = ray_from(origin, target - origin);
      if (const auto hit = intersect(shape, ray)) {
        ++hits;
        const Eigen::Vector3d p = ray.at(hit->t);
        EXPECT_TRUE((p.array() >= box_bounds.lo.array() - 1e-9).all() &&
                    (p.array() <= box_bounds.hi.array() + 1e-9).all());
      }
    }
    EXPECT_GT(hits, 50) << to_string(shape.label);
  }
  EXPECT_FALSE(bounds(Shape{Plane{}, Label::floor}));
}

}  // namespace
}  // namespace sc::sim
