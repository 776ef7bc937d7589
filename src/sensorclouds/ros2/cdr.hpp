// Serialized ROS 2 messages: the 4-byte encapsulation header (00 01 00 00: little-endian CDR,
// 00 00: big-endian), then the message in XCDR1, padded with zeros to a multiple of 4, as ROS
// 2's middlewares send it and a rosbag2 stores it. Cyclone DDS's own CDR stream does the work:
// a message is validated against its type (every length and bound, booleans 0 or 1) before a
// byte of it is read.
#pragma once

#include <cstddef>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "sensorclouds/ros2/messages.hpp"

namespace sc::ros2 {

/// Bytes that are not a message of the type: a precise reason, naming the type.
class CdrError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace detail {
void decode(std::span<const std::byte> bytes, const dds_topic_descriptor_t& type,
            std::string_view ros_name, void* sample, std::vector<std::byte>& scratch);
void encode(const void* sample, const dds_topic_descriptor_t& type, std::vector<std::byte>& out);
void free_sample(void* sample, const dds_topic_descriptor_t& type);
}  // namespace detail

/// A message that owns what its sequences and strings point to (as Cyclone allocates them).
/// Decoding into it again reuses that memory where it is large enough.
template <Message M>
class Owned {
 public:
  Owned() = default;
  Owned(const Owned&) = delete;
  Owned& operator=(const Owned&) = delete;
  ~Owned() { detail::free_sample(&msg_, MessageType<M>::descriptor()); }

  M& operator*() { return msg_; }
  const M& operator*() const { return msg_; }
  M* operator->() { return &msg_; }
  const M* operator->() const { return &msg_; }

  /// Replaces the message by the one serialized in `bytes`. Throws CdrError (the message is
  /// then empty).
  void decode(std::span<const std::byte> bytes) {
    detail::decode(bytes, MessageType<M>::descriptor(), MessageType<M>::ros_name, &msg_, scratch_);
  }

 private:
  M msg_{};
  std::vector<std::byte> scratch_;
};

/// Serializes a message (little-endian), replacing `out`'s contents.
template <Message M>
void encode(const M& msg, std::vector<std::byte>& out) {
  detail::encode(&msg, MessageType<M>::descriptor(), out);
}
template <Message M>
std::vector<std::byte> encode(const M& msg) {
  std::vector<std::byte> out;
  encode(msg, out);
  return out;
}

}  // namespace sc::ros2
