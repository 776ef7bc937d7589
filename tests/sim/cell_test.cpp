// The robot cell's sensors: poses, intrinsics and rates; what each one sees against analytic
// answers; the fast renders against a full ray cast of the whole scene; determinism; noise;
// temperature bands; ground truth queries.

#include "sensorclouds/sim/cell.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <map>
#include <numbers>
#include <set>

#include "sensorclouds/sim/random.hpp"

namespace sc::sim {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

const RobotCell& cell() {
  static const RobotCell instance;
  return instance;
}

// A time in the middle of the person's stand, near the arm; one with the person outside.
double standing_time() {
  return 0.5 * (cell().person().arrive_s() + cell().person().leave_s());
}
constexpr double kPersonOutside = 0.5;
// Times across both cycles: person outside, walking in, standing, walking out; arm picking,
// moving, placing.
const std::vector<double>& sample_times() {
  static const std::vector<double> times = {0.5, 3.1, 4.9, 7.7, 9.9, 12.6, 14.2, 21.0};
  return times;
}

template <class T>
bool same_bytes(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

TEST(RobotCell, ShapeIdsCoverLayoutArmAndPerson) {
  const RobotCell& c = cell();
  EXPECT_EQ(c.shape_count(), c.layout().shapes.size() + Arm::kShapeCount + kBodyPartCount);
  EXPECT_EQ(c.surfaces().size(), c.shape_count());
  const Scene scene = c.scene_at(1.0);
  ASSERT_EQ(scene.size(), c.shape_count());
  int skin = 0;
  for (ShapeId id = 0; id < static_cast<ShapeId>(c.shape_count()); ++id) {
    const Label label = scene.shapes()[static_cast<std::size_t>(id)].label;
    EXPECT_EQ(c.is_arm(id), label == Label::robot) << id;
    EXPECT_EQ(c.is_person(id), label == Label::person) << id;
    skin += c.is_skin(id);
  }
  EXPECT_EQ(skin, 6);
  EXPECT_FALSE(c.is_person(-1));
  EXPECT_FALSE(c.is_person(static_cast<ShapeId>(c.shape_count())));
}

TEST(RobotCell, TemperatureBands) {
  const RobotCell& c = cell();
  for (ShapeId id = 0; id < static_cast<ShapeId>(c.shape_count()); ++id) {
    const float t = c.surfaces()[static_cast<std::size_t>(id)].temperature_c;
    if (id < c.first_arm_id()) {
      EXPECT_GE(t, 21.5f) << id;  // ambient, each surface a little different
      EXPECT_LE(t, 23.0f) << id;
    } else if (c.is_skin(id)) {
      EXPECT_GE(t, 36.2f) << id;
      EXPECT_LE(t, 37.0f) << id;
    } else if (c.is_person(id)) {
      EXPECT_GE(t, 28.0f) << id;
      EXPECT_LE(t, 33.0f) << id;
    } else {
      EXPECT_GE(t, 26.0f) << id;
      EXPECT_LE(t, 50.0f) << id;
      EXPECT_FALSE(t >= 36.1f && t <= 37.2f) << id;
    }
  }
  std::set<float> ambient;
  for (ShapeId id = 0; id < c.first_arm_id(); ++id) {
    ambient.insert(c.surfaces()[static_cast<std::size_t>(id)].temperature_c);
  }
  EXPECT_GT(ambient.size(), 5U);
}

TEST(RobotCell, SensorIntrinsicsPosesAndRates) {
  const RobotCell& c = cell();
  const PinholeIntrinsics& k = c.rgbd_camera().intrinsics();
  EXPECT_EQ(k.width, 640);
  EXPECT_EQ(k.height, 480);
  EXPECT_NEAR(2.0 * std::atan(320.0 / k.fx), 60.0 * kDeg, 1e-9);
  EXPECT_EQ(c.rgbd_camera().rate_hz(), 30.0);
  EXPECT_NEAR(c.rgbd_camera().T_world_sensor().translation().z(), 2.8, 1e-12);
  EXPECT_LT(c.rgbd_camera().T_world_sensor().linear().col(2).z(), -0.5);  // looks down

  const PinholeIntrinsics& th = c.thermal_camera().intrinsics();
  EXPECT_EQ(th.width, 160);
  EXPECT_EQ(th.height, 120);
  EXPECT_NEAR(2.0 * std::atan(80.0 / th.fx), 57.0 * kDeg, 1e-9);
  EXPECT_EQ(c.thermal_camera().rate_hz(), 9.0);
  EXPECT_GT((c.thermal_camera().T_world_sensor().translation() -
             c.rgbd_camera().T_world_sensor().translation())
                .norm(),
            1.0);

  const LaserScannerSpec& l = c.laser_scanner().spec();
  EXPECT_EQ(l.beam_count, 541);
  EXPECT_NEAR((l.beam_count - 1) * l.angle_increment_rad, 270.0 * kDeg, 1e-12);
  EXPECT_NEAR(l.angle_increment_rad, 0.5 * kDeg, 1e-15);
  EXPECT_EQ(c.laser_scanner().rate_hz(), 25.0);
  EXPECT_EQ(l.range_max_m, 10.0);
  EXPECT_EQ(l.range_sigma_m, 0.01);
  const double h = c.laser_scanner().T_world_sensor().translation().z();
  EXPECT_GE(h, 0.2);
  EXPECT_LE(h, 0.3);
  for (int i = 0; i < l.beam_count; i += 20) {  // the scan plane is horizontal
    EXPECT_NEAR(c.laser_scanner().beam_ray_world(i).direction.z(), 0.0, 1e-12);
  }
}

// The beam whose world direction is closest to `world_dir`.
int beam_towards(const LaserScanner& laser, const Eigen::Vector3d& world_dir) {
  int best = 0;
  for (int i = 0; i < laser.spec().beam_count; ++i) {
    if (laser.beam_ray_world(i).direction.dot(world_dir) >
        laser.beam_ray_world(best).direction.dot(world_dir)) {
      best = i;
    }
  }
  return best;
}

// From (2.8, -2.8), along +y the wall y = 3 is 5.8 m away, along -x the wall x = -3 is 5.8 m
// away, and nothing stands in between (the person is outside).
TEST(LaserScanner, EmptyDirectionsHitTheWallsAtTheAnalyticDistance) {
  const RobotCell& c = cell();
  const LaserScan scan = c.render_laser_noiseless(kPersonOutside);
  ASSERT_EQ(scan.size(), 541U);
  EXPECT_NEAR(scan.angle_min_rad, -135.0 * kDeg, 1e-12);
  const Eigen::Vector3d o = c.laser_scanner().T_world_sensor().translation();
  for (const Eigen::Vector3d& dir : {Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(-1, 0, 0)}) {
    const int i = beam_towards(c.laser_scanner(), dir);
    EXPECT_GT(c.laser_scanner().beam_ray_world(i).direction.dot(dir), 1.0 - 1e-12);
    const double expected = dir.y() > 0 ? 3.0 - o.y() : o.x() + 3.0;
    EXPECT_NEAR(scan.range_m[static_cast<std::size_t>(i)], expected, 1e-5);
    EXPECT_EQ(scan.label[static_cast<std::size_t>(i)], Label::wall);
  }
  // Sideways along the near walls, 0.2 m away.
  const int along_x = beam_towards(c.laser_scanner(), Eigen::Vector3d(1, 0, 0));
  EXPECT_NEAR(scan.range_m[static_cast<std::size_t>(along_x)], 3.0 - o.x(), 1e-5);
}

// The beam aimed at the door's centre leaves the cell through the opening: no return.
TEST(LaserScanner, BeamThroughTheDoorHasNoReturn) {
  const RobotCell& c = cell();
  const Door& door = c.layout().door;
  const Eigen::Vector3d o = c.laser_scanner().T_world_sensor().translation();
  const Eigen::Vector3d target(0.5 * (door.x_min_m + door.x_max_m), door.wall_y_m, o.z());
  const int i = beam_towards(c.laser_scanner(), (target - o).normalized());
  const LaserScan scan = c.render_laser_noiseless(kPersonOutside);
  EXPECT_TRUE(std::isnan(scan.range_m[static_cast<std::size_t>(i)]));
  EXPECT_EQ(scan.label[static_cast<std::size_t>(i)], Label::none);
  EXPECT_EQ(scan.shape_id[static_cast<std::size_t>(i)], -1);
}

// While the person stands near the arm, some beams hit their legs; each such return lies on the
// body's surface, and every return lies on the surface its shape id names.
TEST(LaserScanner, SeesThePersonsLegsOnTheirSurface) {
  const RobotCell& c = cell();
  const double t = standing_time();
  const LaserScan scan = c.render_laser_noiseless(t);
  const Scene scene = c.scene_at(t);
  int person_beams = 0;
  for (int i = 0; i < static_cast<int>(scan.size()); ++i) {
    const auto k = static_cast<std::size_t>(i);
    if (std::isnan(scan.range_m[k])) {
      continue;
    }
    const Ray ray = c.laser_scanner().beam_ray_world(i);
    const Eigen::Vector3d p = ray.at(scan.range_m[k]);
    if (c.is_person(scan.shape_id[k])) {
      ++person_beams;
      EXPECT_NEAR(c.distance_to_person(p, t), 0.0, 1e-5);
    }
    const Hit hit = scene.cast(ray);
    EXPECT_EQ(hit.shape_id, scan.shape_id[k]);
    EXPECT_NEAR(hit.t, scan.range_m[k], 1e-5);
  }
  EXPECT_GE(person_beams, 4);  // two legs 15 cm wide, 4.5 m away: about 2 degrees each
}

TEST(LaserScanner, FastScanEqualsAFullRayCastAtManyTimes) {
  const RobotCell& c = cell();
  for (const double t : sample_times()) {
    const LaserScan scan = c.render_laser_noiseless(t);
    const Scene scene = c.scene_at(t);
    for (int i = 0; i < static_cast<int>(scan.size()); ++i) {
      const Hit hit = scene.cast(c.laser_scanner().beam_ray_world(i));
      const auto k = static_cast<std::size_t>(i);
      ASSERT_EQ(scan.shape_id[k], hit.shape_id) << "t " << t << " beam " << i;
      ASSERT_EQ(scan.label[k], hit.label);
      if (hit.hit() && hit.t <= 10.0) {
        ASSERT_EQ(scan.range_m[k], static_cast<float>(hit.t));
      } else {
        ASSERT_TRUE(std::isnan(scan.range_m[k]));
      }
    }
  }
}

TEST(LaserScanner, RangeNoiseHasSigmaOneCentimetre) {
  const RobotCell& c = cell();
  const LaserScan truth = c.render_laser_noiseless(kPersonOutside);
  std::mt19937_64 rng(3);
  double sum = 0.0, sum_sq = 0.0;
  int n = 0;
  for (int frame = 0; frame < 60; ++frame) {
    const LaserScan scan = c.render_laser(kPersonOutside, rng);
    for (std::size_t i = 0; i < scan.size(); ++i) {
      ASSERT_EQ(std::isnan(scan.range_m[i]), std::isnan(truth.range_m[i]));
      if (!std::isnan(truth.range_m[i])) {
        const double e = scan.range_m[i] - truth.range_m[i];
        EXPECT_LE(std::abs(e), 0.0305);  // truncated at 3 sigma (3.04 after rescaling)
        sum += e;
        sum_sq += e * e;
        ++n;
      }
    }
  }
  const double mean = sum / n;
  EXPECT_NEAR(std::sqrt(sum_sq / n - mean * mean), 0.01, 0.0005);
  EXPECT_NEAR(mean, 0.0, 0.0003);
}

// Floor seen from height h: pixel (u, v) has the ray m = ((u - cx)/fx, (v - cy)/fy, 1) in the
// sensor frame; z = -h / (r . m) with r the world up axis in sensor coordinates.
TEST(RgbdCamera, SeesTheFloorAtTheAnalyticDepth) {
  const RobotCell& c = cell();
  const RgbdFrame frame = c.render_rgbd_noiseless(kPersonOutside);
  const Eigen::Isometry3d& T = c.rgbd_camera().T_world_sensor();
  const Eigen::Vector3d r = T.linear().transpose() * Eigen::Vector3d::UnitZ();
  const double h = T.translation().z();
  const PinholeIntrinsics& k = c.rgbd_camera().intrinsics();
  std::size_t floor_pixels = 0;
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const std::size_t i = frame.depth.index(u, v);
      if (frame.depth.label[i] != Label::floor || std::isnan(frame.depth.depth_m[i])) {
        continue;
      }
      const Eigen::Vector3d m((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1.0);
      ASSERT_NEAR(frame.depth.depth_m[i], -h / r.dot(m), 1e-5 * frame.depth.depth_m[i]);
      ++floor_pixels;
    }
  }
  EXPECT_GT(floor_pixels, 50000U);
}

TEST(RgbdCamera, SeesTheRobotThePersonAndTheFurniture) {
  const RobotCell& c = cell();
  const RgbdFrame frame = c.render_rgbd_noiseless(standing_time());
  std::map<Label, std::size_t> count;
  std::size_t skin = 0;
  for (std::size_t i = 0; i < frame.shape_id.size(); ++i) {
    ++count[frame.depth.label[i]];
    skin += c.is_skin(frame.shape_id[i]);
  }
  for (const Label label :
       {Label::floor, Label::wall, Label::table, Label::robot, Label::person, Label::other}) {
    EXPECT_GT(count[label], 2000U) << to_string(label);
  }
  EXPECT_GT(skin, 200U);
  // The person walks through the door in view.
  const RgbdFrame entering = c.render_rgbd_noiseless(c.person().spec().enter_at_s + 1.0);
  std::size_t person = 0;
  for (const Label label : entering.depth.label) {
    person += label == Label::person;
  }
  EXPECT_GT(person, 500U);
}

// The fast render is the DepthCamera's render of the whole scene: same depth bytes, same labels,
// and the shape id of Scene::cast on every pixel.
TEST(RgbdCamera, FastRenderEqualsAFullRayCastAtManyTimes) {
  const RobotCell& c = cell();
  const DepthCamera& camera = c.rgbd_camera().camera();
  for (const double t : sample_times()) {
    const RgbdFrame frame = c.render_rgbd_noiseless(t);
    const Scene scene = c.scene_at(t);
    const DepthImage reference = camera.render_noiseless(scene);
    ASSERT_TRUE(same_bytes(frame.depth.depth_m, reference.depth_m)) << "t = " << t;
    ASSERT_EQ(frame.depth.label, reference.label) << "t = " << t;
    std::size_t moving = 0;
    for (int v = 0; v < frame.height(); ++v) {
      for (int u = 0; u < frame.width(); ++u) {
        const std::size_t i = frame.depth.index(u, v);
        const Hit hit = scene.cast(camera.pixel_ray_world(u, v));
        ASSERT_EQ(frame.shape_id[i], hit.shape_id) << "t " << t << " at " << u << ", " << v;
        moving += hit.shape_id >= c.first_arm_id();
      }
    }
    EXPECT_GT(moving, 1000U) << "t = " << t;
  }
}

TEST(RgbdCamera, NoisyFrameEqualsTheDepthCameraRenderWithTheSameGenerator) {
  const RobotCell& c = cell();
  const double t = standing_time();
  std::mt19937_64 rng_a(77);
  std::mt19937_64 rng_b(77);
  const RgbdFrame frame = c.render_rgbd(t, rng_a);
  const DepthImage reference = c.rgbd_camera().camera().render(c.scene_at(t), rng_b);
  EXPECT_TRUE(same_bytes(frame.depth.depth_m, reference.depth_m));
  EXPECT_EQ(rng_a(), rng_b());  // and the generators advanced alike
  // Noise and dropout: about 2 % of the interior pixels dropped, the rest near the truth.
  const RgbdFrame truth = c.render_rgbd_noiseless(t);
  EXPECT_FALSE(same_bytes(frame.depth.depth_m, truth.depth.depth_m));
  const double kept = static_cast<double>(frame.depth.valid_count()) /
                      static_cast<double>(truth.depth.valid_count());
  EXPECT_NEAR(kept, 0.98, 0.003);
}

TEST(RgbdCamera, ColourIsTheAlbedoOfTheSurfaceHit) {
  const RobotCell& c = cell();
  const RgbdFrame frame = c.render_rgbd_noiseless(standing_time());
  ASSERT_EQ(frame.rgb.size(), 3 * frame.shape_id.size());
  for (std::size_t i = 0; i < frame.shape_id.size(); ++i) {
    const ShapeId id = frame.shape_id[i];
    for (std::size_t ch = 0; ch < 3; ++ch) {
      const float expected = id < 0 ? 0.0f : c.surfaces()[static_cast<std::size_t>(id)].rgb[ch];
      ASSERT_EQ(frame.rgb[3 * i + ch], expected);
    }
  }
}

TEST(RobotCell, SameSeedAndTimeGiveIdenticalBytes) {
  const RobotCell& c = cell();
  const RobotCell other;  // a second cell built the same way
  const double t = 11.3;
  std::mt19937_64 a(5), b(5), d(6);
  const RgbdFrame x = c.render_rgbd(t, a);
  const RgbdFrame y = other.render_rgbd(t, b);
  const RgbdFrame z = c.render_rgbd(t, d);
  EXPECT_TRUE(same_bytes(x.depth.depth_m, y.depth.depth_m));
  EXPECT_TRUE(same_bytes(x.rgb, y.rgb));
  EXPECT_EQ(x.shape_id, y.shape_id);
  EXPECT_EQ(x.depth.label, y.depth.label);
  EXPECT_FALSE(same_bytes(x.depth.depth_m, z.depth.depth_m));
  const ThermalImage tx = c.render_thermal(t, a);
  const ThermalImage ty = other.render_thermal(t, b);
  EXPECT_TRUE(same_bytes(tx.temperature_c, ty.temperature_c));
  EXPECT_EQ(tx.shape_id, ty.shape_id);
  const LaserScan lx = c.render_laser(t, a);
  const LaserScan ly = other.render_laser(t, b);
  EXPECT_TRUE(same_bytes(lx.range_m, ly.range_m));
  EXPECT_EQ(lx.shape_id, ly.shape_id);
}

TEST(ThermalCamera, FastRenderEqualsAFullRayCastAtManyTimes) {
  const RobotCell& c = cell();
  const ThermalCamera& cam = c.thermal_camera();
  for (const double t : sample_times()) {
    const ThermalImage image = c.render_thermal_noiseless(t);
    const Scene scene = c.scene_at(t);
    for (int v = 0; v < image.height; ++v) {
      for (int u = 0; u < image.width; ++u) {
        const std::size_t i = image.index(u, v);
        const Hit hit = scene.cast(cam.pixel_ray_world(u, v));
        ASSERT_EQ(image.shape_id[i], hit.shape_id) << "t " << t << " at " << u << ", " << v;
        ASSERT_EQ(image.label[i], hit.label);
        const float expected =
            hit.hit() ? c.surfaces()[static_cast<std::size_t>(hit.shape_id)].temperature_c : 22.0f;
        ASSERT_EQ(image.temperature_c[i], expected);
      }
    }
  }
}

// With noise, a pixel reads within the 36.1-37.2 C skin band exactly when it sees skin.
TEST(ThermalCamera, SkinPixelsAndOnlySkinPixelsReadWithinTheSkinBand) {
  const RobotCell& c = cell();
  std::mt19937_64 rng(21);
  std::size_t skin = 0, robot = 0;
  for (const double t : {standing_time(), standing_time() + 1.7, c.person().arrive_s() - 0.5}) {
    const ThermalImage image = c.render_thermal(t, rng);
    for (std::size_t i = 0; i < image.temperature_c.size(); ++i) {
      const float temp = image.temperature_c[i];
      const bool in_band = temp >= 36.1f && temp <= 37.2f;
      ASSERT_EQ(in_band, c.is_skin(image.shape_id[i])) << i << ": " << temp;
      skin += c.is_skin(image.shape_id[i]);
      robot += c.is_arm(image.shape_id[i]);
    }
  }
  EXPECT_GT(skin, 60U);
  EXPECT_GT(robot, 100U);
}

TEST(ThermalCamera, NoiseHasSigmaOneTenthOfADegree) {
  const RobotCell& c = cell();
  const ThermalImage truth = c.render_thermal_noiseless(kPersonOutside);
  std::mt19937_64 rng(8);
  double sum = 0.0, sum_sq = 0.0;
  std::size_t n = 0;
  for (int frame = 0; frame < 5; ++frame) {
    const ThermalImage image = c.render_thermal(kPersonOutside, rng);
    for (std::size_t i = 0; i < image.temperature_c.size(); ++i) {
      const double e = image.temperature_c[i] - truth.temperature_c[i];
      sum += e;
      sum_sq += e * e;
      ++n;
    }
  }
  const double mean = sum / static_cast<double>(n);
  EXPECT_NEAR(std::sqrt(sum_sq / static_cast<double>(n) - mean * mean), 0.1, 0.003);
  EXPECT_NEAR(mean, 0.0, 0.002);
}

// A thermal camera looking at a lone sphere reads the ambient temperature around it.
TEST(ThermalCamera, ReadsAmbientWhereNothingIsHit) {
  const Scene empty({{Sphere{{0, 0, 3}, 0.5}, Label::other}});
  ThermalCameraSpec spec;
  spec.noise_sigma_c = 0.0;
  const ThermalCamera camera(spec, empty);
  const std::vector<Surface> surfaces = {{40.0f, {1, 1, 1}}};
  const ThermalImage image = camera.render_noiseless({1, {}}, surfaces);
  EXPECT_EQ(image.temperature_c[image.index(0, 0)], 22.0f);
  EXPECT_EQ(image.label[image.index(0, 0)], Label::none);
  EXPECT_EQ(image.temperature_c[image.index(80, 60)], 40.0f);
  EXPECT_THROW(camera.render_noiseless({1, {}}, {}), std::invalid_argument);
}

// visible_from_thermal against the thermal image itself: the surface point under a pixel is
// visible; the point where the same ray leaves that body part again is hidden behind it.
TEST(RobotCell, VisibleFromThermalAgreesWithTheThermalImage) {
  const RobotCell& c = cell();
  const double t = standing_time();
  const ThermalImage image = c.render_thermal_noiseless(t);
  const Scene scene = c.scene_at(t);
  int visible = 0, hidden = 0;
  for (int v = 0; v < image.height; ++v) {
    for (int u = 0; u < image.width; ++u) {
      const ShapeId id = image.shape_id[image.index(u, v)];
      if (!c.is_person(id) && !c.is_arm(id)) {
        continue;
      }
      const Ray ray = c.thermal_camera().pixel_ray_world(u, v);
      const Hit near = scene.cast(ray);
      const Eigen::Vector3d p = ray.at(near.t);
      EXPECT_TRUE(c.visible_from_thermal(p, t, 1e-3)) << u << ", " << v;
      ++visible;
      Ray inside = ray;
      inside.t_min = near.t + 1e-6;  // starts inside the solid: reports where it leaves
      const auto exit = intersect(scene.shapes()[static_cast<std::size_t>(id)], inside);
      ASSERT_TRUE(exit.has_value());
      if (exit->t > near.t + 0.01) {
        EXPECT_FALSE(c.visible_from_thermal(ray.at(exit->t), t, 1e-3)) << u << ", " << v;
        ++hidden;
      }
    }
  }
  EXPECT_GT(visible, 200);
  EXPECT_GT(hidden, 200);
  // Behind the camera, or outside its field of view: not visible.
  const Eigen::Isometry3d& T = c.thermal_camera().T_world_sensor();
  EXPECT_FALSE(c.visible_from_thermal(T * Eigen::Vector3d(0, 0, -1), t, 1e-3));
  EXPECT_FALSE(c.visible_from_thermal(T * Eigen::Vector3d(3, 0, 1), t, 1e-3));
}

TEST(RobotCell, GroundTruthCapsulesMatchTheScene) {
  const RobotCell& c = cell();
  const double t = 6.2;
  const Scene scene = c.scene_at(t);
  const std::vector<Capsule> person = c.person_capsules(t);
  const std::vector<Capsule> arm = c.arm_capsules(t);
  ASSERT_EQ(person.size(), kBodyPartCount);
  ASSERT_EQ(arm.size(), Arm::kShapeCount);
  for (std::size_t i = 0; i < arm.size(); ++i) {
    const Shape& s = scene.shapes()[static_cast<std::size_t>(c.first_arm_id()) + i];
    const Capsule& k = std::get<Capsule>(s.geometry);
    EXPECT_EQ(k.a, arm[i].a);
    EXPECT_EQ(k.b, arm[i].b);
  }
  // The link frames the arm reports put the flange where the wrist capsule ends.
  EXPECT_LT((c.arm().link_poses(t)[6].translation() - arm[5].b).norm(), 1e-12);
}

}  // namespace
}  // namespace sc::sim
