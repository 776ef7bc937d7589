#include "sensorclouds/cli/bench_icp.hpp"

#include <fmt/core.h>

#include <array>
#include <chrono>
#include <cmath>
#include <numbers>
#include <random>
#include <stdexcept>
#include <string>

#include "sensorclouds/cli/bench_stats.hpp"
#include "sensorclouds/safety/icp.hpp"
#include "sensorclouds/sim/cell.hpp"
#include "sensorclouds/sim/cell_clouds.hpp"
#if SC_HAVE_PCL_PEER
#include "pcl_peer.hpp"
#endif

namespace sc::cli {
namespace {

using Clock = std::chrono::steady_clock;
constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kStartOffsetM = 0.10;
constexpr double kStartAngleRad = 5.0 * kDeg;
constexpr double kWorldVoxelM = 0.025;  // the world's points: one per voxel, as the scan keeps
constexpr double kSourceVoxelM = 0.05;  // the frame registered, thinned

double us_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
}

// The world so far, thinned to one point per voxel as the scan keeps them.
std::vector<Eigen::Vector3f> world_points(const sim::RobotCell& cell) {
  return safety::voxel_downsample(sim::start_world_points(cell), kWorldVoxelM);
}

// Errors of one method over the starts.
struct Errors {
  std::vector<double> us, translation_mm, rotation_deg;
  int converged = 0;

  void add(double time_us, const Eigen::Isometry3d& found, const Eigen::Isometry3d& truth,
           bool ok) {
    const safety::PoseError e = safety::pose_error(found, truth);
    us.push_back(time_us);
    translation_mm.push_back(e.translation_m * 1e3);
    rotation_deg.push_back(e.rotation_rad / kDeg);
    converged += ok ? 1 : 0;
  }
  void report(WorkloadResult& r, const std::string& who) const {
    const Summary t = summarize(translation_mm), a = summarize(rotation_deg);
    r.numbers.push_back({who + "_translation_error_median_mm", t.median});
    r.numbers.push_back({who + "_translation_error_max_mm", t.max});
    r.numbers.push_back({who + "_rotation_error_median_deg", a.median});
    r.numbers.push_back({who + "_rotation_error_max_deg", a.max});
    r.numbers.push_back({who + "_converged", converged});
  }
};

#if SC_HAVE_PCL_PEER
std::vector<float> flat(std::span<const Eigen::Vector3f> points) {
  std::vector<float> out;
  out.reserve(3 * points.size());
  for (const Eigen::Vector3f& p : points) out.insert(out.end(), {p.x(), p.y(), p.z()});
  return out;
}

std::array<double, 16> to_array(const Eigen::Isometry3d& T) {
  std::array<double, 16> a{};
  Eigen::Map<Eigen::Matrix4d>(a.data()) = T.matrix();  // column-major, as the peer takes it
  return a;
}

Eigen::Isometry3d from_array(const std::array<double, 16>& a) {
  Eigen::Isometry3d T;
  T.matrix() = Eigen::Map<const Eigen::Matrix4d>(a.data());
  // PCL computes in float: make the rotation a rotation again before measuring its error.
  T.linear() = Eigen::Quaterniond(T.linear()).normalized().toRotationMatrix();
  T.makeAffine();
  return T;
}
#endif

}  // namespace

