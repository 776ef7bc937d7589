// Users' own recordings: a folder of PCD files in time order with their stamps from a CSV, each
// frame posed by its file's VIEWPOINT. The recordings are the simulated cell's camera frames
// written by the test; the answers come from the simulator (its stamps, its ray casts) and from
// the files themselves.
#include <fmt/core.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <map>

#include "app_test_util.hpp"
#include "pcd_recording.hpp"
#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/config_error.hpp"
#include "sensorclouds/app/model_snapshot.hpp"
#include "sensorclouds/app/runner.hpp"

namespace sc::app {
namespace {

namespace fs = std::filesystem;

// A fixed camera over the cell, and the same one moved (for frames with their own VIEWPOINT).
sim::DepthCamera small_camera() {
  return test::recording_camera(64, 48, {2.0, 1.2, 2.8}, 208.5, 39.0);
}
sim::DepthCamera moved_camera() {
  return test::recording_camera(64, 48, {1.5, -1.5, 2.5}, 193.6, 26.6);
}

// The grid is offset from the cell's walls (at +-3 m, on voxel boundaries for a centred grid).
std::string app_yaml(const std::string& source, const std::string& mount = "viewpoint") {
  return fmt::format(R"(grid: {{voxels: 256, resolution: 0.025, origin: [-3.21, -3.205, -0.61]}}
devices:
  - name: cam0
    source: {}
    mount: {}
    inserters: [{{module: points, points: n_cam0}}]
aggregators:
  - {{module: mean, fields: [x, y, z]}}
  - {{module: count, fields: [n_cam0]}}
)",
                     source, mount);
}

std::string read_all(const fs::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// Frame by frame: one cycle at each CSV stamp, in the CSV's order (not the files' names), each
// frame the data of the file its row names, stamped with the row's time.
TEST(Recordings, FramesArriveAtTheirCsvStampsInTimeOrder) {
  test::TempDir tmp;
  const sim::RobotCell cell;
  const std::vector<double> stamps = {2.0, 2.04, 2.07, 2.1};
  const std::vector<std::string> names = {"c.pcd", "a.pcd", "d.pcd", "b.pcd"};
  const std::vector<fs::path> files =
      test::write_recording(tmp.path() / "rec", cell, small_camera(), stamps, "stamps.csv", names);
  const auto app = Application::load_text(
      app_yaml(R"({pcd: {files: "rec/*.pcd", stamps: rec/stamps.csv}})"), "rec.yaml", tmp.path());
  ASSERT_EQ(app->next_frame_time(), 2.0);
  // The median interval: 0.03 s.
  EXPECT_NEAR(*app->devices()[0].source->rate_hz(), 1.0 / 0.03, 1e-6);
  EXPECT_FALSE(app->devices()[0].device->moving()) << "one camera pose: a fixed mount";

  std::vector<double> cycles;
  RunOptions o;
  o.frame_steps = true;
  o.on_cycle = [&](const Application& a, const CycleReport& report) {
    const std::size_t i = cycles.size();
    cycles.push_back(report.stamp_s());
    ASSERT_LT(i, files.size());
    const DeviceCycle& d = report.devices()[0];
    EXPECT_TRUE(d.took);
    EXPECT_EQ(d.stamp_s, stamps[i]);
    const std::optional<PointFrame> f = a.devices()[0].device->current();
    ASSERT_TRUE(f.has_value());
    const io::PcdCloud pcd = io::read_pcd(files[i]);
    ASSERT_EQ(f->count, pcd.size());
    EXPECT_EQ(f->width, pcd.width());
    EXPECT_EQ(f->height, pcd.height());
    const auto x = pcd.column<float>("x");
    EXPECT_EQ(std::memcmp(f->find("x")->data, x.data(), x.size_bytes()), 0)
        << "frame " << i << " is not " << files[i];
  };
  const RunSummary s = run(*app, o);
  EXPECT_EQ(cycles, stamps);
  EXPECT_EQ(s.cycles, stamps.size()) << "ends when the recording does";
}

// A rate instead of stamps: the files in name order at j / rate, once through.
TEST(Recordings, ARateInsteadOfStampsPlaysTheFilesInNameOrderOnce) {
  test::TempDir tmp;
  const sim::RobotCell cell;
  const std::vector<fs::path> files =
      test::write_recording(tmp.path() / "rec", cell, small_camera(), {0.0, 0.1, 0.2}, "");
  const auto app = Application::load_text(
      app_yaml(R"({pcd: {files: "rec/frame_*.pcd", rate: 30}})"), "rec.yaml", tmp.path());
  std::vector<double> stamps;
  RunOptions o;
  o.frame_steps = true;
  o.on_cycle = [&](const Application&, const CycleReport& r) {
    stamps.push_back(r.devices()[0].stamp_s);
  };
  run(*app, o);
  EXPECT_EQ(stamps, (std::vector<double>{0.0, 1.0 / 30.0, 2.0 / 30.0}));
}

// Two frames from two camera poses, each file's VIEWPOINT its own: every voxel's points (count
// and mean) are those of the simulator's ray hits of that frame's camera.
TEST(Recordings, EachFramesViewpointPutsItsPointsWhereTheSimulatorSawThem) {
  test::TempDir tmp;
  const sim::RobotCell cell;
  const std::vector<sim::DepthCamera> cameras = {small_camera(), moved_camera()};
  const std::vector<double> stamps = {1.0, 1.1};
  std::string rows = "file,stamp_s\n";
  for (std::size_t i = 0; i < cameras.size(); ++i) {
    const std::string name = fmt::format("f{}.pcd", i);
    test::write_recording(tmp.path() / "rec", cell, cameras[i], {stamps[i]}, "", {name});
    rows += fmt::format("{},{}\n", name, stamps[i]);
  }
  std::ofstream(tmp.path() / "rec" / "stamps.csv") << rows;
  const auto app = Application::load_text(
      app_yaml(R"({pcd: {files: "rec/*.pcd", stamps: rec/stamps.csv}})"), "rec.yaml", tmp.path());
  ASSERT_TRUE(app->devices()[0].device->moving()) << "two poses: one per frame";
  EXPECT_NE(app->describe().find("each file's VIEWPOINT"), std::string::npos) << app->describe();

  const Grid& grid = app->pipeline().grid();
  std::size_t frame = 0;
  RunOptions o;
  o.frame_steps = true;
  o.on_cycle = [&](const Application& a, const CycleReport&) {
    // The simulator's answer: each pixel's ray cast into the cell at the frame's time.
    const sim::DepthCamera& cam = cameras[frame];
    const sim::Scene scene = cell.scene_at(stamps[frame]);
    struct Sum {
      Eigen::Vector3d p = Eigen::Vector3d::Zero();
      std::uint32_t n = 0;
    };
    std::map<std::array<int, 3>, Sum> expected;
    for (int v = 0; v < cam.intrinsics.height; ++v) {
      for (int u = 0; u < cam.intrinsics.width; ++u) {
        double z_per_t = 0.0;
        const sim::Ray ray = cam.pixel_ray_world(u, v, &z_per_t);
        const sim::Hit hit = scene.cast(ray);
        if (!hit || !(hit.t * z_per_t >= 0.3 && hit.t * z_per_t <= 8.0)) continue;
        const Eigen::Vector3d p = ray.origin + hit.t * ray.direction;
        const Eigen::Vector3d g = (p - grid.min_corner_m()) / grid.resolution_m();
        const std::array<int, 3> key = {static_cast<int>(std::floor(g.x())),
                                        static_cast<int>(std::floor(g.y())),
                                        static_cast<int>(std::floor(g.z()))};
        if (std::min({key[0], key[1], key[2]}) < 0 ||
            std::max({key[0], key[1], key[2]}) >= grid.n())
          continue;  // outside the model's grid
        Sum& s = expected[key];
        s.p += p;
        ++s.n;
      }
    }
    const ModelSnapshot snap = snapshot(a.pipeline(), {"x", "y", "z", "n_cam0"});
    ASSERT_EQ(snap.fields.size(), 4u);
    const auto value = [&](std::size_t f, std::size_t i) {
      float out = 0.0f;
      std::memcpy(&out, snap.fields[f].bytes.data() + 4 * i, 4);
      return out;
    };
    std::size_t same_count = 0, mean_off = 0;
    for (std::size_t i = 0; i < snap.voxels.size(); ++i) {
      const VoxelIndex& w = snap.voxels[i];
      const auto it = expected.find({w.x, w.y, w.z});
      if (it == expected.end()) continue;
      std::uint32_t n = 0;
      std::memcpy(&n, snap.fields[3].bytes.data() + 4 * i, 4);
      if (n != it->second.n) continue;  // a point on a voxel boundary, rounded the other way
      ++same_count;
      const Eigen::Vector3d mean = it->second.p / it->second.n;
      const Eigen::Vector3d got(value(0, i), value(1, i), value(2, i));
      mean_off += (got - mean).norm() > 1e-4 ? 1 : 0;
    }
    EXPECT_GT(expected.size(), 500u);
    EXPECT_GE(same_count, expected.size() * 99 / 100)
        << "frame " << frame << ": " << same_count << " of " << expected.size() << " voxels";
    EXPECT_NEAR(static_cast<double>(snap.voxels.size()), static_cast<double>(expected.size()),
                0.01 * static_cast<double>(expected.size()))
        << "frame " << frame;
    EXPECT_EQ(mean_off, 0u) << "frame " << frame;
    ++frame;
  };
  run(*app, o);
  EXPECT_EQ(frame, 2u);
}

// --- what a recording must not be ----------------------------------------------------------

class RecordingErrors : public ::testing::Test {
 protected:
  void SetUp() override {
    const sim::RobotCell cell(robot::ControllerParams{}, false);
    files_ = test::write_recording(dir_.path() / "rec", cell, small_camera(), {0.0, 0.5, 1.0}, "");
  }

  std::string text(const std::string& source = R"({pcd: {files: "rec/*.pcd", stamps: rec/s.csv}})",
                   const std::string& mount = "viewpoint") {
    return app_yaml(source, mount);
  }

  // Loads with `csv` as rec/s.csv; returns the error's text (fails the test if it loads).
  std::string error_of(const std::string& yaml, const std::string& csv = "") {
    if (!csv.empty()) std::ofstream(dir_.path() / "rec" / "s.csv") << csv;
    try {
      Application::load_text(yaml, "app.yaml", dir_.path());
    } catch (const ConfigError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.find('\n'), std::string::npos) << "one line: " << what;
      EXPECT_TRUE(what.starts_with("app.yaml:")) << what;
      return what;
    }
    ADD_FAILURE() << "loaded without an error:\n" << yaml << csv;
    return {};
  }

  fs::path csv_path() const { return dir_.path() / "rec" / "s.csv"; }

  test::TempDir dir_;
  std::vector<fs::path> files_;
};

TEST_F(RecordingErrors, TheValidRecordingLoads) {
  std::ofstream(csv_path()) << "file,stamp_s\nframe_0000.pcd,0\nframe_0001.pcd,0.5\n"
                               "frame_0002.pcd,1\n";
  EXPECT_NO_THROW(Application::load_text(text(), "app.yaml", dir_.path()));
}

// Each mistake in the CSV: one line naming the CSV, the line at fault and what is wrong.
TEST_F(RecordingErrors, EachCsvMistakeNamesTheCsvAndItsLine) {
  struct Case {
    std::string csv;
    std::size_t line;
    std::string says;
  };
  const std::string ok0 = "frame_0000.pcd,0\n", ok1 = "frame_0001.pcd,0.5\n",
                    ok2 = "frame_0002.pcd,1\n";
  const std::vector<Case> cases = {
      {"name,time\n" + ok0 + ok1 + ok2, 1, "the header 'file,stamp_s'"},
      {ok0 + ok1 + ok2, 1, "the header 'file,stamp_s'"},
      {"file,stamp_s\n" + ok0 + "frame_0001.pcd,0.5s\n" + ok2, 3, "'0.5s' is not a number"},
      {"file,stamp_s\n" + ok0 + "frame_0001.pcd\n" + ok2, 3, "expected 'file,stamp_s'"},
      {"file,stamp_s\n" + ok0 + "frame_0001.pcd,nan\n" + ok2, 3, "'nan' is not finite"},
      {"file,stamp_s\n" + ok0 + ok1 + "frame_0002.pcd,inf\n", 4, "'inf' is not finite"},
      {"file,stamp_s\n" + ok0 + ok1 + "frame_0002.pcd,0.5\n", 4, "is not after the previous"},
      {"file,stamp_s\n" + ok1 + ok0 + ok2, 3, "is not after the previous"},
      {"file,stamp_s\n" + ok0 + ok1 + "frame_0009.pcd,1\n", 4, "'frame_0009.pcd' does not exist"},
      {"file,stamp_s\n" + ok0 + ok1 + "frame_0001.pcd,1\n", 4, "listed twice"},
  };
  for (const Case& c : cases) {
    const std::string what = error_of(text(), c.csv);
    EXPECT_NE(what.find(fmt::format("{}:{}: ", csv_path().string(), c.line)), std::string::npos)
        << c.csv << " -> " << what;
    EXPECT_NE(what.find(c.says), std::string::npos) << c.csv << " -> " << what;
    EXPECT_NE(what.find("devices[0].source.pcd.stamps"), std::string::npos) << what;
  }
}

// The CSV and the files pattern must name the same files.
TEST_F(RecordingErrors, AFileWithoutARowOrARowOutsideThePatternIsNamed) {
  const std::string missing =
      error_of(text(), "file,stamp_s\nframe_0000.pcd,0\nframe_0002.pcd,1\n");
  EXPECT_NE(missing.find(csv_path().string() + ": no row for"), std::string::npos) << missing;
  EXPECT_NE(missing.find("frame_0001.pcd"), std::string::npos) << missing;

  fs::copy_file(files_[0], dir_.path() / "rec" / "extra.pcd");
  const std::string outside = error_of(
      text(R"({pcd: {files: "rec/frame_*.pcd", stamps: rec/s.csv}})"),
      "file,stamp_s\nframe_0000.pcd,0\nframe_0001.pcd,0.5\nframe_0002.pcd,1\nextra.pcd,2\n");
  EXPECT_NE(outside.find(csv_path().string() + ":5: 'extra.pcd' is not among"), std::string::npos)
      << outside;
}

TEST_F(RecordingErrors, APatternThatMatchesNothingIsNamed) {
  const std::string what = error_of(text(R"({pcd: {files: "rec/*.pcd_", rate: 30}})"));
  EXPECT_NE(what.find("devices[0].source.pcd.files"), std::string::npos) << what;
  EXPECT_NE(what.find("no file matches"), std::string::npos) << what;
}

TEST_F(RecordingErrors, StampsAndARateTogetherAreRefused) {
  std::ofstream(csv_path()) << "file,stamp_s\nframe_0000.pcd,0\nframe_0001.pcd,0.5\n"
                               "frame_0002.pcd,1\n";
  const std::string what =
      error_of(text(R"({pcd: {files: "rec/*.pcd", stamps: rec/s.csv, rate: 30}})"));
  EXPECT_NE(what.find("give stamps or a rate, not both"), std::string::npos) << what;
}

// mount: viewpoint needs a VIEWPOINT line in every file; the error names the file.
TEST_F(RecordingErrors, AFileWithoutAViewpointIsNamedUnderMountViewpoint) {
  std::string pcd = read_all(files_[1]);
  const std::size_t at = pcd.find("VIEWPOINT");
  ASSERT_NE(at, std::string::npos);
  pcd.erase(at, pcd.find('\n', at) + 1 - at);
  std::ofstream(files_[1], std::ios::binary) << pcd;
  const std::string yaml = text(R"({pcd: {files: "rec/*.pcd", rate: 30}})");
  const std::string what = error_of(yaml);
  EXPECT_NE(what.find(fmt::format("app.yaml:{}:", test::line_of(yaml, "mount:"))),
            std::string::npos)
      << what;
  EXPECT_NE(what.find(files_[1].string() + ": the header has no VIEWPOINT line"), std::string::npos)
      << what;
  // Without mount: viewpoint the file is fine (its viewpoint is not used).
  EXPECT_NO_THROW(Application::load_text(
      text(R"({pcd: {files: "rec/*.pcd", rate: 30}})", "{position: [0, 0, 0]}"), "app.yaml",
      dir_.path()));
}

TEST_F(RecordingErrors, MountViewpointNeedsPcdFiles) {
  const std::string what = error_of(R"(devices:
  - name: rgbd
    source: {sim: rgbd}
    mount: viewpoint
    inserters: [rgbd]
)");
  EXPECT_NE(what.find("app.yaml:4:"), std::string::npos) << what;
  EXPECT_NE(what.find("come from no PCD files"), std::string::npos) << what;
}

// A PCD device has no intrinsics: a region's detect: cannot become its point count, so the
// region must state the density that sensor must reach.
TEST_F(RecordingErrors, ADetectionCapabilityWithoutADensityIsRefusedForAPointCloudSensor) {
  const std::string base = text(R"({pcd: {files: "rec/*.pcd", rate: 30}})") + R"(safety:
  sensors: [{device: cam0, points: n_cam0}]
  regions:
    - name: door
      kind: protective
      box: {min: [-2.3, -2.6, 0.0], max: [-1.3, -1.6, 2.0]}
      detect: 0.2
)";
  const std::string what = error_of(base);
  EXPECT_NE(what.find(fmt::format("app.yaml:{}:", test::line_of(base, "- name: door"))),
            std::string::npos)
      << what;
  EXPECT_NE(what.find("safety sensor 'cam0' has no intrinsics or laser geometry"),
            std::string::npos)
      << what;
  const std::string with_density = base + "      density: {points: 12, cluster: 0.1}\n";
  const auto app = Application::load_text(with_density, "app.yaml", dir_.path());
  app->monitor()->before_cycle(0.0);
  EXPECT_EQ(app->monitor()->sensor_threshold(0, 0), 12u) << "the density the region states";
}

}  // namespace
}  // namespace sc::app
