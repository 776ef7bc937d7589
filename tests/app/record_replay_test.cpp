// --record DIR then replay DIR reproduces the model bit for bit: every field of every active
// voxel after every cycle, for the cell as shipped and with a device mounted on the moving arm.
#include <gtest/gtest.h>

#include "app_test_util.hpp"
#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/embedded_cell.hpp"
#include "sensorclouds/app/model_snapshot.hpp"
#include "sensorclouds/app/recorder.hpp"
#include "sensorclouds/app/runner.hpp"

namespace sc::app {
namespace {

constexpr std::uint64_t kCycles = 15;

std::vector<ModelSnapshot> record(const std::string& yaml, const std::filesystem::path& dir) {
  const auto app = Application::load_text(yaml, "app.yaml", ".");
  std::vector<ModelSnapshot> out;
  RunOptions o;
  o.stepped = true;
  o.max_cycles = kCycles;
  o.record_dir = dir;
  o.on_cycle = [&](const Application& a, const CycleReport&) {
    out.push_back(snapshot(a.pipeline()));
  };
  run(*app, o);
  return out;
}

void expect_replay_matches(const std::filesystem::path& dir,
                           const std::vector<ModelSnapshot>& recorded) {
  const auto app = load_recording(dir);
  for (const AppDevice& d : app->devices()) EXPECT_FALSE(d.simulated) << d.device->name();
  std::size_t i = 0;
  ReplayOptions o;
  o.fast = true;
  o.on_cycle = [&](const Application& a, const CycleReport&) {
    ASSERT_LT(i, recorded.size());
    EXPECT_EQ(first_difference(snapshot(a.pipeline()), recorded[i]), "") << "cycle " << i;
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

TEST(RecordReplay, RecordingIntoAnExistingLogIsRefused) {
  test::TempDir tmp;
  record(std::string(embedded_cell_yaml()).replace(0, 0, ""), tmp.path() / "log");
  EXPECT_THROW(record(std::string(embedded_cell_yaml()), tmp.path() / "log"), io::FileError);
}

}  // namespace
}  // namespace sc::app
