// A second process on the DDS domain, for the transport tests: publishes clouds whose every
// value follows from its point and message numbers, so the reader checks them field for field.
//   sc_ros2_peer DOMAIN TOPIC MESSAGES POINTS   publish MESSAGES clouds, reliable, then linger
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "sensorclouds/ros2/dds.hpp"
#include "sensorclouds/ros2/point_cloud2.hpp"
#include "tests/ros2/peer_cloud.hpp"

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: %s DOMAIN TOPIC MESSAGES POINTS\n", argv[0]);
    return 2;
  }
  using namespace sc::ros2;
  const auto domain = static_cast<std::uint32_t>(std::stoul(argv[1]));
  const std::string topic = argv[2];
  const int messages = std::stoi(argv[3]);
  const auto points = static_cast<std::size_t>(std::stoul(argv[4]));
  Participant p({domain, {}});
  Qos qos = default_qos();
  qos.depth = messages;
  // Matched here is not yet matched there: transient local, so that a reader that discovers
  // this writer after a message went out still gets it.
  qos.transient_local = true;
  Writer<PointCloud2> writer(p, topic, qos);
  for (int i = 0; i < 500 && writer.matched() == 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  if (writer.matched() == 0) {
    std::fprintf(stderr, "no reader matched %s in 10 s\n", topic.c_str());
    return 1;
  }
  sc::test::PeerCloud cloud(points);
  for (int m = 0; m < messages; ++m) {
    cloud.fill(static_cast<std::uint32_t>(m));
    writer.write(cloud.msg);
  }
  // Reliable delivery finishes while the writer exists: wait for the reader to say so.
  std::this_thread::sleep_for(std::chrono::seconds(2));
  return 0;
}
