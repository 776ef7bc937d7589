// --record DIR then replay DIR reproduces the model bit for bit: every field of every active
// voxel after every cycle, for the cell as shipped, with a device mounted on the moving arm and
// with a recording whose frames each bring their own viewpoint, and every persistent field of
// every voxel the model holds for a log-odds map.
#include <fmt/core.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <map>

#include "app_test_util.hpp"
#include "pcd_recording.hpp"
#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/embedded_cell.hpp"
#include "sensorclouds/app/model_snapshot.hpp"
#include "sensorclouds/app/recorder.hpp"
#include "sensorclouds/app/runner.hpp"
#include "sensorclouds/app/sources.hpp"
#include "sensorclouds/io/pcd.hpp"

namespace sc::app {
namespace {

constexpr std::uint64_t kCycles = 15;

using Snapshotter = ModelSnapshot (*)(const Pipeline&);
ModelSnapshot active_snapshot(const Pipeline& p) { return snapshot(p); }

std::vector<ModelSnapshot> record(const std::string& yaml, const std::filesystem::path& dir,
                                  Snapshotter take = active_snapshot) {
  const auto app = Application::load_text(yaml, "app.yaml", ".");
  std::vector<ModelSnapshot> out;
  RunOptions o;
  o.stepped = true;
  o.max_cycles = kCycles;
  o.record_dir = dir;
  o.on_cycle = [&](const Application& a, const CycleReport&) { out.push_back(take(a.pipeline())); };
  run(*app, o);
  return out;
}

void expect_replay_matches(const std::filesystem::path& dir,
                           const std::vector<ModelSnapshot>& recorded,
                           Snapshotter take = active_snapshot) {
  const auto app = load_recording(dir);
  for (const AppDevice& d : app->devices()) EXPECT_FALSE(d.simulated) << d.device->name();
  std::size_t i = 0;
  ReplayOptions o;
  o.fast = true;
  o.on_cycle = [&](const Application& a, const CycleReport&) {
    ASSERT_LT(i, recorded.size());
    EXPECT_EQ(first_difference(take(a.pipeline()), recorded[i]), "") << "cycle " << i;
    ++i;
  };
  const RunSummary s = replay(*app, dir, o);
  EXPECT_EQ(s.cycles, recorded.size());
  EXPECT_EQ(i, recorded.size());
}

TEST(RecordReplay, TheCellReplaysBitForBit) {
  test::TempDir tmp;
  const std::vector<ModelSnapshot> recorded =
      record(std::string(embedded_cell_yaml()), tmp.path() / "log");
  ASSERT_EQ(recorded.size(), kCycles);
  EXPECT_GT(recorded.back().voxels.size(), 10000u);
  // The log holds each frame the cycles took, once.
  const std::vector<RecordedCycle> cycles = read_cycles(tmp.path() / "log");
  ASSERT_EQ(cycles.size(), kCycles);
  std::size_t frames = 0;
  for (const RecordedCycle& c : cycles) frames += c.frames.size();
  EXPECT_EQ(io::FrameLogReader(tmp.path() / "log").size(), frames);
  EXPECT_EQ(cycles.front().frames.size(), 3u);  // every sensor's frame 0 at t = 0
  expect_replay_matches(tmp.path() / "log", recorded);
}

TEST(RecordReplay, ADeviceOnTheMovingArmReplaysBitForBit) {
  // The laser rides on the arm's flange: its pose comes from the kinematics at each frame's
  // stamp, in the recording and in the replay.
  std::string yaml(embedded_cell_yaml());
  const std::string from = "    source: {sim: laser}\n";
  const std::size_t at = yaml.find(from);
  ASSERT_NE(at, std::string::npos);
  yaml.insert(at + from.size(),
              "    mount: {link: flange, position: [0, 0, 0.05], rpy_deg: [0, 90, 0]}\n");
  test::TempDir tmp;
  const std::vector<ModelSnapshot> recorded = record(yaml, tmp.path() / "log");
  expect_replay_matches(tmp.path() / "log", recorded);
}

TEST(RecordReplay, ALogOddsMapReplaysBitForBitBeyondTheActiveVoxels) {
  // Free space carved by the laser's rays lives on in voxels no ray reaches in a later cycle:
  // the whole persistent map is compared, not only the voxels active in the cycle.
  // Three clouds in turn, each a wall of points in another place, seen from the origin.
  test::TempDir tmp;
  for (int k = 0; k < 3; ++k) {
    std::vector<float> x, y, z;
    for (int i = 0; i < 40; ++i)
      for (int j = 0; j < 40; ++j) {
        x.push_back(1.0f + 0.5f * static_cast<float>(k));
        y.push_back(-0.5f + 0.025f * static_cast<float>(i) + 0.8f * static_cast<float>(k - 1));
        z.push_back(0.2f + 0.025f * static_cast<float>(j));
      }
    io::write_pcd(tmp.path() / fmt::format("c{}.pcd", k), io::PcdCloud::from_xyz(x, y, z),
                  io::PcdEncoding::kBinary);
  }
  const std::string yaml = fmt::format(R"(
devices:
  - name: cam
    source: {{pcd: ["{0}/c0.pcd", "{0}/c1.pcd", "{0}/c2.pcd"], rate: 30}}
    inserters: [{{module: occupancy_rays, max_range: 4}}]
aggregators:
  - {{module: log_odds, fields: [occupancy], prob_hit: 0.8}}
)",
                                       tmp.path().string());
  const std::vector<ModelSnapshot> recorded = record(yaml, tmp.path() / "log", persistent_snapshot);
  ASSERT_EQ(recorded.size(), kCycles);
  const ModelSnapshot& last = recorded.back();
  ASSERT_EQ(last.fields.size(), 1u);
  EXPECT_EQ(last.fields[0].name, "occupancy");
  // The map grows beyond one cycle's voxels, and its values change from cycle to cycle.
  const auto app = Application::load_text(yaml, "app.yaml", ".");
  RunOptions o;
  o.stepped = true;
  o.max_cycles = kCycles;
  std::size_t active = 0;
  float checked = 0.0f;
  o.on_cycle = [&](const Application& a, const CycleReport&) {
    const ModelSnapshot s = snapshot(a.pipeline(), {"occupancy"});
    active = s.voxels.size();
    // The map's bytes for an active voxel are the value the pipeline reports for it.
    const ModelSnapshot p = persistent_snapshot(a.pipeline());
    for (std::size_t i = 0; i < s.voxels.size(); i += 97) {
      const auto at = std::find(p.voxels.begin(), p.voxels.end(), s.voxels[i]);
      ASSERT_NE(at, p.voxels.end());
      float v = 0.0f;
      std::memcpy(&v, p.fields[0].bytes.data() + 4 * static_cast<std::size_t>(at - p.voxels.begin()), 4);
      float w = 0.0f;
      std::memcpy(&w, s.fields[0].bytes.data() + 4 * i, 4);
      ASSERT_EQ(std::memcmp(&v, &w, 4), 0) << "voxel " << i;
      checked += 1.0f;
    }
  };
  run(*app, o);
  EXPECT_GT(checked, 10.0f);
  EXPECT_GT(last.voxels.size(), 2 * active);
  EXPECT_NE(first_difference(recorded.front(), recorded.back()), "");
  expect_replay_matches(tmp.path() / "log", recorded, persistent_snapshot);
}

// How many of the replay's cycles differ from the recorded run's.
std::size_t replay_differences(const std::filesystem::path& dir,
                               const std::vector<ModelSnapshot>& recorded) {
  const auto app = load_recording(dir);
  std::size_t i = 0, differ = 0;
  ReplayOptions o;
  o.fast = true;
  o.on_cycle = [&](const Application& a, const CycleReport&) {
    if (i < recorded.size() && !first_difference(snapshot(a.pipeline()), recorded[i]).empty())
      ++differ;
    ++i;
  };
  replay(*app, dir, o);
  return differ;
}

TEST(RecordReplay, FramesWithTheirOwnViewpointReplayBitForBit) {
  // A user's recording whose camera moves from file to file (each file's VIEWPOINT): the log
  // keeps every frame's pose (poses.csv), and the replay places each frame where the run did.
  test::TempDir tmp;
  const sim::RobotCell cell;
  const std::vector<sim::DepthCamera> cameras = {
      test::recording_camera(64, 48, {2.0, 1.2, 2.8}, 208.5, 39.0),
      test::recording_camera(64, 48, {1.5, -1.5, 2.5}, 193.6, 26.6)};
  std::string files;
  for (int i = 0; i < 6; ++i) {
    const std::string name = fmt::format("f{}.pcd", i);
    test::write_recording(tmp.path() / "rec", cell, cameras[static_cast<std::size_t>(i % 2)],
                          {i / 30.0}, "", {name});
    files += fmt::format("{}\"{}\"", i == 0 ? "" : ", ", (tmp.path() / "rec" / name).string());
  }
  const std::string yaml =
      fmt::format(R"(grid: {{voxels: 256, resolution: 0.025, origin: [-3.21, -3.205, -0.61]}}
devices:
  - name: cam0
    source: {{pcd: [{}], rate: 30}}
    mount: viewpoint
    inserters: [points]
aggregators:
  - {{module: mean, fields: [x, y, z]}}
)",
                  files);
  const std::vector<ModelSnapshot> recorded = record(yaml, tmp.path() / "log");
  ASSERT_EQ(recorded.size(), kCycles);
  EXPECT_GT(recorded[1].voxels.size(), 500u);
  EXPECT_NE(first_difference(recorded[0], recorded[1]), "") << "the two viewpoints see apart";

