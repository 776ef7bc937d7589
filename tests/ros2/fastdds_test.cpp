// Interoperation with the other DDS vendor ROS 2 ships, eProsima Fast DDS: its PointCloud2 and
// LaserScan (serialized by Fast CDR from the message definitions) become our devices' frames
// value for value, and our PointCloud2 read back by Fast DDS is ours field for field and byte for
// byte. Both sides bind to loopback only.
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "sensorclouds/app/ros2_bridge.hpp"
#include "tests/ros2/peer_cloud.hpp"
#include "tests/ros2/ros2_test_support.hpp"

extern char** environ;

namespace sc::app {
namespace {

using namespace std::chrono_literals;

pid_t spawn(std::vector<std::string> args) {
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  EXPECT_EQ(posix_spawn(&pid, SC_FASTDDS_PEER, nullptr, nullptr, argv.data(), environ), 0);
  return pid;
}

// The exit status, or -1 if it runs past `limit` (then killed).
int finish(pid_t pid, std::chrono::seconds limit) {
  const auto end = std::chrono::steady_clock::now() + limit;
  for (;;) {
    int status = 0;
    if (waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -2;
    if (std::chrono::steady_clock::now() > end) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(20ms);
  }
}

TEST(FastDds, ItsCloudsAndScansBecomeOurFramesValueForValue) {
  const std::uint32_t domain = test::test_domain();
  auto p = std::make_shared<ros2::Participant>(ros2::ParticipantOptions{domain, {}});
  Device cloud_dev("lidar", {{"x", FieldType::f32},
                             {"y", FieldType::f32},
                             {"z", FieldType::f32},
                             {"intensity", FieldType::u8}});
  Device laser("laser", {{"range", FieldType::f32}});
  laser.set_kind(FrameKind::laser_scan).set_laser({-1.0, 0.01, 200, 0.05, 20.0});
  ros2::Qos qos = ros2::default_qos();
  qos.depth = 10;
  qos.transient_local = true;  // as the peer's writers: what went out before discovery arrives
  TopicSource clouds(p, cloud_dev,
                     {"/fastdds/points", TopicMessage::point_cloud2, qos, 10.0, 0.0, std::nullopt});
  TopicSource scans(p, laser,
                    {"/fastdds/scan", TopicMessage::laser_scan, qos, 10.0, 0.0, std::nullopt});
  const pid_t peer = spawn({SC_FASTDDS_PEER, "publish", std::to_string(domain), "5"});
  std::set<std::uint32_t> clouds_ok, scans_ok;
  std::size_t bad = 0;
  const auto end = std::chrono::steady_clock::now() + 30s;
  const auto done = [&] { return clouds_ok.count(4) != 0 && scans_ok.count(4) != 0; };
  while (!done() && std::chrono::steady_clock::now() < end) {
    if (const auto f = cloud_dev.take()) {
      const auto m = static_cast<std::uint32_t>(std::lround(f->stamp_s) - 1);  // stamped m + 1
      OwnedFrame copy;
      copy.assign(*f);
      if (f->count == 10000 && test::PeerCloud::matches(copy, m)) {
        clouds_ok.insert(m);
      } else {
        ADD_FAILURE() << "cloud " << m << " of " << f->count << " points differs";
        ++bad;
      }
    }
    if (const auto f = laser.take()) {
      const auto m = static_cast<std::uint32_t>(std::lround(f->stamp_s) - 1);
      const auto* r = static_cast<const float*>(f->find("range")->data);
      bool same = f->count == 200;
      for (std::size_t i = 0; same && i < 200; ++i)
        same = r[i] == 1.0f + 0.01f * static_cast<float>(static_cast<std::uint32_t>(i) + m);
      if (same) {
        scans_ok.insert(m);
      } else {
        ADD_FAILURE() << "scan " << m << " of " << f->count << " ranges differs";
        ++bad;
      }
    }
    std::this_thread::sleep_for(1ms);
  }
  EXPECT_EQ(finish(peer, 30s), 0);
  EXPECT_EQ(bad, 0u);
  for (int i = 0; i < 200 && clouds.counts().received + scans.counts().received < 10; ++i)
    std::this_thread::sleep_for(10ms);
  // Reliable, keep last 10: every message arrives; the device keeps the newest, so a frame the
  // test did not take in time is replaced, never corrupted. The last one is always there.
  EXPECT_EQ(clouds.counts().published, 5u);
  EXPECT_EQ(scans.counts().published, 5u);
  EXPECT_EQ(clouds.counts().dropped + scans.counts().dropped, 0u)
      << clouds.counts().last_error << scans.counts().last_error;
  EXPECT_TRUE(clouds_ok.count(4)) << clouds_ok.size();
  EXPECT_TRUE(scans_ok.count(4)) << scans_ok.size();
}

TEST(FastDds, ItReadsOurCloudFieldForFieldAndByteForByte) {
  const std::uint32_t domain = test::test_domain();
  ros2::Participant p({domain, {}});
  ros2::Writer<ros2::PointCloud2> writer(p, "/sensorclouds/voxels", ros2::default_qos());
  const std::size_t n = 5000;
  std::vector<float> x(n), y(n), z(n), temperature(n);
  std::vector<std::uint32_t> count(n);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = 0.025f * static_cast<float>(i % 40);
    y[i] = 0.025f * static_cast<float>(i / 40);
    z[i] = 1.0f;
    temperature[i] = i % 3 == 0 ? NAN : 20.0f + 0.01f * static_cast<float>(i);
    count[i] = static_cast<std::uint32_t>(i * 3);
  }
  const FrameColumn cols[] = {{"x", FieldType::f32, x.data()},
                              {"y", FieldType::f32, y.data()},
                              {"z", FieldType::f32, z.data()},
                              {"temperature", FieldType::f32, temperature.data()},
                              {"count", FieldType::u32, count.data()}};
  ros2::CloudBuffer buffer;
  ros2::PointCloud2 cloud{};
  ros2::pack(cols, n, buffer, cloud);
  static char frame[] = "world";
  cloud.header = {{42, 7}, frame};
  const std::filesystem::path out =
      std::filesystem::temp_directory_path() / fmt::format("sc_fastdds_echo_{}.txt", getpid());
  const pid_t peer =
      spawn({SC_FASTDDS_PEER, "echo", std::to_string(domain), "rt/sensorclouds/voxels", out});
  // Volatile: written until the peer has taken one.
  int status = 0;
  for (int i = 0; i < 300 && waitpid(peer, &status, WNOHANG) == 0; ++i) {
    if (writer.matched() > 0) writer.write(cloud);
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  std::ifstream in(out, std::ios::binary);
  ASSERT_TRUE(in);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, fmt::format("frame world stamp 42 7 height 1 width {} point_step 20 row_step {} "
                              "fields 5",
                              n, n * 20));
  for (const char* expected : {"field x 0 7 1", "field y 4 7 1", "field z 8 7 1",
                               "field temperature 12 7 1", "field count 16 6 1"}) {
    std::getline(in, line);
    EXPECT_EQ(line, expected);
  }
  std::getline(in, line);
  EXPECT_EQ(line, fmt::format("data {}", n * 20));
  std::vector<std::uint8_t> data(n * 20);
  in.read(reinterpret_cast<char*>(data.data()), static_cast<std::streamsize>(data.size()));
  EXPECT_EQ(data, buffer.data);
  std::filesystem::remove(out);
}

}  // namespace
}  // namespace sc::app
