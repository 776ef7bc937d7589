// The DDS transport: ROS 2's topic names, and clouds through Cyclone DDS in one process and
// from a second process over loopback, checked value for value.
#include "sensorclouds/ros2/dds.hpp"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <condition_variable>
#include <mutex>
#include <set>
#include <thread>

#include "tests/ros2/peer_cloud.hpp"
#include "tests/ros2/ros2_test_support.hpp"

extern char** environ;

namespace sc::ros2 {
namespace {

using namespace std::chrono_literals;

TEST(Ros2Dds, TopicNamesAreRos2s) {
  EXPECT_EQ(dds_topic_name("/points"), "rt/points");
  EXPECT_EQ(dds_topic_name("cam/depth/image_raw"), "rt/cam/depth/image_raw");
  for (const char* bad : {"", "/", "a//b", "a/", "1abc", "a b", "caf\xc3\xa9"})
    EXPECT_THROW(dds_topic_name(bad), DdsError) << bad;
}

// Collects the frames a reader hands over.
struct Received {
  std::mutex mutex;
  std::condition_variable changed;
  std::set<std::uint32_t> good, bad;
  void add(const PointCloud2& msg) {
    OwnedFrame f;
    const CloudLayout l = check_layout(msg);
    to_frame(msg, l, l.frame_fields(), f);
    const auto m = static_cast<std::uint32_t>(msg.header.stamp.sec);
    std::lock_guard lock(mutex);
    (test::PeerCloud::matches(f, m) ? good : bad).insert(m);
    changed.notify_all();
  }
  bool wait_for(std::size_t n, std::chrono::seconds limit) {
    std::unique_lock lock(mutex);
    return changed.wait_for(lock, limit, [&] { return good.size() + bad.size() >= n; });
  }
};

TEST(Ros2Dds, CloudsArriveWholeBetweenParticipantsOfOneProcess) {
  Participant a({test::test_domain(), {}});
  Participant b({test::test_domain(), {}});
  Received got;
  Reader<PointCloud2> reader(b, "/in_process", default_qos(),
                             [&](const PointCloud2& m, double) { got.add(m); });
  Writer<PointCloud2> writer(a, "/in_process", default_qos());
  for (int i = 0; i < 200 && writer.matched() == 0; ++i) std::this_thread::sleep_for(10ms);
  ASSERT_EQ(writer.matched(), 1u);
  test::PeerCloud cloud(1000);
  for (std::uint32_t m = 0; m < 5; ++m) {
    cloud.fill(m);
    writer.write(cloud.msg);
  }
  ASSERT_TRUE(got.wait_for(5, 10s));
  EXPECT_EQ(got.good, (std::set<std::uint32_t>{0, 1, 2, 3, 4}));
  EXPECT_TRUE(got.bad.empty());
  EXPECT_EQ(reader.counts().messages, 5u);
}

TEST(Ros2Dds, LargeCloudsFromAnotherProcessArriveWholeOverLoopback) {
  const std::uint32_t domain = test::test_domain();
  Participant p({domain, {}});
  Received got;
  Qos qos = default_qos();
  qos.depth = 10;
  qos.transient_local = true;  // as the peer's writer
  Reader<PointCloud2> reader(p, "/from_peer", qos,
                             [&](const PointCloud2& m, double) { got.add(m); });
  const std::string d = std::to_string(domain);
  std::vector<std::string> args = {SC_ROS2_PEER, d, "/from_peer", "10", "300000"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  ASSERT_EQ(posix_spawn(&pid, SC_ROS2_PEER, nullptr, nullptr, argv.data(), environ), 0);
  const bool all = got.wait_for(10, 30s);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << status;
  ASSERT_TRUE(all) << got.good.size() << " good, " << got.bad.size() << " bad";
  EXPECT_EQ(got.good.size(), 10u);
  EXPECT_TRUE(got.bad.empty());
}

}  // namespace
}  // namespace sc::ros2
