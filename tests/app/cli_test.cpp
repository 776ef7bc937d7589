// The commands through the binary: exit codes, messages, help.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <iterator>
#include <string>

#include "app_test_util.hpp"
#include "pcd_recording.hpp"

namespace {

struct Result {
  int code = -1;
  std::string output;  // stdout and stderr
};

Result run(const std::string& args) {
  const std::string cmd = std::string(SC_SENSORCLOUDS_EXE) + " " + args + " 2>&1";
  Result r;
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) r.output.append(buf, n);
  const int status = pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

TEST(Cli, ABadConfigExitsTwoWithFileLineAndKey) {
  sc::app::test::TempDir tmp;
  const std::string text =
      "devices:\n  - name: cam\n    source: {sim: rgbd}\n    inserters: [rgdb]\n";
  const std::filesystem::path file = tmp.path() / "bad.yaml";
  std::ofstream(file) << text;
  const Result r = run("run " + file.string() + " --duration 1");
  EXPECT_EQ(r.code, 2) << r.output;
  // The simulated RGB-D camera keeps its own name, so "cam" on line 2 is at fault.
  EXPECT_NE(r.output.find(file.string() + ":2:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("devices[0].name"), std::string::npos) << r.output;
  const Result d = run("describe " + file.string());
  EXPECT_EQ(d.code, 2) << d.output;
}

TEST(Cli, AnUnknownInserterNamesItsLine) {
  sc::app::test::TempDir tmp;
  const std::string text = "devices:\n  - source: {sim: rgbd}\n    inserters: [rgdb]\n";
  const std::filesystem::path file = tmp.path() / "bad.yaml";
  std::ofstream(file) << text;
  const Result r = run("describe " + file.string());
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find(file.string() + ":3:"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("unknown inserter 'rgdb'"), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find('\n'), r.output.size() - 1) << "one line: " << r.output;
}

TEST(Cli, DescribeNamesTheStagesOfTheShippedCell) {
  const Result r = run(std::string("describe ") + SC_SOURCE_DIR + "/configs/cell.yaml");
  EXPECT_EQ(r.code, 0) << r.output;
  for (const char* s : {"thermal/thermal_projection", "mean(x,y,z)", "human  u8  frame"})
    EXPECT_NE(r.output.find(s), std::string::npos) << s;
}

TEST(Cli, HelpShowsExamples) {
  for (const char* cmd : {"demo", "run", "replay", "describe"}) {
    const Result r = run(std::string(cmd) + " --help");
    EXPECT_EQ(r.code, 0) << cmd;
    EXPECT_NE(r.output.find("Example"), std::string::npos) << cmd << ": " << r.output;
  }
}

TEST(Cli, RecordThenReplayAndEvents) {
  sc::app::test::TempDir tmp;
  const std::string log = (tmp.path() / "log").string();
  const std::string events = (tmp.path() / "ev.jsonl").string();
  const Result rec = run("run " + std::string(SC_SOURCE_DIR) +
                         "/configs/cell.yaml --as-fast-as-possible --cycles 6 --record " + log +
                         " --events " + events);
  ASSERT_EQ(rec.code, 0) << rec.output;
  std::ifstream in(events);
  std::size_t lines = 0;
  for (std::string line; std::getline(in, line); ++lines) {
    EXPECT_TRUE(line.starts_with("{\"cycle\":")) << line;
    EXPECT_NE(line.find("\"human\":"), std::string::npos) << line;
    EXPECT_NE(line.find("\"rgbd\":{\"frames\":1"), std::string::npos) << line;
  }
  EXPECT_EQ(lines, 6u);
  const Result rep = run("replay " + log + " --fast");
  EXPECT_EQ(rep.code, 0) << rep.output;
  EXPECT_NE(rep.output.find("replay 6/6 cycles"), std::string::npos) << rep.output;
}

// --view on run and replay serves the viewer (on a port the system picks) and says where; a
// malformed address is refused before anything runs, one that cannot be bound names itself.
TEST(Cli, RunAndReplayServeTheViewerAndABadAddressIsRefused) {
  sc::app::test::TempDir tmp;
  const std::string log = (tmp.path() / "log").string();
  const Result rec = run("run " + std::string(SC_SOURCE_DIR) +
                         "/configs/cell.yaml --as-fast-as-possible --cycles 6 --record " + log +
                         " --view 127.0.0.1:0");
  ASSERT_EQ(rec.code, 0) << rec.output;
  EXPECT_NE(rec.output.find("viewer: http://127.0.0.1:"), std::string::npos) << rec.output;
  EXPECT_NE(rec.output.find("captures sent to 0 clients"), std::string::npos) << rec.output;
  const Result rep = run("replay " + log + " --fast --view 127.0.0.1:0 --view-voxels 1000");
  EXPECT_EQ(rep.code, 0) << rep.output;
  EXPECT_NE(rep.output.find("viewer: http://127.0.0.1:"), std::string::npos) << rep.output;

  const Result bad = run("demo --view not-an-address");
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find("'not-an-address' is not HOST:PORT"), std::string::npos) << bad.output;
  EXPECT_EQ(bad.output.find("scanning"), std::string::npos) << bad.output;
  const Result port = run("run " + std::string(SC_SOURCE_DIR) +
                          "/configs/cell.yaml --cycles 1 --view 127.0.0.1:70000");
  EXPECT_EQ(port.code, 2) << port.output;
  const Result unbindable = run("run " + std::string(SC_SOURCE_DIR) +
                                "/configs/cell.yaml --cycles 1 --view 192.0.2.1:8765");
  EXPECT_EQ(unbindable.code, 1) << unbindable.output;
  EXPECT_NE(unbindable.output.find("cannot listen on 192.0.2.1:8765"), std::string::npos)
      << unbindable.output;
}

// The monitor's commands: scan writes a world, monitor reads it and writes one JSON line per
// change of state; a world for another grid exits 2 naming the file.
TEST(Cli, ScanThenMonitorWritesStateChanges) {
  sc::app::test::TempDir tmp;
  const std::string config = std::string(SC_SOURCE_DIR) + "/configs/monitor.yaml";
  const std::string world = (tmp.path() / "cell.scw").string();
  const Result scan = run("scan " + config + " --out " + world + " --until 2");
  ASSERT_EQ(scan.code, 0) << scan.output;
  EXPECT_NE(scan.output.find("static world: "), std::string::npos) << scan.output;
  const std::string events = (tmp.path() / "ev.jsonl").string();
  const Result mon = run("monitor " + config + " --world " + world +
                         " --as-fast-as-possible --duration 1 --events " + events);
  ASSERT_EQ(mon.code, 0) << mon.output;
  std::ifstream in(events);
  std::string first;
  std::getline(in, first);
  // Starting in STOP is no change; clear for the hold time, it runs.
  EXPECT_TRUE(first.starts_with("{\"t\":0.500,\"state\":\"RUN\"")) << first;
  EXPECT_NE(mon.output.find("safety: "), std::string::npos) << mon.output;

  const std::string other = (tmp.path() / "other.yaml").string();
  std::ifstream src(config);
  std::string text((std::istreambuf_iterator<char>(src)), std::istreambuf_iterator<char>());
  text.replace(text.find("resolution: 0.025"), 17, "resolution: 0.05");
  std::ofstream(other) << text;
  const Result bad = run("monitor " + other + " --world " + world + " --duration 1");
  EXPECT_EQ(bad.code, 2) << bad.output;
  EXPECT_NE(bad.output.find(world), std::string::npos) << bad.output;
  EXPECT_EQ(bad.output.find("RUN"), std::string::npos) << bad.output;
}

// Users' own recordings end to end: a camera's PCD files of the simulated cell (the person
// absent) scanned for their first second, then a recording of the person walking in through
// the door monitored frame by frame. The events' times are data times; STOP comes once the
// simulator says the body came into the watched region (the box grown by the detection
// margin), and no later than one frame after it entered the box itself; without the margin,
// after it entered; RUN never without a world.
TEST(Cli, ARecordingIsScannedThenMonitoredFrameByFrame) {
  namespace fs = std::filesystem;
  sc::app::test::TempDir tmp;
  // Off the arm's side, looking at the door: the person walks in through its view.
  const sc::sim::DepthCamera camera =
      sc::app::test::recording_camera(200, 150, {1.5, -1.5, 2.5}, 190.0, 24.0);
  std::vector<double> empty_stamps, walk_stamps;
  for (int k = 0; k <= 45; ++k) empty_stamps.push_back(k / 30.0);
  // Stamps as a real capture has them: not exactly periodic.
  for (int k = 0; k <= 48; ++k) walk_stamps.push_back(2.0 + k / 30.0 + 0.002 * ((k * 7) % 3 - 1));
  const sc::sim::RobotCell empty_cell(sc::robot::ControllerParams{}, false);
  const sc::sim::RobotCell cell;
  sc::app::test::write_recording(tmp.path() / "empty", empty_cell, camera, empty_stamps, "");
  sc::app::test::write_recording(tmp.path() / "walk", cell, camera, walk_stamps);

  const std::array<double, 3> lo = {-2.4, -2.7, 0.0}, hi = {-1.2, -1.5, 2.0};
  const double margin_m = 0.2;
  const auto app = [&](const std::string& name, const std::string& source, double margin) {
    const fs::path file = tmp.path() / name;
    std::ofstream(file) << fmt::format(R"(grid: {{voxels: 256, resolution: 0.025, origin: center}}
options: {{rate: 30}}
devices:
  - name: cam0
    source: {}
    mount: viewpoint
    inserters: [{{module: points, points: points_cam0}}]
aggregators:
  - {{module: mean, fields: [x, y, z]}}
  - {{module: count, fields: [points_cam0]}}
safety:
  detection_margin: {}
  sensors: [cam0]
  regions:
    - {{name: door, kind: protective, box: {{min: [{}, {}, {}], max: [{}, {}, {}]}},
       density: {{points: 8, cluster: 0.1}}}}
)",
                                       source, margin, lo[0], lo[1], lo[2], hi[0], hi[1], hi[2]);
    return file.string();
  };
  const std::string walk = R"({pcd: {files: "walk/*.pcd", stamps: walk/stamps.csv}})";
  const std::string scan_yaml =
      app("scan.yaml", R"({pcd: {files: "empty/*.pcd", rate: 30}})", margin_m);
  const std::string walk_yaml = app("walk.yaml", walk, margin_m);
  // The region watched as it is, without the margin that sees a body coming.
  const std::string tight_yaml = app("tight.yaml", walk, 0.0);

  const std::string world = (tmp.path() / "w.scw").string();
  const Result scan = run("scan " + scan_yaml + " --out " + world + " --until 1.0");
  ASSERT_EQ(scan.code, 0) << scan.output;
  EXPECT_NE(scan.output.find("from 31 cycles (1.00 s of data"), std::string::npos) << scan.output;

  // Without a world the monitor never runs the robot.
  const std::string blind = (tmp.path() / "blind.jsonl").string();
  const Result no_world = run("monitor " + walk_yaml + " --fast --events " + blind);
  ASSERT_EQ(no_world.code, 0) << no_world.output;
  std::ifstream blind_in(blind);
  for (std::string line; std::getline(blind_in, line);)
    EXPECT_EQ(line.find("\"state\":\"RUN\""), std::string::npos) << line;

  // The state changes of a monitor run: (t, state).
  const auto monitor = [&](const std::string& yaml, const std::string& out) {
    std::vector<std::pair<double, std::string>> changes;
    const Result mon = run("monitor " + yaml + " --world " + world + " --fast --events " + out);
    EXPECT_EQ(mon.code, 0) << mon.output;
    EXPECT_NE(mon.output.find("49 cycles"), std::string::npos) << "every frame: " << mon.output;
    std::ifstream in(out);
    for (std::string line; std::getline(in, line);) {
      const std::size_t t = line.find("\"t\":"), st = line.find("\"state\":\"");
      EXPECT_TRUE(t != std::string::npos && st != std::string::npos) << line;
      if (t == std::string::npos || st == std::string::npos) continue;
      changes.emplace_back(std::stod(line.substr(t + 4)),
                           line.substr(st + 9, line.find('"', st + 9) - st - 9));
    }
    return changes;
  };
  const auto changes = monitor(walk_yaml, (tmp.path() / "ev.jsonl").string());
  const auto tight = monitor(tight_yaml, (tmp.path() / "tight.jsonl").string());
  ASSERT_GE(changes.size(), 2u);
  ASSERT_GE(tight.size(), 2u);

  // Ground truth at the recording's stamps: the first frame with a point of the body within
  // the margin of the box (what the monitor watches), and inside the box itself.
  const auto body_within = [&](double t, double grow) {
    for (const sc::sim::Capsule& c : cell.person_capsules(t)) {
      for (int k = 0; k <= 64; ++k) {
        const Eigen::Vector3d p = c.a + (c.b - c.a) * (k / 64.0);
        double d2 = 0.0;
        for (int i = 0; i < 3; ++i) {
          const double out = std::max({lo[i] - p[i], 0.0, p[i] - hi[i]});
          d2 += out * out;
        }
        if (std::sqrt(d2) <= c.radius_m + grow) return true;
      }
    }
    return false;
  };
  double t_near = -1.0, t_enter = -1.0;
  for (const double t : walk_stamps) {
    if (t_near < 0.0 && body_within(t, margin_m)) t_near = t;
    if (t_enter < 0.0 && body_within(t, 0.0)) t_enter = t;
  }
  RecordProperty("body_near_s", std::to_string(t_near));
  RecordProperty("body_inside_s", std::to_string(t_enter));
  RecordProperty("stop_s", std::to_string(changes[1].first));
  RecordProperty("stop_without_margin_s", std::to_string(tight[1].first));
  ASSERT_GT(t_near, 2.6) << "the person must come after the monitor could run";
  ASSERT_GT(t_enter, 0.0) << "the person must enter the region within the recording";

  // RUN after the hold time from the first frame (clear, with a world), then STOP for the
  // person: not before they came near, at most one frame period after they entered (k = 1).
  EXPECT_EQ(changes[0].second, "RUN");
  EXPECT_NEAR(changes[0].first, walk_stamps.front() + 0.5, 1.0 / 30.0 + 1e-3);
  EXPECT_EQ(changes[1].second, "STOP");
  EXPECT_GE(changes[1].first, t_near - 1e-3);
  EXPECT_LE(changes[1].first, t_enter + 1.0 / 30.0 + 1e-3);
  // Without the margin the STOP comes after the body entered, once enough of it is inside to
  // make a cluster of the density's points (the intrusion the margin is there to see coming).
  EXPECT_EQ(tight[1].second, "STOP");
  EXPECT_GE(tight[1].first, t_enter - 1e-3);
  // The event's time is a frame's stamp (data time), to the event's millisecond.
  const double t_stop = changes[1].first;
  const double nearest = *std::min_element(
      walk_stamps.begin(), walk_stamps.end(),
      [&](double a, double b) { return std::abs(a - t_stop) < std::abs(b - t_stop); });
  EXPECT_NEAR(t_stop, nearest, 0.5e-3);
}

// The shipped example for recordings loads once its recording is there.
TEST(Cli, TheRecordingExampleDescribesItsRecording) {
  sc::app::test::TempDir tmp;
  const sc::sim::RobotCell cell(sc::robot::ControllerParams{}, false);
  sc::app::test::write_recording(
      tmp.path() / "rec" / "cam0", cell,
      sc::app::test::recording_camera(64, 48, {2.0, 1.2, 2.8}, 208.5, 39.0), {12.0, 12.04, 12.07});
  std::filesystem::copy_file(std::string(SC_SOURCE_DIR) + "/configs/recording.yaml",
                             tmp.path() / "recording.yaml");
  const Result r = run("describe " + (tmp.path() / "recording.yaml").string());
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("PCD 3 file(s)"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("stamped 12.000 to 12.070 s"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find("at its files' VIEWPOINT, fixed at (2.000, 1.200, 2.800)"),
            std::string::npos)
      << r.output;
}

}  // namespace
