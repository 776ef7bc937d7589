// A transport on Cyclone DDS that ROS 2 nodes understand: topics "rt/<name>", ROS 2's type
// names and its QoS profiles. Messages are the idlc structs of messages.hpp.
//
// By default every participant binds to loopback only (no multicast, peers at 127.0.0.1), so
// nothing leaves the machine unless a configuration says so.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <thread>

#include "sensorclouds/ros2/messages.hpp"

namespace sc::ros2 {

class DdsError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// ROS 2's QoS profiles, as far as SensorClouds uses them.
struct Qos {
  bool reliable = true;
  std::int32_t depth = 10;       // keep last
  bool transient_local = false;  // late joiners get the last `depth` messages
  /// A reader's deadline: a writer silent longer than this counts as a missed deadline.
  std::optional<double> deadline_s;
  /// Automatic liveliness lease: a writer whose process went away is "not alive" after it.
  std::optional<double> lease_s;
};
/// rmw_qos_profile_sensor_data: best effort, keep last 5, volatile.
Qos sensor_data_qos();
/// rmw_qos_profile_default: reliable, keep last 10, volatile.
Qos default_qos();
/// tf_static: reliable, transient local, keep last 100 (tf2's static broadcaster).
Qos tf_static_qos();

/// The Cyclone DDS configuration used unless one is given: loopback only.
std::string loopback_config();

/// ROS 2's DDS topic name: "rt" + the topic ("/points" -> "rt/points", "points" ->
/// "rt/points"). Throws DdsError for an empty or malformed name.
std::string dds_topic_name(std::string_view ros_topic);

struct ParticipantOptions {
  std::uint32_t domain = 0;  // ROS_DOMAIN_ID
  std::string config;        // Cyclone XML; empty: loopback_config()
};

/// One DDS domain participant. Participants of one domain in one process share the domain's
/// configuration (the first one's).
class Participant {
 public:
  explicit Participant(const ParticipantOptions& options = {});
  ~Participant();
  Participant(const Participant&) = delete;
  Participant& operator=(const Participant&) = delete;
  dds_entity_t handle() const { return participant_; }
  std::uint32_t domain() const { return domain_; }
  /// The topic for a message type (created once per name and type).
  dds_entity_t topic(std::string_view ros_topic, const dds_topic_descriptor_t& type);

 private:
  void release_domain();
  std::uint32_t domain_;
  dds_entity_t domain_entity_ = 0;
  dds_entity_t participant_ = 0;
};

/// Writes messages of one type to one topic.
class RawWriter {
 public:
  RawWriter(Participant& p, std::string_view ros_topic, const dds_topic_descriptor_t& type,
            const Qos& qos);
  ~RawWriter();
  RawWriter(const RawWriter&) = delete;
  RawWriter& operator=(const RawWriter&) = delete;
  void write(const void* sample);
  /// Readers matched so far.
  std::uint32_t matched() const;
  const std::string& topic() const { return topic_; }

 private:
  dds_entity_t writer_;
  std::string topic_;
};

template <Message M>
class Writer : public RawWriter {
 public:
  Writer(Participant& p, std::string_view ros_topic, const Qos& qos)
      : RawWriter(p, ros_topic, MessageType<M>::descriptor(), qos) {}
  void write(const M& msg) { RawWriter::write(&msg); }
};

/// What a reader has seen, for health and tests.
struct ReaderCounts {
  std::uint64_t messages = 0;
  std::uint64_t lost = 0;               // samples the middleware reports lost
  std::uint64_t deadlines_missed = 0;   // requested deadline missed
  std::uint32_t writers_alive = 0;      // liveliness: matched writers alive now
  std::uint32_t writers_not_alive = 0;  // matched writers whose liveliness lapsed
};

/// Takes the messages of one topic on its own thread and hands each to a callback (on that
/// thread, in arrival order). The message is the middleware's: valid during the call only. An
/// exception from the callback is logged and the reader goes on.
class RawReader {
 public:
  using Callback = std::function<void(const void* sample, double source_stamp_s)>;
  RawReader(Participant& p, std::string_view ros_topic, const dds_topic_descriptor_t& type,
            const Qos& qos, Callback callback);
  ~RawReader();
  RawReader(const RawReader&) = delete;
  RawReader& operator=(const RawReader&) = delete;
  ReaderCounts counts() const;
  std::uint32_t matched() const;
  const std::string& topic() const { return topic_; }

 private:
  void loop();
  dds_entity_t reader_ = 0;
  dds_entity_t waitset_ = 0;
  dds_entity_t guard_ = 0;
  std::string topic_;
  Callback callback_;
  std::atomic<std::uint64_t> messages_{0};
  std::thread thread_;
};

template <Message M>
class Reader : public RawReader {
 public:
  Reader(Participant& p, std::string_view ros_topic, const Qos& qos,
         std::function<void(const M&, double source_stamp_s)> callback)
      : RawReader(p, ros_topic, MessageType<M>::descriptor(), qos,
                  [cb = std::move(callback)](const void* s, double t) {
                    cb(*static_cast<const M*>(s), t);
                  }) {}
};

}  // namespace sc::ros2
