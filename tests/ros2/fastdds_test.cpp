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

#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <sstream>
#include <thread>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/embedded_cell.hpp"
#include "sensorclouds/app/ros2_bridge.hpp"
#include "sensorclouds/app/ros2_outputs.hpp"
#include "sensorclouds/app/runner.hpp"
#include "sensorclouds/ros2/cdr.hpp"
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

// The monitored cell's voxel output as the monitor node publishes it (best effort, the sensor
// data profile), read by Fast DDS: the same header, fields and bytes as the message our own
// reader took at that stamp, and that cloud is the model (Ros2Outputs.* checks it against the
// pipeline value for value).
TEST(FastDds, ItReadsTheMonitorsVoxelOutput) {
  const std::uint32_t domain = test::test_domain();
  const auto app = Application::load_text(std::string(embedded_monitor_yaml()), "monitor.yaml", ".",
                                          LoadOptions{});
  ros2::Participant ours({domain, {}});
  ros2::Participant mirror({domain, {}});
  std::mutex mutex;
  std::map<std::pair<std::int32_t, std::uint32_t>, std::vector<std::byte>> seen;  // by stamp
  ros2::Reader<ros2::PointCloud2> reader(
      mirror, "/sensorclouds/voxels", ros2::sensor_data_qos(),
      [&](const ros2::PointCloud2& m, double) {
        std::lock_guard lock(mutex);
        seen[{m.header.stamp.sec, m.header.stamp.nanosec}] = ros2::encode(m);
      });
  Ros2OutputOptions o;
  o.cloud_rate_hz = 1000.0;
  o.epoch_s = 100.0;
  Ros2Outputs outputs(*app, ours, o);
  const std::filesystem::path out =
      std::filesystem::temp_directory_path() / fmt::format("sc_fastdds_voxels_{}.txt", getpid());
  const pid_t peer = spawn({SC_FASTDDS_PEER, "echo", std::to_string(domain),
                            "rt/sensorclouds/voxels", out, "best-effort"});
  // Cycles until Fast DDS has taken a cloud (best effort: those before its match are not kept).
  RunOptions r;
  r.stepped = true;
  r.max_cycles = 600;
  int status = 0;
  bool exited = false;
  std::atomic<bool> stop{false};
  r.stop = &stop;
  r.on_cycle = [&](const Application& a, const CycleReport& report) {
    const std::uint64_t before = outputs.stats().clouds;
    outputs.on_cycle(a, report);
    test::eventually([&] { return outputs.stats().clouds > before; });
    std::this_thread::sleep_for(20ms);
    if (waitpid(peer, &status, WNOHANG) == peer) {
      exited = true;
      stop = true;
    }
  };
  run(*app, r);
  if (!exited) {
    EXPECT_EQ(finish(peer, 15s), 0);
  }
  ASSERT_TRUE(!exited || (WIFEXITED(status) && WEXITSTATUS(status) == 0)) << status;
  std::ifstream in(out, std::ios::binary);
  ASSERT_TRUE(in);
  std::string head;
  std::getline(in, head);
  std::istringstream h(head);
  std::string word, frame;
  std::int32_t sec = 0;
  std::uint32_t nsec = 0, height = 0, width = 0, step = 0, row = 0;
  std::size_t nfields = 0;
  h >> word >> frame >> word >> sec >> nsec >> word >> height >> word >> width >> word >> step >>
      word >> row >> word >> nfields;
  EXPECT_EQ(frame, "world");
  std::vector<std::byte> ours_bytes;
  {
    std::lock_guard lock(mutex);
    ASSERT_TRUE(seen.count({sec, nsec})) << head;
    ours_bytes = seen[{sec, nsec}];
  }
  ros2::Owned<ros2::PointCloud2> mine;
  mine.decode(ours_bytes);
  EXPECT_EQ(width, mine->width);
  EXPECT_GT(width, 1000u);
  EXPECT_EQ(step, mine->point_step);
  ASSERT_EQ(nfields, mine->fields._length);
  for (std::size_t i = 0; i < nfields; ++i) {
    std::string line;
    std::getline(in, line);
    const ros2::PointField& f = mine->fields._buffer[i];
    EXPECT_EQ(line, fmt::format("field {} {} {} {}", f.name, f.offset, int{f.datatype}, f.count));
  }
  std::string line;
  std::getline(in, line);
  ASSERT_EQ(line, fmt::format("data {}", mine->data._length));
  std::vector<std::uint8_t> data(mine->data._length);
  in.read(reinterpret_cast<char*>(data.data()), static_cast<std::streamsize>(data.size()));
  EXPECT_EQ(std::memcmp(data.data(), mine->data._buffer, data.size()), 0);
  std::filesystem::remove(out);
}

}  // namespace
}  // namespace sc::app
