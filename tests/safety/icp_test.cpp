// Point-to-plane ICP on the simulated cell: the RGB-D camera registered against the world built
// from an earlier frame of its own and the laser's scan, from starts 10 cm and 5 degrees off in
// several directions, against the camera's true pose; frames that cannot be registered
// rejected; bad points and empty clouds handled.
#include "sensorclouds/safety/icp.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <vector>

#include "sensorclouds/sim/back_projection.hpp"
#include "sensorclouds/sim/cell.hpp"
#include "sensorclouds/sim/cell_clouds.hpp"

namespace sc::safety {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

const sim::RobotCell& empty_cell() {
  static const sim::RobotCell cell(robot::ControllerParams{}, false);
  return cell;
}

// The camera's valid pixels at time t, in its optical frame.
std::vector<Eigen::Vector3f> camera_points(double t, std::uint64_t seed) {
  return sim::camera_points(empty_cell(), t, seed);
}

// The world built so far: the camera's frame at t = 0 at its true pose and the laser's scan,
// thinned to one point per 2.5 cm voxel as the scan's world keeps them.
const IcpTarget& world_target() {
  static const IcpTarget target(voxel_downsample(sim::start_world_points(empty_cell()), 0.025));
  return target;
}

// A later frame (the arm has moved on, the noise is new), thinned to 5 cm voxels; and thinned
// to 10 cm, for the tests of starts that lead nowhere (they run every iteration).
const std::vector<Eigen::Vector3f>& later_frame() {
  static const std::vector<Eigen::Vector3f> source = voxel_downsample(camera_points(0.5, 3), 0.05);
  return source;
}
const std::vector<Eigen::Vector3f>& later_frame_coarse() {
  static const std::vector<Eigen::Vector3f> source = voxel_downsample(camera_points(0.5, 3), 0.10);
  return source;
}

// `truth` moved by translation_m along a random direction and turned by angle_rad about a
// random axis through the sensor.
Eigen::Isometry3d perturbed(const Eigen::Isometry3d& truth, double translation_m, double angle_rad,
                            std::mt19937_64& rng) {
  Eigen::Isometry3d T = truth;
  T.translation() += translation_m * sim::random_unit(rng);
  T.linear() =
      Eigen::AngleAxisd(angle_rad, sim::random_unit(rng)).toRotationMatrix() * truth.linear();
  return T;
}

TEST(Icp, TheTargetsNormalsAreTheSurfacesNormals) {
  // The camera's true depth: its floor points (z = 0) have vertical normals, its points on the
  // walls x = -3 and y = -3 horizontal ones along the wall's axis.
  const sim::RobotCell& cell = empty_cell();
  const sim::RgbdFrame frame = cell.render_rgbd_noiseless(0.0);
  sim::PointsSoA p;
  sim::back_project(frame.depth, cell.rgbd_camera().intrinsics(), p);
  const Eigen::Isometry3d T = cell.rgbd_camera().T_world_sensor();
  std::vector<Eigen::Vector3f> world(p.size());
  for (std::size_t i = 0; i < p.size(); ++i)
    world[i] = (T * Eigen::Vector3d(p.x[i], p.y[i], p.z[i])).cast<float>();
  const IcpTarget target(voxel_downsample(world, 0.025));
  ASSERT_GT(target.size(), 10000u);
  std::size_t floor = 0, floor_ok = 0, wall = 0, wall_ok = 0;
  for (std::size_t i = 0; i < target.size(); ++i) {
    const Eigen::Vector3f& q = target.points()[i];
    const Eigen::Vector3f& n = target.normals()[i];
    EXPECT_NEAR(n.norm(), 1.0f, 1e-4f);
    if (std::abs(q.z()) < 0.002f && q.x() > -2.8f && q.y() > -2.8f) {
      ++floor;
      floor_ok += std::abs(n.z()) > 0.99f;
    }
    if (q.z() > 0.7f && (std::abs(q.x() + 3.0f) < 0.002f || std::abs(q.y() + 3.0f) < 0.002f)) {
      ++wall;
      wall_ok += std::abs(std::abs(q.x() + 3.0f) < 0.002f ? n.x() : n.y()) > 0.99f;
    }
  }
  ASSERT_GT(floor, 1000u);
  ASSERT_GT(wall, 1000u);
  EXPECT_GT(static_cast<double>(floor_ok), 0.98 * static_cast<double>(floor));
  EXPECT_GT(static_cast<double>(wall_ok), 0.98 * static_cast<double>(wall));
}

TEST(Icp, RecoversTheCamerasPoseFrom10cmAnd5DegreesOffInEveryDirection) {
  const Eigen::Isometry3d truth = empty_cell().rgbd_camera().T_world_sensor();
  const IcpParams params;
  std::mt19937_64 rng(17);
  for (int k = 0; k < 8; ++k) {
    const Eigen::Isometry3d start = perturbed(truth, 0.10, 5.0 * kDeg, rng);
    const PoseError off = pose_error(start, truth);
    ASSERT_NEAR(off.translation_m, 0.10, 1e-9);
    ASSERT_NEAR(off.rotation_rad, 5.0 * kDeg, 1e-9);
    const IcpResult r = align(world_target(), later_frame(), start, params);
    const PoseError e = pose_error(r.pose, truth);
    EXPECT_TRUE(r.converged) << k;
    EXPECT_TRUE(r.accepted) << k << ": fitness " << r.fitness;
    EXPECT_LE(r.fitness, params.max_fitness_m2) << k;
    EXPECT_LE(e.translation_m, 0.01) << k;
    EXPECT_LE(e.rotation_rad, 0.5 * kDeg) << k;
    EXPECT_GT(static_cast<double>(r.inliers), 0.5 * static_cast<double>(later_frame().size())) << k;
    RecordProperty("start_" + std::to_string(k), std::to_string(e.translation_m * 1e3) + " mm, " +
                                                     std::to_string(e.rotation_rad / kDeg) +
                                                     " deg, " + std::to_string(r.iterations) +
                                                     " iterations");
  }
}

TEST(Icp, AFrameOneMetreAnd30DegreesOffIsNotAccepted) {
  const Eigen::Isometry3d truth = empty_cell().rgbd_camera().T_world_sensor();
  std::mt19937_64 rng(5);
  for (int k = 0; k < 4; ++k) {
    const Eigen::Isometry3d start = perturbed(truth, 1.0, 30.0 * kDeg, rng);
    const IcpResult r = align(world_target(), later_frame_coarse(), start, {});
    EXPECT_FALSE(r.accepted) << k << ": converged " << r.converged << ", fitness " << r.fitness
                             << ", " << pose_error(r.pose, truth).translation_m << " m off";
  }
}

TEST(Icp, AFrameIsAcceptedOnlyWhereItBelongs) {
  // From 1 m and 5 degrees off some starts find their way back and some do not: whichever
  // are accepted lie at the true pose.
  const Eigen::Isometry3d truth = empty_cell().rgbd_camera().T_world_sensor();
  std::mt19937_64 rng(11);
  int accepted = 0;
  for (int k = 0; k < 6; ++k) {
    const IcpResult r =
        align(world_target(), later_frame_coarse(), perturbed(truth, 1.0, 5.0 * kDeg, rng), {});
    if (!r.accepted) continue;
    ++accepted;
    const PoseError e = pose_error(r.pose, truth);
    EXPECT_LE(e.translation_m, 0.01) << k;
    EXPECT_LE(e.rotation_rad, 0.5 * kDeg) << k;
  }
  // Both kinds of start occur, or the test shows nothing.
  EXPECT_GT(accepted, 0);
  EXPECT_LT(accepted, 6);
}

TEST(Icp, AnUnrelatedCloudIsNotAccepted) {
  // Points scattered through the room's air: no surface of the world lies under them.
  std::mt19937_64 rng(9);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<Eigen::Vector3f> noise(4000);
  for (Eigen::Vector3f& p : noise) p = {u(rng), u(rng), 2.5f + u(rng)};
  const IcpResult r = align(world_target(), noise, empty_cell().rgbd_camera().T_world_sensor(), {});
  EXPECT_FALSE(r.accepted);
}

TEST(Icp, AFloorAloneDoesNotPinThePoseDown) {
  // A plane constrains only three of the six degrees of freedom: not converged.
  std::vector<Eigen::Vector3f> floor;
  for (int i = 0; i < 100; ++i) {
    for (int j = 0; j < 100; ++j)
      floor.emplace_back(0.02f * static_cast<float>(i), 0.02f * static_cast<float>(j), 0.0f);
  }
  const IcpTarget target(floor);
  ASSERT_EQ(target.size(), floor.size());
  Eigen::Isometry3d start = Eigen::Isometry3d::Identity();
  start.translation() = Eigen::Vector3d(0.0, 0.0, 0.03);
  const IcpResult r = align(target, floor, start, {});
  EXPECT_FALSE(r.converged);
  EXPECT_FALSE(r.accepted);
  // It still moved the floor onto the floor.
  EXPECT_NEAR(r.pose.translation().z(), 0.0, 1e-3);
}

TEST(Icp, NonFinitePointsInTheSourceAreSkipped) {
  const Eigen::Isometry3d truth = empty_cell().rgbd_camera().T_world_sensor();
  std::vector<Eigen::Vector3f> source = later_frame();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (std::size_t i = 0; i < source.size(); i += 7) source[i] = {nan, 0.0f, 1.0f};
  for (std::size_t i = 3; i < source.size(); i += 11) source[i] = {0.0f, inf, 1.0f};
  source.insert(source.begin(), Eigen::Vector3f(-inf, nan, inf));
  std::mt19937_64 rng(23);
  const IcpResult r = align(world_target(), source, perturbed(truth, 0.10, 5.0 * kDeg, rng), {});
  EXPECT_TRUE(r.accepted);
  EXPECT_TRUE(std::isfinite(r.fitness));
  EXPECT_TRUE(r.pose.matrix().allFinite());
  EXPECT_LE(pose_error(r.pose, truth).translation_m, 0.01);
}

TEST(Icp, EmptyOrNonFiniteCloudsAreNotConverged) {
  const Eigen::Isometry3d start = empty_cell().rgbd_camera().T_world_sensor();
  const std::vector<Eigen::Vector3f> none;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<Eigen::Vector3f> all_nan(100, Eigen::Vector3f(nan, nan, nan));
  for (const std::vector<Eigen::Vector3f>* source : {&none, &all_nan}) {
    const IcpResult r = align(world_target(), *source, start, {});
    EXPECT_FALSE(r.converged);
    EXPECT_FALSE(r.accepted);
    EXPECT_EQ(r.inliers, 0u);
    EXPECT_TRUE(std::isinf(r.fitness));
    EXPECT_TRUE(r.pose.isApprox(start));
  }
  const IcpTarget empty(none);
  EXPECT_TRUE(empty.empty());
  EXPECT_FALSE(empty.nearest(Eigen::Vector3f::Zero()).has_value());
  const IcpTarget nan_target(all_nan);
  EXPECT_TRUE(nan_target.empty());
  const IcpResult r = align(empty, later_frame(), start, {});
  EXPECT_FALSE(r.converged);
  EXPECT_TRUE(std::isinf(r.fitness));
  EXPECT_TRUE(r.pose.isApprox(start));
  // A non-finite start: no pose to begin from.
  Eigen::Isometry3d bad = start;
  bad.translation().x() = nan;
  EXPECT_FALSE(align(world_target(), later_frame(), bad, {}).converged);
}

TEST(Icp, ALineHasNoNormals) {
  std::vector<Eigen::Vector3f> line;
  for (int i = 0; i < 200; ++i) line.emplace_back(0.01f * static_cast<float>(i), 0.0f, 0.25f);
  EXPECT_TRUE(IcpTarget(line).empty());
}

TEST(Icp, VoxelDownsampleAveragesTheFinitePointsOfEachVoxel) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const std::vector<Eigen::Vector3f> in = {{0.01f, 0.01f, 0.01f},
                                           {nan, 0.0f, 0.0f},
                                           {0.06f, 0.0f, 0.0f},
                                           {0.03f, 0.03f, 0.04f},
                                           {-0.01f, 0.0f, 0.0f}};
  const std::vector<Eigen::Vector3f> out = voxel_downsample(in, 0.05);
  ASSERT_EQ(out.size(), 3u);  // voxels (0, 0, 0), (1, 0, 0), (-1, 0, 0), as first met
  EXPECT_TRUE(out[0].isApprox(Eigen::Vector3f(0.02f, 0.02f, 0.025f)));
  EXPECT_EQ(out[1], in[2]);
  EXPECT_EQ(out[2], in[4]);
  EXPECT_THROW(voxel_downsample(in, 0.0), std::invalid_argument);
}

}  // namespace
}  // namespace sc::safety
