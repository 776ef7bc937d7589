#include "sensorclouds/cli/bench_workloads.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <optional>
#include <random>
#include <stdexcept>
#include <tuple>

#include "sensorclouds/cli/alloc_counter.hpp"
#include "sensorclouds/cli/bench_cell.hpp"
#include "sensorclouds/cli/bench_dds.hpp"
#include "sensorclouds/cli/bench_icp.hpp"
#include "sensorclouds/cli/bench_modules.hpp"
#include "sensorclouds/cli/bench_monitor.hpp"
#include "sensorclouds/cli/bench_occupancy.hpp"
#include "sensorclouds/cli/bench_progress.hpp"
#include "sensorclouds/cli/bench_view.hpp"
#include "sensorclouds/core/sensor_cloud.hpp"
#include "sensorclouds/io/pcd.hpp"
#include "sensorclouds/modules/log_odds.hpp"
#include "sensorclouds/modules/mean.hpp"
#include "sensorclouds/modules/points_inserter.hpp"
#include "sensorclouds/modules/range_filter.hpp"
#include "sensorclouds/sim/back_projection.hpp"
#include "sensorclouds/sim/bench_scene.hpp"
#if __has_include("sensorclouds/modules/occupancy_rays.hpp")
#include "sensorclouds/modules/occupancy_rays.hpp"
#define SC_BENCH_HAS_OCCUPANCY_RAYS 1
#else
#define SC_BENCH_HAS_OCCUPANCY_RAYS 0
#endif
#if SC_HAVE_PCL_PEER
#include "pcl_peer.hpp"
#endif
#if SC_HAVE_OCTOMAP_PEER
#include "octomap_peer.hpp"
#endif

namespace sc::cli {
namespace {

constexpr std::string_view kWorkloads[] = {
    "insert-small",  "insert-full", "occupancy", "process-active", "process-dense", "cell-cycle",
    "monitor-cycle", "scale",       "icp",       "view",           "dds",
};

constexpr double kResolution = 0.025;
constexpr int kGridN = 256;
// OccupancyRays::stop_after_cleared of the occupancy workload's second run.
constexpr int kStopAfterCleared = 16;
constexpr float kSkinDegC = 36.6f;

using BenchClock = std::chrono::steady_clock;

double us_since(BenchClock::time_point t0) {
  return std::chrono::duration<double, std::micro>(BenchClock::now() - t0).count();
}

// --- clouds -----------------------------------------------------------------------------------

// Points in the sensor frame with the sensor's pose, their world copy, and a per-point
// temperature (skin on the person, ambient elsewhere) for the thermal filter.
struct Cloud {
  std::string name;
  std::vector<float> x, y, z, temperature;
  Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
  sim::PointsSoA world;
  std::size_t person_points = 0;
  std::vector<FrameColumn> columns;  // x, y, z, temperature

