// --record DIR then replay DIR reproduces the model bit for bit: every field of every active
// voxel after every cycle, for the cell as shipped and with a device mounted on the moving arm,
// and every persistent field of every voxel the model holds for a log-odds map.
#include <fmt/core.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>

#include "app_test_util.hpp"
#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/embedded_cell.hpp"
#include "sensorclouds/app/model_snapshot.hpp"
#include "sensorclouds/app/recorder.hpp"
#include "sensorclouds/app/runner.hpp"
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

TEST(RecordReplay, RecordingIntoAnExistingLogIsRefused) {
  test::TempDir tmp;
  record(std::string(embedded_cell_yaml()).replace(0, 0, ""), tmp.path() / "log");
  EXPECT_THROW(record(std::string(embedded_cell_yaml()), tmp.path() / "log"), io::FileError);
}

}  // namespace
}  // namespace sc::app