  const std::map<std::string, RecordedPoses> poses = read_recorded_poses(tmp.path() / "log");
  ASSERT_EQ(poses.count("cam0"), 1u);
  const RecordedPoses& cam = poses.at("cam0");
  ASSERT_EQ(cam.poses.size(), kCycles) << "one frame a cycle, the six files looping";
  for (std::size_t i = 0; i < kCycles; ++i) {
    // The VIEWPOINT went through a quaternion in the file: the pose within rounding.
    EXPECT_TRUE(cam.poses[i].isApprox(cameras[i % 2].T_world_sensor, 1e-9)) << "frame " << i;
    EXPECT_DOUBLE_EQ(cam.stamps_s[i], static_cast<double>(i) / 30.0) << "frame " << i;
  }
  expect_replay_matches(tmp.path() / "log", recorded);
  const auto app = load_recording(tmp.path() / "log");
  EXPECT_NE(app->describe().find(fmt::format("as recorded, per frame ({} poses", kCycles)),
            std::string::npos)
      << app->describe();

  // Without the poses every frame would land at the first one's: the comparison sees it.
  std::filesystem::remove(tmp.path() / "log" / "poses.csv");
  EXPECT_EQ(replay_differences(tmp.path() / "log", recorded), kCycles / 2) << "the odd frames";
}

