// The fixed-sensor ray caster against Scene::cast on random scenes, pinhole and free rays, with
// moving shapes in front of, around and behind the camera.

#include "sensorclouds/sim/cell_caster.hpp"

#include <gtest/gtest.h>

#include <numbers>
#include <random>

#include "sensorclouds/sim/depth_camera.hpp"
#include "sensorclouds/sim/random.hpp"

namespace sc::sim {
namespace {

Eigen::Vector3d random_point(std::mt19937_64& rng, double half) {
  return {half * (2 * uniform01(rng) - 1), half * (2 * uniform01(rng) - 1),
          half * (2 * uniform01(rng) - 1)};
}

std::vector<Shape> random_static(std::mt19937_64& rng) {
  std::vector<Shape> s;
  s.push_back({Plane{{0, 0, -3}, {0, 0, 1}}, Label::floor});
  for (int i = 0; i < 12; ++i) {
    const Eigen::Vector3d c = random_point(rng, 2.5);
    s.push_back({make_aabb_box(c, c + Eigen::Vector3d::Constant(0.2 + 0.5 * uniform01(rng))),
                 Label::other});
  }
  return s;
}

std::vector<Shape> random_moving(std::mt19937_64& rng) {
  std::vector<Shape> s;
  for (int i = 0; i < 15; ++i) {
    const Eigen::Vector3d a = random_point(rng, 2.5);
    if (i % 3 == 0) {
      s.push_back({Sphere{a, 0.1 + 0.3 * uniform01(rng)}, Label::person});
    } else {
      s.push_back(
          {Capsule{a, a + random_point(rng, 0.8), 0.05 + 0.2 * uniform01(rng)}, Label::robot});
    }
  }
  // One around the camera (at the origin): crosses the camera plane.
  s.push_back({Capsule{{-1, 0.1, -0.5}, {1, 0.2, 0.5}, 0.15}, Label::robot});
  return s;
}

Scene combined(const std::vector<Shape>& fixed, const std::vector<Shape>& moving) {
  std::vector<Shape> all = fixed;
  all.insert(all.end(), moving.begin(), moving.end());
  return Scene(all);
}

TEST(FixedRayCaster, PinholeMatchesAFullCastOfTheCombinedScene) {
  std::mt19937_64 rng(11);
  for (int trial = 0; trial < 4; ++trial) {
    const std::vector<Shape> fixed = random_static(rng);
    DepthCamera camera;
    camera.intrinsics = {160, 120, 100.0, 100.0, 79.5, 59.5};
    camera.T_world_sensor = optical_pose_yaw_pitch({0, 0, 0}, 2.0 * trial, 0.3 * trial - 0.4);
    RayBundle rays;
    rays.origin = camera.T_world_sensor.translation();
    rays.pinhole = RayBundle::Pinhole{camera.intrinsics, camera.T_world_sensor};
    for (int v = 0; v < 120; ++v) {
      for (int u = 0; u < 160; ++u) {
        rays.directions.push_back(camera.pixel_ray_world(u, v).direction);
      }
    }
    const FixedRayCaster caster(Scene(fixed), rays);
    for (int frame = 0; frame < 3; ++frame) {
      const std::vector<Shape> moving = random_moving(rng);
      const Scene scene = combined(fixed, moving);
      std::vector<MovingHit> moved;
      caster.cast_moving({static_cast<ShapeId>(fixed.size()), moving}, moved);
      std::vector<Hit> hits = caster.static_hits();
      for (const MovingHit& m : moved) {
        ASSERT_GE(m.hit.shape_id, static_cast<ShapeId>(fixed.size()));
        hits[m.ray] = m.hit;
      }
      std::size_t moving_pixels = 0;
      for (std::size_t i = 0; i < hits.size(); ++i) {
        const Hit expected = scene.cast(caster.rays().ray(i));
        ASSERT_EQ(hits[i].shape_id, expected.shape_id) << "ray " << i;
        ASSERT_EQ(hits[i].t, expected.t) << "ray " << i;
        ASSERT_EQ(hits[i].label, expected.label);
        moving_pixels += expected.shape_id >= static_cast<ShapeId>(fixed.size());
      }
      EXPECT_EQ(moving_pixels, moved.size());
      EXPECT_GT(moving_pixels, 100U);
    }
  }
}

TEST(FixedRayCaster, FreeRaysMatchAFullCast) {
  std::mt19937_64 rng(12);
  const std::vector<Shape> fixed = random_static(rng);
  RayBundle rays;
  rays.origin = {0.1, -0.2, 0.3};
  for (int i = 0; i < 2000; ++i) {
    rays.directions.push_back(random_point(rng, 1.0).normalized());
  }
  const FixedRayCaster caster(Scene(fixed), rays);
  const std::vector<Shape> moving = random_moving(rng);
  const Scene scene = combined(fixed, moving);
  std::vector<MovingHit> moved;
  caster.cast_moving({static_cast<ShapeId>(fixed.size()), moving}, moved);
  std::vector<Hit> hits = caster.static_hits();
  for (const MovingHit& m : moved) {
    hits[m.ray] = m.hit;
  }
  for (std::size_t i = 0; i < hits.size(); ++i) {
    const Hit expected = scene.cast(caster.rays().ray(i));
    ASSERT_EQ(hits[i].shape_id, expected.shape_id) << "ray " << i;
    ASSERT_EQ(hits[i].t, expected.t) << "ray " << i;
  }
  EXPECT_GT(moved.size(), 50U);
}

TEST(FixedRayCaster, RejectsAPinholeBundleOfTheWrongSize) {
  RayBundle rays;
  rays.pinhole = RayBundle::Pinhole{{4, 4, 2.0, 2.0, 1.5, 1.5}, Eigen::Isometry3d::Identity()};
  rays.directions.assign(15, Eigen::Vector3d::UnitZ());
  EXPECT_THROW(FixedRayCaster(Scene{}, rays), std::invalid_argument);
}

}  // namespace
}  // namespace sc::sim
