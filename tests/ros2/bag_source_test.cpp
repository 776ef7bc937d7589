// ROS 2 recordings (rosbag2 MCAP) as a device's source, through a YAML application: a real
// lidar's PointCloud2 and LaserScans played in log-time order as fast as possible; a message
// that does not decode is dropped and counted; a truncated recording plays what it has; a
// topic of a type SensorClouds does not read, or no such topic, is refused naming the file.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/config_error.hpp"
#include "sensorclouds/app/ros2_bridge.hpp"
#include "sensorclouds/app/runner.hpp"
#include "sensorclouds/io/mcap.hpp"
#include "sensorclouds/ros2/cdr.hpp"
#include "tests/ros2/ros2_test_support.hpp"

namespace sc::app {
namespace {

using ::testing::HasSubstr;

constexpr std::uint64_t kT0 = 1714506077'000'000'000ull;

struct Bag {
  std::filesystem::path dir =
      std::filesystem::temp_directory_path() / fmt::format("sc_bag_test_{}", getpid());
  std::filesystem::path file = dir / "bag.mcap";
  Bag() {
    std::filesystem::create_directories(dir);
    const std::vector<std::byte> lidar = test::read_file_bytes(
        std::filesystem::path(SC_SHARED_DATA_DIR) / "ros2/lidar_pointcloud2.cdr");
    io::McapWriter w(file, "ros2", "zstd", 1 << 20);
    const auto cs = w.add_schema("sensor_msgs/msg/PointCloud2", "ros2msg", "");
    const auto ss = w.add_schema("sensor_msgs/msg/LaserScan", "ros2msg", "");
    const auto str = w.add_schema("std_msgs/msg/String", "ros2msg", "string data");
    const auto points = w.add_channel(cs, "/lidar/points", "cdr");
    const auto scan = w.add_channel(ss, "/scan", "cdr");
    const auto chatter = w.add_channel(str, "/chatter", "cdr");
    std::vector<float> ranges(90);
    for (int j = 0; j < 12; ++j) {
      const std::uint64_t t = kT0 + static_cast<std::uint64_t>(j) * 50'000'000ull;  // 20 Hz
      if (j % 2 == 0) w.write(points, t, lidar);                                    // 10 Hz
      for (std::size_t i = 0; i < ranges.size(); ++i)
        ranges[i] = 1.0f + 0.01f * static_cast<float>(i) + static_cast<float>(j);
      ros2::LaserScan s{};
      s.header.stamp = ros2::to_time(static_cast<double>(t) * 1e-9);
      static char frame[] = "laser";
      s.header.frame_id = frame;
      s.angle_min = -0.785f;
      s.angle_increment = 0.0175f;
      s.angle_max = s.angle_min + 89 * s.angle_increment;
      s.range_min = 0.1f;
      s.range_max = 30.0f;
      s.ranges = ros2::borrow<dds_sequence_float>(std::span(ranges));
      std::vector<std::byte> bytes = ros2::encode(s);
      if (j == 5) bytes.resize(bytes.size() / 2);  // one message cut short
      w.write(scan, t, bytes);
      const std::byte hello[] = {std::byte{0}, std::byte{1}, std::byte{0}, std::byte{0}};
      w.write(chatter, t, hello);
    }
  }
  ~Bag() { std::filesystem::remove_all(dir); }
  std::unique_ptr<Application> load(const std::string& devices) const {
    return Application::load_text(
        fmt::format("grid: {{voxels: 256, resolution: 0.1, origin: center}}\n"
                    "aggregators: [{{module: mean, fields: [x, y, z]}}]\ndevices:\n{}",
                    devices),
        "bag.yaml", dir);
  }
};

TEST(BagSource, ARecordingsTopicsPlayIntoDevicesAndABadMessageIsDropped) {
  const Bag bag;
  const auto app = bag.load(R"(  - name: lidar
    source: {mcap: bag.mcap, topic: /lidar/points}
    inserters: [{module: points}]
  - name: laser
    source: {mcap: bag.mcap, topic: /scan}
    inserters: [laser_scan]
)");
  const auto& lidar = dynamic_cast<const BagSource&>(*app->devices()[0].source);
  const auto& laser = dynamic_cast<const BagSource&>(*app->devices()[1].source);
  EXPECT_EQ(lidar.message_count(), 6u);
  EXPECT_NEAR(*lidar.rate_hz(), 10.0, 1e-6);
  EXPECT_EQ(app->devices()[0].device->fields().size(), 6u);  // x y z intensity ring timestamp
  EXPECT_EQ(app->devices()[1].device->kind(), FrameKind::laser_scan);
  EXPECT_EQ(app->devices()[1].device->laser()->beams, 90u);
  EXPECT_THAT(app->describe(), HasSubstr("topic /lidar/points (sensor_msgs/msg/PointCloud2, 6 "
                                         "messages, 10 Hz)"));
  RunOptions r;
  r.frame_steps = true;
  std::size_t most = 0;  // the lidar's cycles touch many voxels, the laser's few
  r.on_cycle = [&](const Application& a, const CycleReport&) {
    most = std::max(most, a.pipeline().active_voxels());
  };
  const RunSummary s = run(*app, r);
  EXPECT_EQ(s.frames[0].second, 6u);
  EXPECT_EQ(s.frames[1].second, 11u);  // 12 less the one cut short
  EXPECT_EQ(laser.counts().dropped, 1u);
  EXPECT_THAT(laser.counts().last_error, HasSubstr("sensor_msgs/msg/LaserScan"));
  EXPECT_EQ(lidar.counts().published, 6u);
  EXPECT_NEAR(s.sim_s, static_cast<double>(kT0) * 1e-9 + 0.55, 1e-6);
  // The lidar's real points fall into the model (many share a 10 cm voxel, many lie outside
  // the 25.6 m grid).
  EXPECT_GT(most, 1000u);
}

TEST(BagSource, TopicsOfOtherTypesOrNoneAreRefusedNamingTheFile) {
  const Bag bag;
  try {
    bag.load(
        "  - name: c\n    source: {mcap: bag.mcap, topic: /chatter}\n    inserters: [{module: "
        "points}]\n");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("bag.yaml:5"));
    EXPECT_THAT(e.what(), HasSubstr("its messages are 'std_msgs/msg/String'"));
  }
  try {
    bag.load(
        "  - name: c\n    source: {mcap: bag.mcap, topic: /nope}\n    inserters: [{module: "
        "points}]\n");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(),
                HasSubstr("no such topic (the recording has /lidar/points, /scan, /chatter)"));
  }
}

TEST(BagSource, ATruncatedRecordingPlaysWhatItHas) {
  const Bag bag;
  std::vector<std::byte> b = test::read_file_bytes(bag.file);
  // Its closing records cut off (no closing magic): every message is there.
  b.resize(b.size() - 20);
  const auto write = [&] {
    std::ofstream out(bag.file, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
  };
  write();
  const std::string lidar =
      "  - name: lidar\n    source: {mcap: bag.mcap, topic: /lidar/points}\n    inserters: "
      "[{module: points}]\n";
  RunOptions r;
  r.frame_steps = true;
  {
    const auto app = bag.load(lidar);
    EXPECT_THAT(app->describe(), HasSubstr("truncated: no closing magic bytes"));
    EXPECT_EQ(run(*app, r).frames[0].second, 6u);
  }
  // Cut in the middle (a chunk cut short is lost whole): the chunks before it play.
  b.resize(b.size() / 2);
  write();
  const auto app = bag.load(lidar);
  EXPECT_THAT(app->describe(), HasSubstr("truncated: the record at byte"));
  const std::uint64_t frames = run(*app, r).frames[0].second;
  EXPECT_GT(frames, 0u);
  EXPECT_LT(frames, 6u);
}

}  // namespace
}  // namespace sc::app