  std::size_t size() const { return x.size(); }
  PointFrame frame(std::uint64_t seq) const {
    return {static_cast<double>(seq) / 30.0, seq, size(), columns};
  }
};

float ambient_degc(sim::Label l, float z_world) {
  switch (l) {
    case sim::Label::floor:
      return 19.0f;
    case sim::Label::table:
      return 22.5f;
    default:
      return 20.0f + 0.5f * z_world;  // warmer air near the ceiling
  }
}

Cloud make_cloud(std::string name, const sim::BenchCloud& b) {
  Cloud c;
  c.name = std::move(name);
  c.x = b.x;
  c.y = b.y;
  c.z = b.z;
  c.T_world_sensor = b.T_world_sensor;
  c.world = sim::to_world(b);
  c.temperature.resize(c.size());
  for (std::size_t i = 0; i < c.size(); ++i) {
    const sim::Label l = i < b.label.size() ? b.label[i] : sim::Label::other;
    c.temperature[i] = l == sim::Label::person ? kSkinDegC : ambient_degc(l, c.world.z[i]);
    c.person_points += l == sim::Label::person;
  }
  c.columns = {{"x", FieldType::f32, c.x.data()},
               {"y", FieldType::f32, c.y.data()},
               {"z", FieldType::f32, c.z.data()},
               {"temperature", FieldType::f32, c.temperature.data()}};
  return c;
}

// The benchmark camera at twice the resolution (1280 x 960, same field of view and pose),
// then `points` of its valid pixels at a regular stride, as make_bench_cloud picks them.
sim::BenchCloud render_hires(std::size_t points) {
  const sim::Scene scene = sim::make_bench_scene();
  sim::DepthCamera camera = sim::make_bench_camera();
  const sim::PinholeIntrinsics k = camera.intrinsics;
  camera.intrinsics = {2 * k.width, 2 * k.height,     2.0 * k.fx,
                       2.0 * k.fy,  2.0 * k.cx + 0.5, 2.0 * k.cy + 0.5};
  camera.invalid.border_px *= 2;
  std::mt19937_64 rng(1);
  const sim::DepthImage image = camera.render(scene, rng);
  sim::PointsSoA p;
  std::vector<sim::Label> labels;
  sim::back_project(image, camera.intrinsics, p, labels);
  if (p.size() < points) {
    throw std::runtime_error(
        fmt::format("the high-resolution camera saw only {} points, not {}", p.size(), points));
  }
  const std::vector<std::size_t> keep = sim::regular_stride_indices(p.size(), points);
  sim::BenchCloud c;
  c.x = sim::gather(p.x, keep);
  c.y = sim::gather(p.y, keep);
  c.z = sim::gather(p.z, keep);
  c.label = sim::gather(labels, keep);
  c.T_world_sensor = camera.T_world_sensor;
  return c;
}

// A PCD file's finite points, taken as world coordinates (identity pose).
Cloud load_cloud(const std::string& path) {
  const io::PcdCloud pcd = io::read_pcd(path);
  const io::XyzColumns xyz = [&] {
    try {
      return pcd.xyz();
    } catch (const std::invalid_argument& e) {
      throw io::FileError(path, e.what());
    }
  }();
  sim::BenchCloud b;
  for (std::size_t i = 0; i < xyz.x.size(); ++i) {
    if (std::isfinite(xyz.x[i]) && std::isfinite(xyz.y[i]) && std::isfinite(xyz.z[i])) {
      b.x.push_back(xyz.x[i]);
      b.y.push_back(xyz.y[i]);
      b.z.push_back(xyz.z[i]);
    }
  }
  if (b.x.empty()) throw io::FileError(path, "no finite points");
  return make_cloud(path, b);
}

// A grid at the resolution holding the whole cloud: corner on a multiple of the resolution (so
// voxels coincide with PCL's), n the smallest power of two that covers the extent (<= 4096).
GridConfig grid_for(const Cloud& c, double resolution) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector3d p(c.world.x[i], c.world.y[i], c.world.z[i]);
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Eigen::Vector3d corner = (lo / resolution).array().floor() * resolution;
  const double extent = ((hi - corner) / resolution).maxCoeff() + 1.0;
  int n = 8;
  while (n < 4096 && n < extent) n *= 2;
  return {n, resolution, Origin::at(corner)};
}

// --- sizing -----------------------------------------------------------------------------------

struct Needs {
  std::size_t voxels = 0, blocks = 0, outside = 0;
  // The pool to ask for.
  std::size_t block_capacity() const { return blocks + blocks / 100 + 64; }
};

// The counting pass: the voxels and blocks the cloud occupies, each point placed exactly as
// PointsInserter places it (float pose, the grid's mapping).
Needs count_needs(const Grid& grid, const Cloud& c) {
  const Eigen::Matrix3f R = c.T_world_sensor.rotation().cast<float>();
  const Eigen::Vector3f t = c.T_world_sensor.translation().cast<float>();
  std::vector<std::uint64_t> voxels;
  voxels.reserve(c.size());
  Needs needs;
  for (std::size_t i = 0; i < c.size(); ++i) {
    const Eigen::Vector3f p = R * Eigen::Vector3f(c.x[i], c.y[i], c.z[i]) + t;
    VoxelIndex v;
    if (!grid.voxel_of(p, v)) {
      ++needs.outside;
      continue;
    }
    voxels.push_back(static_cast<std::uint64_t>(v.z) << 42 | static_cast<std::uint64_t>(v.y) << 21 |
                     static_cast<std::uint64_t>(v.x));
  }
  std::sort(voxels.begin(), voxels.end());
  voxels.erase(std::unique(voxels.begin(), voxels.end()), voxels.end());
  needs.voxels = voxels.size();
  constexpr int e = BlockStore::kEdgeBits;
  const std::uint64_t field = ((std::uint64_t{1} << 21) - 1) & ~((std::uint64_t{1} << e) - 1);
  const std::uint64_t to_block = field << 42 | field << 21 | field;
  for (auto& v : voxels) v &= to_block;
  std::sort(voxels.begin(), voxels.end());
  voxels.erase(std::unique(voxels.begin(), voxels.end()), voxels.end());
  needs.blocks = voxels.size();
  return needs;
}

std::size_t with_margin(std::size_t n) {
  return n + n / 100 + 64;
}

// --- timing -----------------------------------------------------------------------------------

struct CycleSamples {
  std::vector<double> reset, insert, aggregate, process, cycle;
  std::uint64_t allocations = 0;
  void reserve(std::size_t n) {
    for (auto* v : {&reset, &insert, &aggregate, &process, &cycle}) v->reserve(n);
  }
};

double stage_us(const Pipeline& p, StageId s) {
  return static_cast<double>(p.timing(s).last_ns()) * 1e-3;
}

// Runs `warmup` untimed and `reps` timed cycles of one device's frame; counts the heap
// allocations of the timed ones (execute_pipeline(), not the frame hand-off before it). "cycle"
// excludes the processor pass, as sc_core_bench does.
CycleSamples run_cycles(SensorCloud& cloud, Device& device, const Cloud& c, int warmup, int reps,
                        Progress& progress, double estimate_s, std::uint64_t& seq) {
  CycleSamples s;
  s.reserve(static_cast<std::size_t>(reps));
  for (int i = 0; i < warmup; ++i) {
    device.submit(c.frame(seq++));
    cloud.execute_pipeline();
  }
  const Pipeline& p = cloud.pipeline();
  for (int i = 0; i < reps; ++i) {
    const PointFrame frame = c.frame(seq++);
    device.submit(frame);  // the frame hand-off: neither timed nor counted
    alloc_counter_start();
    cloud.execute_pipeline();
    s.allocations += alloc_counter_stop();
    s.reset.push_back(stage_us(p, StageId::reset));
    s.insert.push_back(stage_us(p, StageId::insert));
    s.aggregate.push_back(stage_us(p, StageId::aggregate));
    s.process.push_back(stage_us(p, StageId::process));
    s.cycle.push_back(stage_us(p, StageId::cycle) - stage_us(p, StageId::process));
    progress.advance(estimate_s);
  }
  return s;
}

// `setup` runs before each run, outside the timing.
template <class F, class S>
Summary time_runs(int warmup, int reps, Progress& progress, double estimate_s, F&& f, S&& setup) {
  for (int i = 0; i < warmup; ++i) {
    setup();
    f();
  }
  std::vector<double> us;
  us.reserve(static_cast<std::size_t>(reps));
  for (int i = 0; i < reps; ++i) {
    setup();
    const auto t0 = BenchClock::now();
    f();
    us.push_back(us_since(t0));
    progress.advance(estimate_s);
  }
  return summarize(std::move(us));
}

template <class F>
Summary time_runs(int warmup, int reps, Progress& progress, double estimate_s, F&& f) {
  return time_runs(warmup, reps, progress, estimate_s, std::forward<F>(f), [] {});
}

void add_cycle_phases(WorkloadResult& r, CycleSamples s, bool with_process) {
  r.phases.push_back({"insert", summarize(s.insert)});
  r.phases.push_back({"aggregate", summarize(s.aggregate)});
  r.phases.push_back({"reset", summarize(s.reset)});
  if (with_process) r.phases.push_back({"process", summarize(s.process)});
  r.cycle_us = summarize(s.cycle);
  r.phases.push_back({"cycle", r.cycle_us});
  r.timed_allocations += s.allocations;
}

std::string resolution_text(double r) {
  return r >= 0.01 ? fmt::format("{:g} cm", r * 100.0) : fmt::format("{:g} mm", r * 1000.0);
}

// --- the bench ---------------------------------------------------------------------------------

class Bench {
 public:
  Bench(const BenchOptions& o, std::FILE* progress_out) : o_(o), progress_out_(progress_out) {
    for (const std::string& w : o_.workloads) {
      if (std::find(std::begin(kWorkloads), std::end(kWorkloads), w) == std::end(kWorkloads)) {
        std::string names;
        for (std::string_view n : kWorkloads) {
          names.append(names.empty() ? "" : ", ");
          names.append(n);
        }
        throw std::invalid_argument(
            fmt::format("bench: unknown workload '{}' (known: {})", w, names));
      }
    }
    if (o_.threads < 1) throw std::invalid_argument("bench: --threads must be at least 1");
  }

