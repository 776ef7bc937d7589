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
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>

#include "sensorclouds/app/sources.hpp"
#include "sensorclouds/io/mcap.hpp"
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

/// Converts a message of this kind into `frame` for `device` (its fields: those the message lacks
/// are NaN or 0), with the checks of ros2/convert.hpp and the device's size (beams, pixels).
/// Returns the header's stamp (0: unstamped); throws ros2::MessageError (or CdrError) saying why.
double convert_message(TopicMessage kind, const void* msg, const Device& device,
                       const std::optional<ros2::ImageScale>& scale, OwnedFrame& frame);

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

/// A topic of a ROS 2 recording (a rosbag2 in MCAP, chunks uncompressed, zstd or lz4): its
/// messages in the file's order, message j due at its log time (seconds on the recording's
/// clock), each converted as a TopicSource converts it (the frame's stamp is the header's, the
/// log time where the header has none). What the device is comes from the recording: a
/// PointCloud2's fields (its first message's), a LaserScan's geometry (its first message's),
/// an Image's size and the camera from `camera_info`'s first message. A message that does not
/// decode or convert is dropped, counted and explained; a recording cut short plays what it
/// has (describe() says where it stops).
struct BagSourceOptions {
  std::filesystem::path file;
  std::string topic;
  std::string camera_info;      // an Image topic's CameraInfo topic in the recording, if any
  std::string field = "depth";  // an Image's values become this field
  std::optional<ros2::ImageScale> scale;
  bool loop = false;
};

class BagSource final : public Source {
 public:
  /// Throws std::invalid_argument naming the file and topic: no such topic (listing those
  /// there), a type SensorClouds does not read, not CDR, no message that converts.
  explicit BagSource(BagSourceOptions options);
  ~BagSource() override;
  const SourceGeometry& geometry() const { return geometry_; }
  std::string describe() const override;
  std::optional<double> next_time() const override;
  std::optional<double> rate_hz() const override { return rate_hz_; }
  void publish_next(Device& device) override;
  void skip_to(double t) override;
  TopicCounts counts() const;
  std::size_t message_count() const { return messages_.size(); }

 private:
  double time_of(std::size_t j) const;
  void advance();  // to the next message, round again when looping
  BagSourceOptions options_;
  std::unique_ptr<io::McapReader> bag_;
  TopicMessage message_ = TopicMessage::point_cloud2;
  std::vector<std::size_t> messages_;  // the topic's, indices into the reader's messages
  SourceGeometry geometry_;
  std::optional<double> rate_hz_;
  std::size_t next_ = 0;
  std::uint64_t loops_ = 0;
  std::uint64_t sequence_ = 0;
  TopicCounts counts_;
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
