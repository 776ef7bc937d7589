// Devices and ROS 2 topics. A TopicSource feeds a device from a topic: each message, as it
// arrives on the reader's thread, is checked, converted and published into the device (its
// one producer); a message that disagrees with itself or with the device is dropped, counted,
// and its reason logged. A FramePublisher sends a device's frames as the messages a ROS 2
// driver would: LaserScan for a laser, Image (32FC1) with CameraInfo for a depth or thermal
// camera, PointCloud2 for points.
//
// Stamps: a message's header stamp (the DDS source time where the header has none) less the
// run's epoch is the frame's data time; a publisher adds the epoch back.
#pragma once

#include <array>
#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "sensorclouds/app/sources.hpp"
#include "sensorclouds/robot/robot_connection.hpp"
#include "sensorclouds/ros2/convert.hpp"
#include "sensorclouds/ros2/dds.hpp"

namespace sc::app {

/// What a topic carries for a device.
enum class TopicMessage { point_cloud2, laser_scan, image };
std::string_view name_of(TopicMessage m);
/// The message a device of this kind takes by default.
TopicMessage default_message(FrameKind kind);

struct TopicSourceOptions {
  std::string topic;
  TopicMessage message = TopicMessage::point_cloud2;
  ros2::Qos qos = ros2::sensor_data_qos();
  std::optional<double> rate_hz;  // the sensor's rate (the monitor's staleness rule)
  double epoch_s = 0.0;           // subtracted from every stamp
  /// Images: how pixel values become the device's field (depth: from the encoding).
  std::optional<ros2::ImageScale> scale;
};

/// Counts of a topic source, for status lines and tests.
struct TopicCounts {
  std::uint64_t received = 0;
  std::uint64_t published = 0;
  std::uint64_t dropped = 0;
  std::string last_error;  // why the last dropped message was dropped
};

class TopicSource final : public Source {
 public:
  TopicSource(std::shared_ptr<ros2::Participant> participant, Device& device,
              TopicSourceOptions options);
  ~TopicSource() override;
  std::string describe() const override;
  /// Frames come when they come: no timeline, and nothing for a stepped run.
  std::optional<double> next_time() const override { return std::nullopt; }
  std::optional<double> rate_hz() const override { return options_.rate_hz; }
  void publish_next(Device& /*device*/) override {}
  void skip_to(double /*t*/) override {}
  bool live() const override { return true; }
  TopicCounts counts() const;
  const ros2::RawReader& reader() const { return *reader_; }

 private:
  void on_message(const void* msg, double source_stamp_s);
  void drop(const std::string& why);

  std::shared_ptr<ros2::Participant> participant_;
  Device& device_;
  TopicSourceOptions options_;
  std::atomic<std::uint64_t> received_{0}, published_{0}, dropped_{0};
  mutable std::mutex error_mutex_;
  std::string last_error_;
  std::uint64_t sequence_ = 0;
  std::unique_ptr<ros2::RawReader> reader_;
};

/// Publishes a device's frames under `topic` (and `topic`'s camera_info beside an image:
/// "/cam/image" -> "/cam/camera_info", transient local, so a late subscriber gets it).
class FramePublisher {
 public:
  FramePublisher(ros2::Participant& participant, const Device& device, std::string topic,
                 const ros2::Qos& qos, double epoch_s);
  ~FramePublisher();
  void publish(const PointFrame& frame);
  TopicMessage message() const { return message_; }
  std::uint32_t matched() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  TopicMessage message_;
};

/// A robot connection that passes everything through and also publishes each command that
/// differs from the one before (sensorclouds_msgs/RobotCommand; reliable, transient local with
/// the last 64, so a follower that joins late catches up) from a thread of its own: the
/// caller's cycle only copies the command into a ring of 64.
class CommandRelay final : public robot::RobotConnection {
 public:
  CommandRelay(robot::RobotConnection& inner, ros2::Participant& participant, std::string topic,
               double epoch_s);
  ~CommandRelay() override;
  std::optional<robot::JointState> joint_state(double now_s) override {
    return inner_.joint_state(now_s);
  }
  void send(const robot::RobotCommand& command) override;
  double period_s() const override { return inner_.period_s(); }
  std::uint64_t published() const { return published_.load(); }

 private:
  void loop();
  robot::RobotConnection& inner_;
  double epoch_s_;
  ros2::Writer<ros2::RobotCommandMsg> writer_;
  std::mutex mutex_;
  std::condition_variable wake_;
  std::array<robot::RobotCommand, 64> ring_{};
  std::uint64_t head_ = 0, tail_ = 0;        // commands queued, commands written
  std::optional<robot::RobotCommand> last_;  // the cycle thread's
  bool stop_ = false;
  std::atomic<std::uint64_t> published_{0};
  std::thread thread_;
};

/// Follows the commands a CommandRelay publishes: each is sent to `controller`, with its stamp
/// in this node's data time.
class CommandFollower {
 public:
  CommandFollower(robot::RobotConnection& controller, ros2::Participant& participant,
                  std::string topic, double epoch_s);
  std::uint64_t received() const { return reader_.counts().messages; }

 private:
  ros2::Reader<ros2::RobotCommandMsg> reader_;
};

inline constexpr std::string_view kRobotCommandTopic = "/sensorclouds/robot_command";

/// "/a/b/image" -> "/a/b/camera_info" (ROS's image_transport convention).
std::string camera_info_topic(std::string_view image_topic);

}  // namespace sc::app