  BenchReport run() {
    BenchReport report;
    report.machine = read_machine_info();
    report.threads = o_.threads;
    report.cloud = o_.cloud_path.empty() ? "simulated benchmark camera" : o_.cloud_path;
    const std::time_t now = std::time(nullptr);
    char date[32];
    std::strftime(date, sizeof(date), "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
    report.date_utc = date;

    Progress progress(plan_s(), progress_out_);
    progress_ = &progress;
    bool inserted_file = false;
    for (std::string_view w : kWorkloads) {
      if (!selected(w)) continue;
      if (w == "insert-small" || w == "insert-full") {
        if (!o_.cloud_path.empty()) {
          if (inserted_file) continue;
          inserted_file = true;
          progress.task("loading " + o_.cloud_path);
          const Cloud c = load_cloud(o_.cloud_path);
          report.workloads.push_back(
              insert_workload("insert-cloud", c, grid_for(c, kResolution), reps(200), 0.0));
          continue;
        }
        const bool small = w == "insert-small";
        const Cloud& c = small ? small_cloud() : full_cloud();
        report.workloads.push_back(insert_workload(std::string(w), c, bench_grid(),
                                                   reps(small ? 200 : 100), small ? 6.0 : 5.0,
                                                   &report.targets));
      } else if (w == "occupancy") {
        occupancy(report);
      } else if (w == "process-active" || w == "process-dense") {
        process(report, w == "process-dense");
      } else if (w == "cell-cycle") {
        cell_cycle(report);
      } else if (w == "monitor-cycle") {
        monitor_cycle(report);
      } else if (w == "scale") {
        scale(report);
      } else if (w == "icp") {
        report.workloads.push_back(icp_workload(reps(20), *progress_, report.targets));
      } else if (w == "dds") {
        for (WorkloadResult& r : dds_workloads(o_.reps > 0 ? o_.reps : kDdsLatencyMessages,
                                               kDdsStreamS, *progress_, report.targets))
          report.workloads.push_back(std::move(r));
      } else if (w == "view") {
        for (WorkloadResult& r : view_workloads(kMonitorWarmup, reps(240), kViewRounds, kViewStallS,
                                                *progress_, report.targets))
          report.workloads.push_back(std::move(r));
      }
    }
    progress.finish();
    progress_ = nullptr;
    for (auto& r : report.workloads) {
      if (r.timed_allocations != 0) report_allocations_ = true;
    }
    return report;
  }

 private:
  bool selected(std::string_view w) const {
    return o_.workloads.empty() ||
           std::find(o_.workloads.begin(), o_.workloads.end(), w) != o_.workloads.end();
  }
  int reps(int fallback) const { return o_.reps > 0 ? o_.reps : fallback; }
  int slow_reps() const { return o_.slow_reps > 0 ? o_.slow_reps : 5; }
  static GridConfig bench_grid() { return {kGridN, kResolution, Origin::center()}; }

  // The estimated seconds of everything selected, for the ETA.
  double plan_s() const {
    double s = 0.0;
    if (selected("insert-small")) s += reps(200) * (0.0005 + 0.0021 + 0.001);
    if (selected("insert-full")) s += reps(100) * (0.003 + 0.011 + 0.0054);
    if (selected("occupancy")) {
      s += (slow_reps() + 1) * (1.5 + 2.8) + reps(20) * (0.03 + 0.1 + 0.014 + 0.077) +
           reps(200) * (0.0005 + 0.003);
    }
    if (selected("process-active")) s += reps(200) * 0.0006;
    if (selected("process-dense")) s += 2.0 + reps(20) * 0.05 + reps(200) * 0.002;
    if (selected("cell-cycle")) s += 2 * (reps(300) + kCellWarmup) * kCellCycleEstimateS;
    if (selected("monitor-cycle"))
      s += kMonitorScanEstimateS + 2 * (reps(600) + kMonitorWarmup) * kMonitorCycleEstimateS;
    if (selected("scale")) s += scale_plan_s();
    if (selected("icp")) s += (reps(20) + 1) * kIcpStartEstimateS;
    if (selected("dds")) s += 2 * (reps(kDdsLatencyMessages) * 0.1 + 1.0) + kDdsStreamS + 3.0;
    if (selected("view")) {
      s += kMonitorScanEstimateS + kViewStallS +
           2 * kViewRounds * (reps(240) + kMonitorWarmup) / 30.0;
    }
    return s;
  }
  double scale_plan_s() const {
    double s = 0.0;
    for (double pts : {1e4, 4.4e4, 2.9e5, 1e6}) s += 5 * 2 * reps(20) * pts * 1.2e-8;
    return s;
  }

  // The full three-sensor cell, with 1 and 2 threads: the full cycle against its 5 ms target.
  static constexpr int kCellWarmup = 30;
  void cell_cycle(BenchReport& report) {
    for (const int threads : {1, 2}) {
      WorkloadResult r = cell_cycle_workload(threads, kCellWarmup, reps(300), *progress_);
      report.targets.push_back({fmt::format("cell-cycle ({} thread{}): full cycle p99", threads,
                                            threads == 1 ? "" : "s"),
                                r.cycle_us.p99 * 1e-3, "<=", 5.0, "ms"});
      report.workloads.push_back(std::move(r));
    }
  }

  // The safety monitor's decision cycle on the same cell, newest frames to the command, beside
  // the cell's pipeline alone (cell-cycle): against its 5 ms target.
  static constexpr int kMonitorWarmup = 30;
  static constexpr int kViewRounds = 5;
  void monitor_cycle(BenchReport& report) {
    constexpr int kThreads[] = {1, 2};
    std::vector<WorkloadResult> results =
        monitor_cycle_workloads(kThreads, kMonitorWarmup, reps(600), *progress_);
    for (std::size_t i = 0; i < results.size(); ++i) {
      const int threads = kThreads[i];
      report.targets.push_back({fmt::format("monitor-cycle ({} thread{}): frames to command p99",
                                            threads, threads == 1 ? "" : "s"),
                                results[i].cycle_us.p99 * 1e-3, "<=", 5.0, "ms"});
      report.workloads.push_back(std::move(results[i]));
    }
  }

  const Cloud& small_cloud() {
    if (!small_) {
      progress_->task("rendering the benchmark camera (43,941 points)");
      small_ = make_cloud("benchmark camera, 43,941 points", sim::make_bench_cloud());
    }
    return *small_;
  }
  const Cloud& full_cloud() {
    if (!full_) {
      progress_->task("rendering the benchmark camera (every valid pixel)");
      const sim::BenchCloud b = sim::make_bench_cloud_full();
      full_ =
          make_cloud(fmt::format("benchmark camera, every valid pixel ({} points)", b.size()), b);
    }
    return *full_;
  }

  // Our cycle: one device, PointsInserter, mean of x, y, z, the pool sized by a counting pass.
  struct InsertApp {
    Device camera;
    std::unique_ptr<SensorCloud> cloud;
    Needs needs;
    InsertApp(const Cloud& c, const GridConfig& g, int threads)
        : camera("camera", xyz_fields(), c.T_world_sensor) {
      needs = count_needs(Grid(g), c);
      camera.register_inserter<PointsInserter>();
      cloud = std::make_unique<SensorCloud>(
          g, PipelineOptions{.block_capacity = needs.block_capacity(),
                             .active_capacity = with_margin(needs.voxels),
                             .threads = threads});
      cloud->add_devices(camera)
          .complete_device_registration()
          .register_aggregator<Mean>({"x", "y", "z"})
          .build_pipeline();
    }
  };

  static void check_counted(const WorkloadResult& r, const Pipeline& p, const Needs& needs) {
    const InsertCounts& c = p.inserter_stats()[0].cycle;
    if (c.overflow != 0 || p.active_voxels() != needs.voxels) {
      throw std::logic_error(fmt::format(
          "{}: the pipeline holds {} voxels ({} points overflowed) but the counting pass found {}",
          r.workload, p.active_voxels(), c.overflow, needs.voxels));
    }
  }

  WorkloadResult insert_workload(std::string name, const Cloud& c, const GridConfig& g, int n,
                                 double pcl_target, std::vector<TargetCheck>* targets = nullptr) {
    progress_->task(fmt::format("{}: SensorClouds cycle", name));
    WorkloadResult r;
    r.workload = std::move(name);
    r.label = fmt::format("{}; mean of x, y, z into {}^3 voxels at {}", c.name, g.voxels_per_axis,
                          resolution_text(g.resolution_m));
    r.points = c.size();
    InsertApp app(c, g, o_.threads);
    std::uint64_t seq = 0;
    const double est = static_cast<double>(c.size()) * 1e-8;
    add_cycle_phases(r, run_cycles(*app.cloud, app.camera, c, 5, n, *progress_, est, seq), false);
    const Pipeline& p = app.cloud->pipeline();
    r.voxels = p.active_voxels();
    check_counted(r, p, app.needs);
    r.model_bytes = p.model_bytes();
    r.numbers.push_back({"blocks", static_cast<double>(p.store().live_blocks().size())});
    r.numbers.push_back(
        {"dropped_points", static_cast<double>(p.inserter_stats()[0].cycle.dropped())});
    r.numbers.push_back({"threads", o_.threads});
#if SC_HAVE_PCL_PEER
    using Kind = bench::PclVoxelGrid::Kind;
    for (const auto& [key, label, kind] :
         {std::tuple{"pcl_voxelgrid", "PCL VoxelGrid", Kind::voxel_grid},
          std::tuple{"pcl_approximate_voxelgrid", "PCL ApproximateVoxelGrid",
                     Kind::approximate_voxel_grid}}) {
      progress_->task(fmt::format("{}: {}", r.workload, label));
      bench::PclVoxelGrid grid(c.world.x, c.world.y, c.world.z, static_cast<float>(g.resolution_m),
                               kind);
      std::size_t voxels = 0;
      const Summary s = time_runs(1, n, *progress_, est * 3.0, [&] { voxels = grid.run(); });
      r.peers.push_back({key, label, s, voxels, ""});
    }
    if (targets != nullptr && pcl_target > 0.0 && r.cycle_us.median > 0.0) {
      targets->push_back({r.workload + ": PCL VoxelGrid median / our cycle median",
                          r.peers[0].us.median / r.cycle_us.median, ">=", pcl_target, "x"});
    }
#else
    (void)pcl_target;
    (void)targets;
#endif
    r.peak_rss_bytes = peak_rss_bytes();
    return r;
  }

  // --- occupancy -------------------------------------------------------------------------------

  void occupancy(BenchReport& report) {
#if SC_BENCH_HAS_OCCUPANCY_RAYS
    for (const Cloud* c : {&small_cloud(), &full_cloud()}) {
      report.workloads.push_back(
          occupancy_workload(*c, c == &*small_ ? "small" : "full", report.targets));
    }
#else
    (void)report;
    progress_->task("occupancy: skipped (no ray-casting inserter in this build)");
#endif
  }

#if SC_BENCH_HAS_OCCUPANCY_RAYS
  struct OccupancyApp {
    Device camera;
    std::unique_ptr<SensorCloud> cloud;
    OccupancyApp(const Cloud& c, std::size_t blocks, std::size_t active, int threads, bool rays,
                 int stop_after_cleared = 0)
        : camera("camera", xyz_fields(), c.T_world_sensor) {
      if (rays) {
        OccupancyRays inserter;
        inserter.stop_after_cleared = stop_after_cleared;
        camera.register_inserter(inserter);
      } else {
        camera.register_inserter(HitsInserter{});
      }
      cloud = std::make_unique<SensorCloud>(
          bench_grid(),
          PipelineOptions{.block_capacity = blocks, .active_capacity = active, .threads = threads});
      cloud->add_devices(camera)
          .complete_device_registration()
          .register_aggregator<LogOddsOccupancy>({"occupancy"})
          .build_pipeline();
    }
  };

  // Every voxel the last cycle touched, by world key, occupied when its log-odds is positive.
  static std::vector<ClassifiedVoxel> classify(const Pipeline& p) {
    std::vector<ClassifiedVoxel> out;
    out.reserve(p.active_voxels());
    const auto k0 = p.grid().mapping().k0;
    p.for_each_active([&](VoxelIndex v) {
      const std::optional<float> l = p.value<float>("occupancy", v);
      if (!l || *l == 0.0f) return;
      out.push_back({v.x + k0[0], v.y + k0[1], v.z + k0[2], *l > 0.0f});
    });
    return out;
  }

  WorkloadResult occupancy_workload(const Cloud& c, const std::string& which,
                                    std::vector<TargetCheck>& targets) {
    WorkloadResult r;
    r.workload = "occupancy";
    r.label = fmt::format("{}; rays from the camera, log-odds into {}^3 voxels at {}", c.name,
                          kGridN, resolution_text(kResolution));
    r.points = c.size();
    r.strings.push_back({"cloud", which});
    const int n = reps(20);
    const double est = which == "small" ? 0.03 : 0.1;

    // Counting pass: a pool for the whole grid, one cycle, then the pool sized to what it used.
    progress_->task(fmt::format("occupancy ({}): counting pass", which));
    const std::size_t all_blocks = std::size_t{kGridN / 4} * (kGridN / 4) * (kGridN / 4);
    Needs needs;
    {
      OccupancyApp probe(c, all_blocks, std::size_t{kGridN} * kGridN * kGridN, o_.threads, true);
      probe.camera.submit(c.frame(0));
      probe.cloud->execute_pipeline();
      const BlockStore& store = probe.cloud->pipeline().store();
      needs.blocks = store.live_blocks().size();
      needs.voxels = probe.cloud->pipeline().active_voxels();
    }
    progress_->task(fmt::format("occupancy ({}): SensorClouds rays", which));
    OccupancyApp app(c, needs.block_capacity(), with_margin(needs.voxels), o_.threads, true);
    std::uint64_t seq = 0;
    app.camera.submit(c.frame(seq++));
    app.cloud->execute_pipeline();
    const std::vector<ClassifiedVoxel> ours = classify(app.cloud->pipeline());
    add_cycle_phases(r, run_cycles(*app.cloud, app.camera, c, 5, n, *progress_, est, seq), false);
    const Pipeline& p = app.cloud->pipeline();
    r.voxels = p.active_voxels();
    r.model_bytes = p.model_bytes();
    if (p.inserter_stats()[0].cycle.overflow != 0)
      throw std::logic_error("occupancy: the sized pool overflowed");
    const auto occupied = static_cast<double>(std::count_if(
        ours.begin(), ours.end(), [](const ClassifiedVoxel& v) { return v.occupied; }));
    r.numbers.push_back({"occupied_voxels", occupied});
    r.numbers.push_back({"free_voxels", static_cast<double>(ours.size()) - occupied});
    r.numbers.push_back({"threads", o_.threads});

    // The traversals run in parallel: on a one-thread run, the same cycle on two threads too
    // (this machine's cores), checked to classify every voxel alike.
    double two_threads_us = 0.0;
    if (o_.threads == 1) {
      progress_->task(fmt::format("occupancy ({}): SensorClouds rays, 2 threads", which));
      OccupancyApp two(c, needs.block_capacity(), with_margin(needs.voxels), 2, true);
      std::uint64_t tseq = 0;
      two.camera.submit(c.frame(tseq++));
      two.cloud->execute_pipeline();
      if (classify(two.cloud->pipeline()) != ours)
        throw std::logic_error("occupancy: one and two threads classify voxels differently");
      const CycleSamples s = run_cycles(*two.cloud, two.camera, c, 5, n, *progress_, est, tseq);
      r.timed_allocations += s.allocations;
      const Summary h = summarize(s.cycle);
      two_threads_us = h.median;
      r.numbers.push_back({"two_threads_cycle_median_us", h.median});
      r.numbers.push_back({"two_threads_cycle_p99_us", h.p99});
    }

    // Rays that end in space this frame's earlier rays cleared (OccupancyRays::stop_after_cleared):
    // their cycle, and what they leave unknown of the exact rays' free voxels (they classify no
    // voxel otherwise: checked).
    std::vector<ClassifiedVoxel> early;
    progress_->task(fmt::format("occupancy ({}): SensorClouds rays ending in cleared space", which));
    {
      OccupancyApp early_app(c, needs.block_capacity(), with_margin(needs.voxels), o_.threads,
                             true, kStopAfterCleared);
      std::uint64_t eseq = 0;
      early_app.camera.submit(c.frame(eseq++));
      early_app.cloud->execute_pipeline();
      early = classify(early_app.cloud->pipeline());
      const OccupancyAgreement e = compare_occupancy(early, ours);
      if (e.only_ours != 0 || e.agree != e.both)
        throw std::logic_error("occupancy: rays ending in cleared space classified a voxel the "
                               "exact rays did not, or differently");
      const CycleSamples s =
          run_cycles(*early_app.cloud, early_app.camera, c, 5, n, *progress_, est * 2.0, eseq);
      r.timed_allocations += s.allocations;
      const Summary h = summarize(s.cycle);
      r.numbers.push_back({"early_stop_after_cleared", kStopAfterCleared});
      r.numbers.push_back({"early_stop_cycle_median_us", h.median});
      r.numbers.push_back({"early_stop_cycle_p99_us", h.p99});
      r.numbers.push_back({"early_stop_voxels", static_cast<double>(early.size())});
      r.numbers.push_back({"early_stop_unknown_voxels", static_cast<double>(e.only_theirs)});
    }

    // The same points as hits only (no rays), the counterpart of OctoMap's updateNode.
    double hits_only_us = 0.0;
    progress_->task(fmt::format("occupancy ({}): SensorClouds hits only", which));
    {
      const Needs hit_needs = count_needs(Grid(bench_grid()), c);
      OccupancyApp hits(c, hit_needs.block_capacity(), with_margin(hit_needs.voxels), o_.threads,
                        false);
      std::uint64_t hseq = 0;
      CycleSamples s =
          run_cycles(*hits.cloud, hits.camera, c, 5, reps(200), *progress_, est / 30.0, hseq);
      r.timed_allocations += s.allocations;
      const Summary h = summarize(s.cycle);
      hits_only_us = h.median;
      r.numbers.push_back({"hits_only_cycle_median_us", h.median});
      r.numbers.push_back({"hits_only_cycle_p99_us", h.p99});
      r.numbers.push_back(
          {"hits_only_voxels", static_cast<double>(hits.cloud->pipeline().active_voxels())});
    }
#if SC_HAVE_OCTOMAP_PEER
    progress_->task(fmt::format("occupancy ({}): OctoMap insertPointCloud (ray casting)", which));
    const Eigen::Vector3d origin = c.T_world_sensor.translation();
    double octomap_rays_us = 0.0;
    {
      bench::OctomapPeer tree(kResolution);
      tree.set_points(c.world.x, c.world.y, c.world.z);
      tree.insert_rays(origin.x(), origin.y(), origin.z());  // warm-up, and the map compared
      std::vector<ClassifiedVoxel> theirs;
      const Grid grid(bench_grid());
      const auto k0 = grid.mapping().k0;
      for (const bench::OctomapVoxel& v : tree.classified()) {
        const bool inside = v.x >= k0[0] && v.y >= k0[1] && v.z >= k0[2] && v.x < k0[0] + kGridN &&
                            v.y < k0[1] + kGridN && v.z < k0[2] + kGridN;
        if (inside) theirs.push_back({v.x, v.y, v.z, v.occupied});
      }
      const auto o_occupied = static_cast<double>(std::count_if(
          theirs.begin(), theirs.end(), [](const ClassifiedVoxel& v) { return v.occupied; }));
      const std::size_t o_total = theirs.size();
      const OccupancyAgreement ea = compare_occupancy(early, theirs);
      const OccupancyAgreement a = compare_occupancy(ours, std::move(theirs));
      // Each run inserts the scan into an empty tree (cleared outside the timing), as our first
      // cycle on an empty model.
      const Summary s = time_runs(
          0, slow_reps(), *progress_, which == "small" ? 1.5 : 2.8,
          [&] { tree.insert_rays(origin.x(), origin.y(), origin.z()); }, [&] { tree.clear(); });
      octomap_rays_us = s.median;
      r.peers.push_back({"octomap_insert_point_cloud", "OctoMap insertPointCloud (rays)", s,
                         o_total, "occupied + free voxels after one scan; empty tree each run"});
      r.numbers.push_back({"octomap_occupied_voxels", o_occupied});
      r.numbers.push_back({"octomap_free_voxels", static_cast<double>(o_total) - o_occupied});
      r.numbers.push_back({"octomap_memory_bytes", static_cast<double>(tree.memory_bytes())});
      r.numbers.push_back({"agreement_pct", a.percent()});
      r.numbers.push_back({"agreement_voxels_both", static_cast<double>(a.both)});
      r.numbers.push_back({"agreement_only_ours", static_cast<double>(a.only_ours)});
      r.numbers.push_back({"agreement_only_octomap", static_cast<double>(a.only_theirs)});
      targets.push_back({fmt::format("occupancy ({}): agreement with OctoMap", which), a.percent(),
                         ">=", 98.0, "%"});
      r.numbers.push_back({"early_stop_agreement_pct", ea.percent()});
      r.numbers.push_back({"early_stop_agreement_voxels_both", static_cast<double>(ea.both)});
      r.numbers.push_back({"early_stop_only_octomap", static_cast<double>(ea.only_theirs)});
      targets.push_back({fmt::format("occupancy ({}, rays ending after {} cleared voxels): "
                                     "agreement with OctoMap",
                                     which, kStopAfterCleared),
                         ea.percent(), ">=", 98.0, "%"});
    }
    progress_->task(fmt::format("occupancy ({}): OctoMap updateNode per point", which));
    {
      bench::OctomapPeer tree(kResolution);
      tree.set_points(c.world.x, c.world.y, c.world.z);
      const Summary s = time_runs(
          1, n, *progress_, which == "small" ? 0.014 : 0.077, [&] { tree.update_nodes(); },
          [&] { tree.clear(); });
      r.peers.push_back({"octomap_update_node", "OctoMap updateNode per point (no rays)", s,
                         tree.occupied_voxels(),
                         "occupied voxels, empty tree each run; ratio to our hits-only cycle",
                         hits_only_us});
    }
    if (r.cycle_us.median > 0.0) {
      targets.push_back({fmt::format("occupancy ({}, {} thread(s)): OctoMap insertPointCloud / "
                                     "our cycle",
                                     which, o_.threads),
                         octomap_rays_us / r.cycle_us.median, ">=", 50.0, "x"});
    }
    if (two_threads_us > 0.0) {
      targets.push_back({fmt::format("occupancy ({}, 2 threads): OctoMap insertPointCloud / our "
                                     "cycle",
                                     which),
                         octomap_rays_us / two_threads_us, ">=", 50.0, "x"});
    }
    // Rays ending in cleared space are reported beside the exact rays (early_stop_*), not held
    // to the target: on this grid the exact rays walk eight at a time and are the faster.
#else
    (void)targets;
#endif
    r.peak_rss_bytes = peak_rss_bytes();
    return r;
  }
#endif

  // --- thermal filter ----------------------------------------------------------------------------

  void process(BenchReport& report, bool dense) {
    const Cloud& c = small_cloud();
    const GridConfig g = bench_grid();
    const Needs needs = count_needs(Grid(g), c);
    WorkloadResult r;
    r.workload = dense ? "process-dense" : "process-active";
    r.points = c.size();
    progress_->task(fmt::format("{}: thermal filter", r.workload));
    Device camera("camera",
                  {{"x", FieldType::f32},
                   {"y", FieldType::f32},
                   {"z", FieldType::f32},
                   {"temperature", FieldType::f32}},
                  c.T_world_sensor);
    camera.register_inserter<TemperatureInserter>();
    const std::size_t all_blocks = std::size_t{kGridN / 4} * (kGridN / 4) * (kGridN / 4);
    Device fill("fill", xyz_fields());
    fill.register_inserter(HitsInserter{});
    SensorCloud cloud(
        g,
        PipelineOptions{.block_capacity = dense ? all_blocks : needs.block_capacity(),
                        .active_capacity = dense ? std::max(all_blocks, with_margin(needs.voxels))
                                                 : with_margin(needs.voxels),
                        .threads = o_.threads});
    cloud.add_devices(camera);
    if (dense) {
      // The fill device writes a persistent field into one voxel of every block: the whole
      // pool is allocated and stays so, and the filter then visits all 256^3 voxels.
      cloud.add_devices(fill);
      cloud.complete_device_registration().register_aggregator<LogOddsOccupancy>({"occupancy"});
    } else {
      cloud.complete_device_registration();
    }
    cloud.register_aggregator<Mean>({"temperature"});
    if (dense) {
      cloud.register_processor(DenseThermalFilter{});
    } else {
      cloud.register_processor(thermal_filter());
    }
    cloud.build_pipeline();
    if (dense) {
      test_fill_frame(g);
      const std::vector<FrameColumn> cols = {{"x", FieldType::f32, fill_x_.data()},
                                             {"y", FieldType::f32, fill_y_.data()},
                                             {"z", FieldType::f32, fill_z_.data()}};
      fill.submit({0.0, 0, fill_x_.size(), cols});
      cloud.execute_pipeline();
      if (cloud.pipeline().store().live_blocks().size() != all_blocks) {
        throw std::logic_error(fmt::format("process-dense: {} of {} blocks allocated",
                                           cloud.pipeline().store().live_blocks().size(),
                                           all_blocks));
      }
    }
    std::uint64_t seq = 1;
    const int n = reps(dense ? 20 : 200);
    CycleSamples s = run_cycles(cloud, camera, c, 5, n, *progress_, dense ? 0.05 : 0.0006, seq);
    const Pipeline& p = cloud.pipeline();
    r.phases.push_back({"process", summarize(s.process)});
    r.phases.push_back({"insert", summarize(s.insert)});
    r.phases.push_back({"aggregate", summarize(s.aggregate)});
    r.cycle_us = r.phases.front().us;
    r.timed_allocations = s.allocations;
    const std::size_t visited =
        dense ? p.store().live_blocks().size() * BlockStore::kVoxels : p.active_voxels();
    r.voxels = visited;
    r.model_bytes = p.model_bytes();
    std::size_t human = 0;
    p.for_each_active([&](VoxelIndex v) { human += p.value<std::uint8_t>("human", v) == 1; });
    r.label = fmt::format(
        "thermal filter (36.1-37.2 degC) on the mean temperature of {}; {} voxels visited{}",
        c.name, visited,
        dense ? " (ProcessorScope::all over a fully allocated pool of 262,144 blocks)"
              : " (the active voxels)");
    r.numbers.push_back({"human_voxels", static_cast<double>(human)});
    r.numbers.push_back({"person_points", static_cast<double>(c.person_points)});
    r.numbers.push_back({"threads", o_.threads});
    if (dense) {
      // Reference: a plain dense 256^3 float array scan, the same selection, one thread.
      progress_->task("process-dense: dense 256^3 array scan");
      const std::size_t voxels = std::size_t{kGridN} * kGridN * kGridN;
      std::vector<float> temperature(voxels, std::numeric_limits<float>::quiet_NaN());
      std::vector<std::uint8_t> mask(voxels, 0);
      p.for_each_active([&](VoxelIndex v) {
        temperature[(std::size_t(v.z) * kGridN + v.y) * kGridN + v.x] =
            *p.value<float>("temperature", v);
      });
      const RangeFilter f = thermal_filter();
      std::size_t array_human = 0;
      const Summary a = time_runs(2, reps(200), *progress_, 0.002, [&] {
        const float lo = f.lo, hi = f.hi;
        const float* t = temperature.data();
        std::uint8_t* m = mask.data();
        for (std::size_t i = 0; i < voxels; ++i)
          m[i] = static_cast<std::uint8_t>(t[i] >= lo && t[i] <= hi);
      });
      for (std::uint8_t m : mask) array_human += m;
      r.peers.push_back({"dense_array_scan", "plain dense 256^3 float array scan", a, voxels,
                         fmt::format("{} voxels selected", array_human)});
      dense_us_ = r.cycle_us.median;
      dense_array_us_ = a.median;
    } else {
      active_us_ = r.cycle_us.median;
    }
    r.peak_rss_bytes = peak_rss_bytes();
    report.workloads.push_back(std::move(r));
    if (active_us_ > 0.0 && dense_us_ > 0.0 && !process_target_added_) {
      process_target_added_ = true;
      report.targets.push_back({"process-dense (every voxel, ProcessorScope::all) / process-active",
                                dense_us_ / active_us_, ">=", 30.0, "x"});
      report.targets.push_back({"plain dense 256^3 array scan / process-active",
                                dense_array_us_ / active_us_, ">=", 30.0, "x"});
    }
  }

  // One point at the centre of every block of the grid.
  void test_fill_frame(const GridConfig& g) {
    const Grid grid(g);
    fill_x_.clear();
    fill_y_.clear();
    fill_z_.clear();
    const int blocks = g.voxels_per_axis / BlockStore::kEdge;
    for (int bz = 0; bz < blocks; ++bz) {
      for (int by = 0; by < blocks; ++by) {
        for (int bx = 0; bx < blocks; ++bx) {
          const Eigen::Vector3d p = grid.center_of({4 * bx + 1, 4 * by + 1, 4 * bz + 1});
          fill_x_.push_back(static_cast<float>(p.x()));
          fill_y_.push_back(static_cast<float>(p.y()));
          fill_z_.push_back(static_cast<float>(p.z()));
        }
      }
    }
  }

  // --- scale -------------------------------------------------------------------------------------

  void scale(BenchReport& report) {
    struct Size {
      std::size_t points;
      const Cloud* cloud;
    };
    progress_->task("scale: rendering clouds");
    if (!c10k_) c10k_ = make_cloud("benchmark camera, 10,000 points", sim::make_bench_cloud(10000));
    if (!c1m_) {
      progress_->task("scale: rendering the camera at 1280 x 960");
      c1m_ = make_cloud("benchmark camera at 1280 x 960, 1,000,000 points", render_hires(1000000));
    }
    const std::vector<const Cloud*> clouds = {&*c10k_, &small_cloud(), &full_cloud(), &*c1m_};
    const std::vector<std::pair<int, double>> grids = {
        {128, 0.05}, {256, 0.025}, {1024, 0.01}, {4096, 0.01}, {4096, 0.025}};
    std::map<std::tuple<std::size_t, int, int, double>, std::pair<double, double>> figures;
    const int n = reps(20);
    for (const Cloud* c : clouds) {
      for (const auto& [gn, res] : grids) {
        for (int threads : {1, 2}) {
          progress_->task(fmt::format("scale: {} points, {}^3 at {}, {} thread(s)", c->size(), gn,
                                      resolution_text(res), threads));
          const GridConfig g{gn, res, Origin::center()};
          InsertApp app(*c, g, threads);
          std::uint64_t seq = 0;
          WorkloadResult r;
          r.workload = "scale";
          r.points = c->size();
          r.label = fmt::format("{}; {}^3 voxels at {} ({:g} m), {} thread(s)", c->name, gn,
                                resolution_text(res), gn * res, threads);
          add_cycle_phases(r,
                           run_cycles(*app.cloud, app.camera, *c, 5, n, *progress_,
                                      static_cast<double>(c->size()) * 1.2e-8, seq),
                           false);
          const Pipeline& p = app.cloud->pipeline();
          r.voxels = p.active_voxels();
          check_counted(r, p, app.needs);
          r.model_bytes = p.model_bytes();
          const double ns_per_point = r.cycle_us.median * 1e3 / static_cast<double>(c->size());
          const double bytes_per_voxel = static_cast<double>(r.model_bytes) /
                                         static_cast<double>(std::max<std::size_t>(1, r.voxels));
          r.numbers.push_back({"n", gn});
          r.numbers.push_back({"resolution_m", res});
          r.numbers.push_back({"threads", threads});
          r.numbers.push_back({"blocks", static_cast<double>(p.store().live_blocks().size())});
          r.numbers.push_back({"ns_per_point", ns_per_point});
          r.numbers.push_back({"bytes_per_voxel", bytes_per_voxel});
          r.numbers.push_back(
              {"dropped_points", static_cast<double>(p.inserter_stats()[0].cycle.dropped())});
          r.peak_rss_bytes = peak_rss_bytes();
          figures[{c->size(), gn, threads, res}] = {ns_per_point, bytes_per_voxel};
          report.workloads.push_back(std::move(r));
        }
      }
    }
    for (int threads : {1, 2}) {
      const double a = figures[{small_cloud().size(), 256, threads, 0.025}].first;
      const double b = figures[{c1m_->size(), 256, threads, 0.025}].first;
      report.targets.push_back(
          {fmt::format("scale: cost per point, 1M / 44k points (256^3, {} thread(s))", threads),
           b / a, "<=", 1.5, "x"});
    }
    for (const Cloud* c : clouds) {
      const double at256 = figures[{c->size(), 256, 1, 0.025}].second;
      const double at4096_1cm = figures[{c->size(), 4096, 1, 0.01}].second;
      const double at4096_25mm = figures[{c->size(), 4096, 1, 0.025}].second;
      const double at1024_1cm = figures[{c->size(), 1024, 1, 0.01}].second;
      report.targets.push_back({fmt::format("scale: memory per occupied voxel, n = 4096 at 1 cm / "
                                            "n = 256 at 2.5 cm ({} points)",
                                            c->size()),
                                at4096_1cm / at256, "<=", 1.5, "x"});
      report.targets.push_back({fmt::format("scale: memory per occupied voxel, n = 4096 / n = 256, "
                                            "both at 2.5 cm ({} points)",
                                            c->size()),
                                at4096_25mm / at256, "<=", 1.5, "x"});
      report.targets.push_back(
          {fmt::format("scale: memory per occupied voxel, n = 4096 / n = 1024, "
                       "both at 1 cm ({} points)",
                       c->size()),
           at4096_1cm / at1024_1cm, "<=", 1.5, "x"});
    }
  }

  const BenchOptions& o_;
  std::FILE* progress_out_;
  Progress* progress_ = nullptr;
  std::optional<Cloud> small_, full_, c10k_, c1m_;
  std::vector<float> fill_x_, fill_y_, fill_z_;
  double active_us_ = 0.0, dense_us_ = 0.0, dense_array_us_ = 0.0;
  bool process_target_added_ = false;
  bool report_allocations_ = false;
};

}  // namespace

std::span<const std::string_view> bench_workload_names() {
  return kWorkloads;
}

bool bench_has_pcl() {
  return SC_HAVE_PCL_PEER != 0;
}
bool bench_has_octomap() {
  return SC_HAVE_OCTOMAP_PEER != 0;
}

BenchReport run_bench(const BenchOptions& options, std::FILE* progress) {
  Bench bench(options, progress);
  return bench.run();
}

}  // namespace sc::cli
