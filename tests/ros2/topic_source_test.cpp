// Devices fed from ROS 2 topics: good messages become frames with the device's fields; a
// message that disagrees with itself or with the device is dropped, counted and explained; a
// stepped run refuses a live source.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <thread>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/ros2_bridge.hpp"
#include "sensorclouds/app/runner.hpp"
#include "tests/ros2/peer_cloud.hpp"
#include "tests/ros2/ros2_test_support.hpp"

namespace sc::app {
namespace {

using namespace std::chrono_literals;
using ::testing::HasSubstr;

template <class W>
void wait_matched(const W& w) {
  ASSERT_TRUE(test::eventually([&] { return w.matched() > 0; }));
}

TEST(TopicSource, CloudsBecomeFramesAndBadLayoutsAreDroppedWithTheirReason) {
  auto p = std::make_shared<ros2::Participant>(ros2::ParticipantOptions{test::test_domain(), {}});
  Device dev("lidar", {{"x", FieldType::f32},
                       {"y", FieldType::f32},
                       {"z", FieldType::f32},
                       {"intensity", FieldType::u8},
                       {"ring", FieldType::u16}});
  TopicSource source(p, dev,
                     {"/lidar/points", TopicMessage::point_cloud2, ros2::default_qos(), 10.0, 100.0,
                      std::nullopt});
  EXPECT_TRUE(source.live());
  EXPECT_FALSE(source.next_time());
  EXPECT_THAT(source.describe(), HasSubstr("/lidar/points (sensor_msgs/msg/PointCloud2, reliable"));
  ros2::Writer<ros2::PointCloud2> w(*p, "/lidar/points", ros2::default_qos());
  wait_matched(w);
  test::PeerCloud cloud(500);
  cloud.fill(7);
  cloud.msg.header.stamp = {123, 500000000};
  w.write(cloud.msg);
  ASSERT_TRUE(test::eventually([&] { return source.counts().published == 1; }));
  const std::optional<PointFrame> f = dev.take();
  ASSERT_TRUE(f);
  EXPECT_EQ(f->count, 500u);
  EXPECT_DOUBLE_EQ(f->stamp_s, 23.5);  // the stamp less the epoch
  EXPECT_EQ(f->sequence, 1u);
  const auto* x = static_cast<const float*>(f->find("x")->data);
  EXPECT_FLOAT_EQ(x[499], 0.499f);
  // The cloud has no ring: the device's column is zero.
  const auto* ring = static_cast<const std::uint16_t*>(f->find("ring")->data);
  EXPECT_EQ(ring[0], 0);
  EXPECT_EQ(ring[499], 0);

  ros2::PointCloud2 bad = cloud.msg;
  bad.point_step = 8;  // z and intensity past it
  bad.row_step = 8 * bad.width;
  w.write(bad);
  ros2::PointCloud2 none = cloud.msg;
  none.fields._length = 0;
  w.write(none);
  ASSERT_TRUE(test::eventually([&] { return source.counts().dropped == 2; }));
  const TopicCounts c = source.counts();
  EXPECT_EQ(c.received, 3u);
  EXPECT_EQ(c.published, 1u);
  EXPECT_THAT(c.last_error, HasSubstr("PointCloud2 with none of device 'lidar''s fields"));
  EXPECT_FALSE(dev.take());  // nothing new reached the device
}

TEST(TopicSource, ScansAndImagesThatDoNotFitTheDeviceAreDropped) {
  auto p = std::make_shared<ros2::Participant>(ros2::ParticipantOptions{test::test_domain(), {}});
  Device laser("laser", {{"range", FieldType::f32}});
  laser.set_kind(FrameKind::laser_scan).set_laser({-1.0, 0.5, 5, 0.1, 10.0});
  TopicSource scans(
      p, laser, {"/scan", TopicMessage::laser_scan, ros2::default_qos(), 25.0, 0.0, std::nullopt});
  Device cam("cam", {{"depth", FieldType::f32}, {"rgb", FieldType::vec3f}});
  cam.set_kind(FrameKind::depth_image).set_intrinsics({4, 2, 2.0, 2.0, 2.0, 1.0});
  TopicSource images(
      p, cam, {"/cam/depth", TopicMessage::image, ros2::default_qos(), 30.0, 0.0, std::nullopt});
  ros2::Writer<ros2::LaserScan> ws(*p, "/scan", ros2::default_qos());
  ros2::Writer<ros2::Image> wi(*p, "/cam/depth", ros2::default_qos());
  wait_matched(ws);
  wait_matched(wi);

  std::vector<float> ranges = {1.0f, 20.0f, 2.0f, NAN, 3.0f};
  ros2::LaserScan scan{};
  scan.header.stamp = {1, 0};
  scan.angle_min = -1.0f;
  scan.angle_increment = 0.5f;
  scan.range_min = 0.1f;
  scan.range_max = 10.0f;
  scan.ranges = ros2::borrow<dds_sequence_float>(std::span(ranges));
  ws.write(scan);
  scan.ranges._length = 4;  // one beam short
  ws.write(scan);
  ASSERT_TRUE(test::eventually([&] { return scans.counts().received == 2; }));
  EXPECT_EQ(scans.counts().published, 1u);
  EXPECT_THAT(scans.counts().last_error,
              HasSubstr("LaserScan with 4 ranges; device 'laser' has 5"));
  const std::optional<PointFrame> sf = laser.take();
  ASSERT_TRUE(sf);
  const auto* r = static_cast<const float*>(sf->find("range")->data);
  EXPECT_FLOAT_EQ(r[0], 1.0f);
  EXPECT_TRUE(std::isnan(r[1]));  // past range_max
  EXPECT_TRUE(std::isnan(r[3]));

  std::vector<std::uint16_t> mm = {1000, 0, 2000, 3000, 500, 600, 700, 800};
  static char k16[] = "16UC1";
  ros2::Image img{};
  img.header.stamp = {2, 0};
  img.width = 4;
  img.height = 2;
  img.encoding = k16;
  img.step = 8;
  img.data = ros2::borrow<dds_sequence_uint8>(
      std::span(reinterpret_cast<std::uint8_t*>(mm.data()), mm.size() * 2));
  wi.write(img);
  ros2::Image wrong = img;
  wrong.width = 2;  // not the device's 4 x 2
  wrong.step = 4;
  wrong.data._length = 8;
  wi.write(wrong);
  static char rgb8[] = "rgb8";
  ros2::Image colour = img;
  colour.encoding = rgb8;
  wi.write(colour);
  ASSERT_TRUE(test::eventually([&] { return images.counts().received == 3; }));
  EXPECT_EQ(images.counts().published, 1u);
  EXPECT_EQ(images.counts().dropped, 2u);
  EXPECT_THAT(images.counts().last_error, HasSubstr("not 'rgb8'"));
  const std::optional<PointFrame> df = cam.take();
  ASSERT_TRUE(df);
  const auto* d = static_cast<const float*>(df->find("depth")->data);
  EXPECT_FLOAT_EQ(d[0], 1.0f);
  EXPECT_TRUE(std::isnan(d[1]));
  EXPECT_FLOAT_EQ(d[7], 0.8f);
  const auto* rgb = static_cast<const float*>(df->find("rgb")->data);
  EXPECT_TRUE(std::isnan(rgb[0]));  // not in the messages
  EXPECT_EQ(df->width, 4u);
  EXPECT_EQ(df->height, 2u);
}

TEST(TopicSource, ALaserTopicForADeviceThatIsNoLaserIsRefused) {
  auto p = std::make_shared<ros2::Participant>(ros2::ParticipantOptions{test::test_domain(), {}});
  Device dev("cam", {{"depth", FieldType::f32}});
  dev.set_kind(FrameKind::depth_image);
  EXPECT_THROW(TopicSource(p, dev,
                           {"/scan", TopicMessage::laser_scan, ros2::default_qos(), 25.0, 0.0,
                            std::nullopt}),
               std::invalid_argument);
  EXPECT_THROW(
      TopicSource(p, dev,
                  {"bad topic", TopicMessage::image, ros2::default_qos(), 25.0, 0.0, std::nullopt}),
      ros2::DdsError);
}

TEST(TopicSource, AStepRunRefusesADeviceFedByATopic) {
  auto p = std::make_shared<ros2::Participant>(ros2::ParticipantOptions{test::test_domain(), {}});
  LoadOptions l;
  l.replace_source = [&](Device& d, std::unique_ptr<Source> original) -> std::unique_ptr<Source> {
    return std::make_unique<TopicSource>(
        p, d,
        TopicSourceOptions{"/scan", TopicMessage::laser_scan, ros2::sensor_data_qos(),
                           original->rate_hz(), 0.0, std::nullopt});
  };
  const auto app = Application::load_text(R"(
grid: {voxels: 64, resolution: 0.1, origin: center}
devices:
  - name: laser
    source: {sim: laser}
    inserters: [laser_scan]
)",
                                          "test.yaml", ".", l);
  RunOptions r;
  r.stepped = true;
  r.max_cycles = 3;
  try {
    run(*app, r);
    FAIL() << "a stepped run took a topic";
  } catch (const std::invalid_argument& e) {
    EXPECT_THAT(e.what(), HasSubstr("device 'laser' is fed by ROS 2 topic /scan"));
    EXPECT_THAT(e.what(), HasSubstr("real time"));
  }
  EXPECT_THAT(app->describe(), HasSubstr("ROS 2 topic /scan (sensor_msgs/msg/LaserScan, best "
                                         "effort, 25 Hz)"));
}

}  // namespace
}  // namespace sc::app
