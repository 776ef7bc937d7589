// The ROS 2 message types SensorClouds speaks, as the C structs Cyclone DDS's idlc makes of
// idl/*.idl, and what each is called: its DDS type name (what ROS 2's middlewares match on) and
// its ROS name (what a rosbag2 records as the topic's type).
#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <span>
#include <string_view>
#include <type_traits>

#include "diagnostic_msgs.h"
#include "sensor_msgs.h"
#include "sensorclouds_msgs.h"
#include "tf2_msgs.h"

namespace sc::ros2 {

using PointField = sensor_msgs_msg_dds__PointField_;
using PointCloud2 = sensor_msgs_msg_dds__PointCloud2_;
using LaserScan = sensor_msgs_msg_dds__LaserScan_;
using Image = sensor_msgs_msg_dds__Image_;
using CameraInfo = sensor_msgs_msg_dds__CameraInfo_;
using JointState = sensor_msgs_msg_dds__JointState_;
using TFMessage = tf2_msgs_msg_dds__TFMessage_;
using TransformStamped = geometry_msgs_msg_dds__TransformStamped_;
using DiagnosticArray = diagnostic_msgs_msg_dds__DiagnosticArray_;
using DiagnosticStatus = diagnostic_msgs_msg_dds__DiagnosticStatus_;
using KeyValue = diagnostic_msgs_msg_dds__KeyValue_;
using SafetyState = sensorclouds_msgs_msg_dds__SafetyState_;
using RobotCommandMsg = sensorclouds_msgs_msg_dds__RobotCommand_;
using Header = std_msgs_msg_dds__Header_;
using Time = builtin_interfaces_msg_dds__Time_;

/// A message type's descriptor and names.
template <class M>
struct MessageType;

#define SC_ROS2_MESSAGE_TYPE(M, C, ROS_NAME)                               \
  template <>                                                              \
  struct MessageType<M> {                                                  \
    static const dds_topic_descriptor_t& descriptor() { return C##_desc; } \
    static constexpr std::string_view ros_name = ROS_NAME;                 \
  }
SC_ROS2_MESSAGE_TYPE(PointCloud2, sensor_msgs_msg_dds__PointCloud2_, "sensor_msgs/msg/PointCloud2");
SC_ROS2_MESSAGE_TYPE(LaserScan, sensor_msgs_msg_dds__LaserScan_, "sensor_msgs/msg/LaserScan");
SC_ROS2_MESSAGE_TYPE(Image, sensor_msgs_msg_dds__Image_, "sensor_msgs/msg/Image");
SC_ROS2_MESSAGE_TYPE(CameraInfo, sensor_msgs_msg_dds__CameraInfo_, "sensor_msgs/msg/CameraInfo");
SC_ROS2_MESSAGE_TYPE(JointState, sensor_msgs_msg_dds__JointState_, "sensor_msgs/msg/JointState");
SC_ROS2_MESSAGE_TYPE(TFMessage, tf2_msgs_msg_dds__TFMessage_, "tf2_msgs/msg/TFMessage");
SC_ROS2_MESSAGE_TYPE(DiagnosticArray, diagnostic_msgs_msg_dds__DiagnosticArray_,
                     "diagnostic_msgs/msg/DiagnosticArray");
SC_ROS2_MESSAGE_TYPE(SafetyState, sensorclouds_msgs_msg_dds__SafetyState_,
                     "sensorclouds_msgs/msg/SafetyState");
SC_ROS2_MESSAGE_TYPE(RobotCommandMsg, sensorclouds_msgs_msg_dds__RobotCommand_,
                     "sensorclouds_msgs/msg/RobotCommand");
#undef SC_ROS2_MESSAGE_TYPE

template <class M>
concept Message = requires {
  MessageType<M>::ros_name;
};

/// A sequence of a message that points at memory the caller owns (for messages built to be
/// written: never freed through the message).
template <class Seq, class T>
Seq borrow(std::span<T> values) {
  Seq s{};
  s._maximum = s._length = static_cast<std::uint32_t>(values.size());
  s._buffer = const_cast<std::remove_const_t<T>*>(values.data());
  s._release = false;
  return s;
}

/// A ROS time stamp in seconds, and back (rounded to the nanosecond).
inline double seconds(const Time& t) {
  return t.sec + t.nanosec * 1e-9;
}
Time to_time(double seconds);

}  // namespace sc::ros2