TEST(RecordReplay, ADamagedPosesFileIsNamedWithItsLine) {
  test::TempDir tmp;
  std::filesystem::create_directories(tmp.path());
  const std::string header = std::string(kPosesHeader) + "\n";
  const std::string row = "cam0,0,0.5,1,0,0,0.1,0,1,0,0.2,0,0,1,0.3\n";
  const auto error_of = [&](const std::string& text) -> std::string {
    std::ofstream(tmp.path() / "poses.csv", std::ios::binary) << text;
    try {
      read_recorded_poses(tmp.path());
    } catch (const io::FileError& e) {
      return e.what();
    }
    return "";
  };
  EXPECT_EQ(error_of(header + row), "");
  EXPECT_NE(error_of("device,stamp\n" + row).find("poses.csv:1"), std::string::npos);
  EXPECT_NE(error_of(header + row + "cam0,1,0.6,1,0,0\n").find("poses.csv:3: expected 15"),
            std::string::npos)
      << error_of(header + row + "cam0,1,0.6,1,0,0\n");
  EXPECT_NE(error_of(header + "cam0,0,0.5,1,0,0,nan,0,1,0,0.2,0,0,1,0.3\n").find("not a finite"),
            std::string::npos);
  EXPECT_NE(error_of(header + "cam0,0,0.5,2,0,0,0,0,1,0,0,0,0,1,0\n").find("orthonormal"),
            std::string::npos);
  EXPECT_NE(error_of(header + row + "cam0,1,0.4,1,0,0,0,0,1,0,0,0,0,1,0\n").find("back in time"),
            std::string::npos);
}

TEST(RecordReplay, RecordingIntoAnExistingLogIsRefused) {
  test::TempDir tmp;
  record(std::string(embedded_cell_yaml()).replace(0, 0, ""), tmp.path() / "log");
  EXPECT_THROW(record(std::string(embedded_cell_yaml()), tmp.path() / "log"), io::FileError);
}

}  // namespace
}  // namespace sc::app