WorkloadResult icp_workload(int reps, Progress& progress, std::vector<TargetCheck>& targets) {
#if !SC_HAVE_PCL_PEER
  (void)reps;
  (void)progress;
  (void)targets;
  throw std::runtime_error(
      "icp: PCL's IterativeClosestPointWithNormals is not in this build (PCL's registration "
      "component was not found when it was configured); the race cannot run");
#else
  progress.task("icp: rendering the simulated cell's RGB-D camera and laser");
  const sim::RobotCell cell(robot::ControllerParams{}, false);
  const Eigen::Isometry3d truth = cell.rgbd_camera().T_world_sensor();
  const std::vector<Eigen::Vector3f> world = world_points(cell);
  const std::vector<Eigen::Vector3f> source =
      safety::voxel_downsample(sim::camera_points(cell, 0.5, 3), kSourceVoxelM);

  const auto t0 = Clock::now();
  const safety::IcpTarget target(world);
  const double target_us = us_since(t0);

  std::mt19937_64 rng(17);
  std::vector<Eigen::Isometry3d> starts;
  for (int k = 0; k < reps + 1; ++k) {  // the first is the warm-up
    Eigen::Isometry3d T = truth;
    T.translation() += kStartOffsetM * sim::random_unit(rng);
    T.linear() =
        Eigen::AngleAxisd(kStartAngleRad, sim::random_unit(rng)).toRotationMatrix() * truth.linear();
    starts.push_back(T);
  }

  const safety::IcpParams params;
  progress.task(fmt::format("icp: SensorClouds point-to-plane ICP, {} starts", reps));
  Errors ours;
  std::vector<double> iterations;
  int accepted = 0;
  for (int k = 0; k <= reps; ++k) {
    const auto s0 = Clock::now();
    const safety::IcpResult r =
        safety::align(target, source, starts[static_cast<std::size_t>(k)], params);
    const double us = us_since(s0);
    if (k == 0) continue;
    ours.add(us, r.pose, truth, r.converged);
    iterations.push_back(r.iterations);
    accepted += r.accepted ? 1 : 0;
    progress.advance(kIcpStartEstimateS / 3.0);
  }

  // PCL on the same target (our points and normals), source and starts. Its correspondence
  // distance is fixed: once at our coarse distance, and coarse then our final distance (two
  // aligns, the second from the first's result), the nearest it comes to our schedule.
  const std::vector<float> target_xyz = flat(target.points()), normals_xyz = flat(target.normals());
  const std::vector<float> source_xyz = flat(source);
  bench::PclIcpWithNormals pcl(target_xyz, normals_xyz, source_xyz);
  bench::PclIcpWithNormals::Params coarse;
  coarse.max_iterations = params.max_iterations;
  coarse.max_correspondence_m = params.initial_correspondence_m;
  coarse.translation_epsilon_m = params.translation_epsilon_m;
  coarse.rotation_epsilon_rad = params.rotation_epsilon_rad;
  bench::PclIcpWithNormals::Params fine = coarse;
  fine.max_correspondence_m = params.max_correspondence_m;
  progress.task(fmt::format("icp: PCL IterativeClosestPointWithNormals, {} starts", reps));
  Errors pcl_coarse, pcl_two;
  for (int k = 0; k <= reps; ++k) {
    const std::array<double, 16> start = to_array(starts[static_cast<std::size_t>(k)]);
    const auto s0 = Clock::now();
    const bench::PclIcpWithNormals::Result a = pcl.align(start, coarse);
    const double us_coarse = us_since(s0);
    const auto s1 = Clock::now();
    const bench::PclIcpWithNormals::Result b = pcl.align(a.T_world_sensor, fine);
    const double us_fine = us_since(s1);
    if (k == 0) continue;
    pcl_coarse.add(us_coarse, from_array(a.T_world_sensor), truth, a.converged);
    pcl_two.add(us_coarse + us_fine, from_array(b.T_world_sensor), truth, b.converged);
    progress.advance(2.0 * kIcpStartEstimateS / 3.0);
  }

  WorkloadResult r;
  r.workload = "icp";
  r.label = fmt::format(
      "the cell's RGB-D frame ({} points, {:g} cm voxels) onto the world so far ({} points with "
      "normals), {} starts {:g} cm and {:g} deg off",
      source.size(), kSourceVoxelM * 100.0, target.size(), reps, kStartOffsetM * 100.0,
      kStartAngleRad / kDeg);
  r.points = source.size();
  r.cycle_us = summarize(ours.us);
  r.phases.push_back({"cycle", r.cycle_us});
  r.peers.push_back({"pcl_icp_with_normals", "PCL ICPWithNormals, 0.5 m", summarize(pcl_coarse.us),
                     0, fmt::format("correspondences within {:g} m", coarse.max_correspondence_m)});
  r.peers.push_back({"pcl_icp_with_normals_two_stage", "PCL ICPWithNormals, 0.5 m then 5 cm",
                     summarize(pcl_two.us), 0, "two aligns"});
  r.numbers.push_back({"target_points", static_cast<double>(target.size())});
  r.numbers.push_back({"target_build_us", target_us});
  r.numbers.push_back({"ours_iterations_median", summarize(iterations).median});
  r.numbers.push_back({"ours_accepted", accepted});
  ours.report(r, "ours");
  pcl_coarse.report(r, "pcl");
  pcl_two.report(r, "pcl_two_stage");
  r.peak_rss_bytes = peak_rss_bytes();
  targets.push_back({"icp: our max translation error from 10 cm, 5 deg off",
                     summarize(ours.translation_mm).max, "<=", 10.0, "mm"});
  targets.push_back({"icp: our max rotation error from 10 cm, 5 deg off",
                     summarize(ours.rotation_deg).max, "<=", 0.5, "deg"});
  return r;
#endif
}

}  // namespace sc::cli
