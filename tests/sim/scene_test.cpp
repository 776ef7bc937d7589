// Scene queries: nearest hit, the BVH and the per-tile candidate lists against brute force.

#include "sensorclouds/sim/scene.hpp"

#include <gtest/gtest.h>

#include <random>

#include "sensorclouds/sim/bench_scene.hpp"
#include "sensorclouds/sim/frustum.hpp"

namespace sc::sim {
namespace {

Ray ray_from(const Eigen::Vector3d& origin, const Eigen::Vector3d& direction) {
  Ray ray;
  ray.origin = origin;
  ray.direction = direction.normalized();
  return ray;
}

TEST(Scene, ReturnsTheNearestShapeWithItsLabelAndId) {
  Scene scene;
  const ShapeId far = scene.add({Sphere{{0, 0, 10}, 1.0}, Label::wall});
  const ShapeId near = scene.add({make_aabb_box({-1, -1, 4}, {1, 1, 5}), Label::table});
  scene.add({Plane{{0, 0, 20}, {0, 0, -1}}, Label::ceiling});
  const Hit hit = scene.cast(ray_from({0, 0, 0}, {0, 0, 1}));
  ASSERT_TRUE(hit);
  EXPECT_EQ(hit.shape_id, near);
  EXPECT_EQ(hit.label, Label::table);
  EXPECT_NEAR(hit.t, 4.0, 1e-12);
  const Hit beside = scene.cast(ray_from({0, 0.5, 0}, {0, 0.05, 1}));
  EXPECT_EQ(beside.shape_id, near);
  EXPECT_EQ(far, 0);
}

TEST(Scene, MissReportsNoneAndTmax) {
  Scene scene({{Sphere{{0, 0, 10}, 1.0}, Label::other}});
  Ray ray = ray_from({0, 0, 0}, {1, 0, 0});
  ray.t_max = 50.0;
  const Hit miss = scene.cast(ray);
  EXPECT_FALSE(miss);
  EXPECT_EQ(miss.label, Label::none);
  EXPECT_EQ(miss.shape_id, -1);
  EXPECT_EQ(miss.t, 50.0);
  EXPECT_FALSE(Scene().cast(ray));
}

TEST(Scene, SetMovesAShape) {
  Scene scene;
  const ShapeId id = scene.add({Sphere{{0, 0, 10}, 1.0}, Label::person});
  const Ray ray = ray_from({0, 0, 0}, {0, 0, 1});
  EXPECT_NEAR(scene.cast(ray).t, 9.0, 1e-12);
  scene.set(id, {Sphere{{0, 0, 6}, 1.0}, Label::person});
  EXPECT_NEAR(scene.cast(ray).t, 5.0, 1e-12);
  EXPECT_THROW(scene.set(7, {Sphere{}, Label::other}), std::out_of_range);
}

// Random rays from inside the bench cell: the accelerated cast must agree with testing every
// shape, in both the hit shape and the distance.
TEST(Scene, BvhCastMatchesBruteForceOnTheBenchScene) {
  const Scene scene = make_bench_scene();
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> xy(-2.9, 2.9);
  std::uniform_real_distribution<double> z(0.05, 2.9);
  std::uniform_real_distribution<double> unit(-1.0, 1.0);
  int compact_hits = 0;
  for (int i = 0; i < 20000; ++i) {
    const Ray ray = ray_from({xy(rng), xy(rng), z(rng)}, {unit(rng), unit(rng), unit(rng)});
    const Hit fast = scene.cast(ray);
    const Hit reference = scene.cast_brute_force(ray);
    ASSERT_EQ(fast.shape_id, reference.shape_id) << "ray " << i;
    ASSERT_EQ(fast.t, reference.t) << "ray " << i;
    ASSERT_TRUE(fast.hit()) << "the closed cell lets no ray escape";
    if (fast.label == Label::table || fast.label == Label::person) {
      ++compact_hits;
    }
  }
  EXPECT_GT(compact_hits, 100);
}

TEST(Frustum, RejectsBoxesOutsideAndKeepsBoxesInside) {
  const Frustum frustum =
      frustum_through({0, 0, 0}, {Eigen::Vector3d(-1, -1, 5), Eigen::Vector3d(1, -1, 5),
                                  Eigen::Vector3d(1, 1, 5), Eigen::Vector3d(-1, 1, 5)});
  const auto box = [](const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
    return Aabb{lo, hi};
  };
  EXPECT_TRUE(may_intersect(frustum, box({-0.1, -0.1, 4.9}, {0.1, 0.1, 5.1})));
  EXPECT_TRUE(may_intersect(frustum, box({0.9, 0.9, 4.0}, {3.0, 3.0, 6.0})));  // straddles
  EXPECT_FALSE(may_intersect(frustum, box({2.0, -0.1, 4.9}, {2.2, 0.1, 5.1})));
  EXPECT_FALSE(may_intersect(frustum, box({-0.1, -0.1, -5.1}, {0.1, 0.1, -4.9})));  // behind
  EXPECT_FALSE(may_intersect(frustum, Aabb{}));
}

// Every pixel of the bench camera: casting against the tile's candidate list (what the camera
// does) must equal the brute-force nearest hit.
TEST(Scene, TileCandidatesMatchBruteForceForEveryBenchPixel) {
  const Scene scene = make_bench_scene();
  DepthCamera camera = make_bench_camera();
  camera.invalid = InvalidPixels{};  // keep every pixel so that all are compared
  const DepthImage image = camera.render_noiseless(scene);
  for (int v = 0; v < image.height; ++v) {
    for (int u = 0; u < image.width; ++u) {
      double z_per_t = 0.0;
      const Hit reference = scene.cast_brute_force(camera.pixel_ray_world(u, v, &z_per_t));
      ASSERT_TRUE(reference.hit());
      ASSERT_EQ(image.label[image.index(u, v)], reference.label) << u << ", " << v;
      ASSERT_NEAR(image.depth(u, v), reference.t * z_per_t, 1e-5) << u << ", " << v;
    }
  }
}

}  // namespace
}  // namespace sc::sim
