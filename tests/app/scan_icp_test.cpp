// The scan with a device marked `pose: icp`: the simulated cell's RGB-D camera, its mount
// 10 cm and 5 degrees off, registered against the world built so far (a survey cloud of the
// empty cell from another viewpoint, and the laser), against the camera's true pose; a world
// that cannot pin the camera down merges none of its frames; the YAML's errors.
#include <fmt/core.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <numbers>
#include <random>
#include <string>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/config_error.hpp"
#include "sensorclouds/app/scan.hpp"
#include "sensorclouds/io/pcd.hpp"
#include "sensorclouds/io/world_file.hpp"
#include "sensorclouds/sim/back_projection.hpp"
#include "sensorclouds/sim/cell.hpp"

namespace sc::app {
namespace {

namespace fs = std::filesystem;
using ::testing::AllOf;
using ::testing::HasSubstr;
constexpr double kDeg = std::numbers::pi / 180.0;

// A camera at `eye` looking at `at` (optical frame: x right, y down, z forward; z up in the
// world).
Eigen::Isometry3d looking_at(const Eigen::Vector3d& eye, const Eigen::Vector3d& at) {
  const Eigen::Vector3d z = (at - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = eye;
  return T;
}

// A survey of the empty cell: a wide depth camera in the corner across the room from the
// RGB-D camera, with the cell camera's noise, its points in world coordinates.
void write_survey(const fs::path& path) {
  const sim::RobotCell cell(robot::ControllerParams{}, false);
  sim::DepthCamera camera = sim::cell_rgbd_depth_camera();
  camera.intrinsics.fx = camera.intrinsics.fy = 320.0;  // 90 degrees across
  camera.T_world_sensor = looking_at({0.5, 2.6, 2.8}, {-1.2, -1.2, 0.0});
  std::mt19937_64 rng(7);
  const sim::DepthImage image = camera.render(cell.static_scene(), rng);
  sim::PointsSoA p;
  sim::back_project(image, camera.intrinsics, p);
  const sim::PointsSoA w = sim::transform_points(camera.T_world_sensor, p);
  io::write_pcd(path, io::PcdCloud::from_xyz(w.x, w.y, w.z), io::PcdEncoding::kBinary);
}

std::string vec(const Eigen::Vector3d& v) {
  return fmt::format("[{:.17g}, {:.17g}, {:.17g}]", v.x(), v.y(), v.z());
}

// The monitor's cell with the survey beside its sensors; `rgbd` is the RGB-D camera's device
// entry's extra keys.
std::string config(const std::string& rgbd, bool survey) {
  return fmt::format(
      R"(name: scan_icp
grid: {{voxels: 256, resolution: 0.025, origin: center}}
options: {{threads: 1, block_capacity: 32768, active_capacity: 262144, rate: 30, seed: 1}}
devices:
  - name: rgbd
    source: {{sim: rgbd}}
{}
    inserters: [{{module: rgbd, points: points_rgbd}}]
  - name: laser
    source: {{sim: laser}}
    inserters: [{{module: laser_scan, points: points_laser}}]
{}aggregators:
  - {{module: mean, fields: [x, y, z]}}
  - {{module: count, fields: [points_rgbd, points_laser{}]}}
robot: {{connection: sim, link_radius: 0.09, tool_length: 0.12, margin: 0.05}}
safety:
  tolerance: 0.06
  sensors: [rgbd, laser{}]
  regions:
    - {{name: arm_zone, kind: protective, cylinder: {{centre: [0, 0], radius: 0.55, z: [0.0, 2.2]}}}}
)",
      rgbd,
      survey ? "  - name: survey\n    source: {pcd: [survey.pcd], rate: 30, loop: true}\n"
               "    inserters: [{module: points, points: points_survey}]\n"
             : "",
      survey ? ", points_survey" : "", survey ? ", survey" : "");
}

class ScanIcp : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(
        fs::temp_directory_path() /
        ("sc_scan_icp_test_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed())));
    fs::create_directories(*dir_);
    write_survey(*dir_ / "survey.pcd");
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static std::unique_ptr<Application> load(const std::string& text) {
    LoadOptions o;
    o.empty_cell = true;
    return Application::load_text(text, "scan_icp.yaml", *dir_, o);
  }
  // The camera's mount 10 cm and 5 degrees off its true pose (direction and axis drawn from
  // `seed`), as a device entry's mount and pose keys.
  static std::string perturbed_mount(const Eigen::Isometry3d& truth, std::uint64_t seed,
                                     const std::string& extra = "") {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n;
    const Eigen::Vector3d u = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    const Eigen::Vector3d axis = Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
    const Eigen::Quaterniond q(Eigen::AngleAxisd(5.0 * kDeg, axis).toRotationMatrix() *
                               truth.linear());
    return fmt::format(
        "    mount: {{position: {}, quaternion: [{:.17g}, {:.17g}, {:.17g}, {:.17g}]}}\n"
        "    pose: icp{}",
        vec(truth.translation() + 0.10 * u), q.w(), q.x(), q.y(), q.z(), extra);
  }

  static fs::path* dir_;
};
fs::path* ScanIcp::dir_ = nullptr;

TEST_F(ScanIcp, AMountOff10cmAnd5DegreesIsRegisteredToTheTruePose) {
  const sim::RobotCell cell(robot::ControllerParams{}, false);
  const Eigen::Isometry3d truth = cell.rgbd_camera().T_world_sensor();
  auto app = load(config(perturbed_mount(truth, 3), true));
  ScanOptions s;
  s.until_s = 0.5;
  const ScanResult r = scan(*app, s);
  ASSERT_EQ(r.registrations.size(), 1u);
  const ScanRegistration& g = r.registrations[0];
  EXPECT_EQ(g.device, "rgbd");
  // The first cycle has no world yet; once the survey and the laser are in, frames register.
  EXPECT_GE(g.rejected, 1u);
  EXPECT_GE(g.merged, 10u);
  EXPECT_EQ(g.merged + g.rejected, r.cycles);
  const safety::PoseError off = safety::pose_error(g.T_world_mount, truth);
  EXPECT_NEAR(off.translation_m, 0.10, 1e-6);
  EXPECT_NEAR(off.rotation_rad, 5.0 * kDeg, 1e-6);
  ASSERT_TRUE(g.T_world_sensor.has_value());
  const safety::PoseError e = safety::pose_error(*g.T_world_sensor, truth);
  EXPECT_LE(e.translation_m, 0.01);
  EXPECT_LE(e.rotation_rad, 0.5 * kDeg);
  RecordProperty("registered_error", fmt::format("{:.1f} mm, {:.3f} deg", e.translation_m * 1e3,
                                                 e.rotation_rad / kDeg));

  // The world file keeps the registered pose, and the monitor's camera sits there, not at the
  // mount the file states.
  ASSERT_EQ(r.world.poses.size(), 1u);
  const fs::path world = *dir_ / "registered.scw";
  io::write_world(world, r.world);
  LoadOptions o;
  o.empty_cell = true;
  o.world = world;
  const auto monitored =
      Application::load_text(config(perturbed_mount(truth, 3), true), "scan_icp.yaml", *dir_, o);
  const Device& cam = *monitored->devices()[0].device;
  EXPECT_EQ(cam.T_world_sensor().matrix(), g.T_world_sensor->matrix());
  EXPECT_FALSE(cam.moving());
  EXPECT_THAT(monitored->describe(), HasSubstr("at the pose the scan registered by ICP"));

  // A world without the camera's pose is refused for a camera marked pose: icp, by name.
  io::WorldFile bare = r.world;
  bare.poses.clear();
  io::write_world(world, bare);
  try {
    Application::load_text(config(perturbed_mount(truth, 3), true), "scan_icp.yaml", *dir_, o);
    ADD_FAILURE() << "a world without the registered pose loaded";
  } catch (const ConfigError& err) {
    EXPECT_THAT(err.what(), AllOf(HasSubstr(world.string() + ": holds no pose for device 'rgbd'"),
                                  HasSubstr("pose: icp")));
  }
}

TEST_F(ScanIcp, ALaserSliceAloneCannotRegisterACameraSoNoFrameIsMerged) {
  // The laser's world is one horizontal slice: it leaves the camera's height and tilt free.
  const sim::RobotCell cell(robot::ControllerParams{}, false);
  auto app = load(config(perturbed_mount(cell.rgbd_camera().T_world_sensor(), 5), false));
  ScanOptions s;
  s.until_s = 0.2;
  const ScanResult r = scan(*app, s);
  ASSERT_EQ(r.registrations.size(), 1u);
  EXPECT_EQ(r.registrations[0].merged, 0u);
  EXPECT_EQ(r.registrations[0].rejected, r.cycles);
  EXPECT_FALSE(r.registrations[0].T_world_sensor.has_value());
}

TEST_F(ScanIcp, ItsOptionsAreRead) {
  const std::string text = config(
      "    pose: icp\n    icp: {fitness: 0.002, max_distance: 0.08, initial_distance: 0.4, "
      "iterations: 30, voxel: 0.1}",
      false);
  auto app = load(text);
  const AppDevice& d = app->devices()[0];
  ASSERT_TRUE(d.icp.has_value());
  EXPECT_DOUBLE_EQ(d.icp->params.max_fitness_m2, 0.002);
  EXPECT_DOUBLE_EQ(d.icp->params.max_correspondence_m, 0.08);
  EXPECT_DOUBLE_EQ(d.icp->params.initial_correspondence_m, 0.4);
  EXPECT_EQ(d.icp->params.max_iterations, 30);
  EXPECT_DOUBLE_EQ(d.icp->voxel_m, 0.1);
  EXPECT_FALSE(app->devices()[1].icp.has_value());
  EXPECT_THAT(app->describe(), HasSubstr("registered by ICP"));
}

TEST_F(ScanIcp, BadPoseEntriesNameTheFileLineAndKey) {
  const auto error_of = [](const std::string& rgbd) -> std::string {
    try {
      load(config(rgbd, false));
    } catch (const ConfigError& e) {
      return e.what();
    }
    return "no error";
  };
  // The rgbd device's extra keys begin on line 7.
  EXPECT_THAT(error_of("    pose: guess"),
              AllOf(HasSubstr("scan_icp.yaml:7:"), HasSubstr("devices[0].pose"),
                    HasSubstr("expected icp")));
  EXPECT_THAT(
      error_of("    icp: {fitness: 0.001}"),
      AllOf(HasSubstr("scan_icp.yaml:7:"), HasSubstr("devices[0].icp"), HasSubstr("pose: icp")));
  EXPECT_THAT(error_of("    pose: icp\n    icp: {fitness: -1}"),
              AllOf(HasSubstr("scan_icp.yaml:8:"), HasSubstr("devices[0].icp.fitness"),
                    HasSubstr("positive")));
  EXPECT_THAT(error_of("    pose: icp\n    icp: {max_distance: 0.1, initial_distance: 0.05}"),
              AllOf(HasSubstr("devices[0].icp.initial_distance"), HasSubstr("max_distance")));
  EXPECT_THAT(error_of("    pose: icp\n    icp: {tolerance: 0.1}"), HasSubstr("devices[0].icp"));
  EXPECT_THAT(error_of("    mount: {link: tool}\n    pose: icp"),
              AllOf(HasSubstr("scan_icp.yaml:8:"), HasSubstr("fixed devices")));
}

TEST_F(ScanIcp, AnImageDeviceCannotBeRegistered) {
  const std::string text = R"(grid: {voxels: 64, resolution: 0.1}
devices:
  - name: thermal
    source: {sim: thermal}
    pose: icp
    inserters: [thermal_projection]
)";
  try {
    load(text);
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_THAT(std::string(e.what()),
                AllOf(HasSubstr("scan_icp.yaml:5:"), HasSubstr("ICP registers points")));
  }
}

}  // namespace
}  // namespace sc::app
