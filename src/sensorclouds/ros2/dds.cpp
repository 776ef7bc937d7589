#include "sensorclouds/ros2/dds.hpp"

#include <fmt/format.h>

#include <map>
#include <mutex>

namespace sc::ros2 {

namespace {

[[noreturn]] void fail(std::string_view what, dds_return_t rc) {
  throw DdsError(fmt::format("{}: {}", what, dds_strretcode(rc)));
}

dds_entity_t check(dds_entity_t e, std::string_view what) {
  if (e < 0) fail(what, e);
  return e;
}

struct QosHandle {
  dds_qos_t* q = dds_create_qos();
  ~QosHandle() { dds_delete_qos(q); }
};

dds_duration_t duration(double s) {
  return static_cast<dds_duration_t>(s * 1e9);
}

void apply(const Qos& qos, dds_qos_t* q) {
  dds_qset_reliability(q, qos.reliable ? DDS_RELIABILITY_RELIABLE : DDS_RELIABILITY_BEST_EFFORT,
                       DDS_MSECS(100));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, qos.depth);
  dds_qset_durability(
      q, qos.transient_local ? DDS_DURABILITY_TRANSIENT_LOCAL : DDS_DURABILITY_VOLATILE);
  if (qos.deadline_s) dds_qset_deadline(q, duration(*qos.deadline_s));
  if (qos.lease_s) dds_qset_liveliness(q, DDS_LIVELINESS_AUTOMATIC, duration(*qos.lease_s));
  // As ROS 2's middlewares: unregistering a message's instance does not dispose of it.
  dds_qset_writer_data_lifecycle(q, false);
}

// Domains this process created, with how many participants use each.
struct Domains {
  std::mutex mutex;
  std::map<std::uint32_t, std::pair<dds_entity_t, int>> open;
};
Domains& domains() {
  static Domains d;
  return d;
}

}  // namespace

Qos sensor_data_qos() {
  return {false, 5, false, std::nullopt, std::nullopt};
}
Qos default_qos() {
  return {true, 10, false, std::nullopt, std::nullopt};
}
Qos tf_static_qos() {
  return {true, 100, true, std::nullopt, std::nullopt};
}

std::string loopback_config() {
  // Unicast discovery to the participants on 127.0.0.1; datagrams up to 64 KB (loopback's
  // MTU), so that a large cloud goes in few fragments.
  return R"(<CycloneDDS><Domain Id="any">
  <General>
    <Interfaces><NetworkInterface address="127.0.0.1"/></Interfaces>
    <AllowMulticast>false</AllowMulticast>
    <MaxMessageSize>65500B</MaxMessageSize>
    <FragmentSize>65000B</FragmentSize>
  </General>
  <Internal>
    <SocketReceiveBufferSize min="default" max="8MB"/>
    <SocketSendBufferSize min="default" max="8MB"/>
    <Watermarks><WhcHigh>64MB</WhcHigh></Watermarks>
  </Internal>
  <Discovery>
    <ParticipantIndex>auto</ParticipantIndex>
    <MaxAutoParticipantIndex>60</MaxAutoParticipantIndex>
    <Peers><Peer address="127.0.0.1"/></Peers>
  </Discovery>
</Domain></CycloneDDS>)";
}

std::string dds_topic_name(std::string_view ros_topic) {
  std::string_view t = ros_topic;
  if (!t.empty() && t.front() == '/') t.remove_prefix(1);
  const bool bad_char = t.find_first_not_of(
                            "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ"
                            "0123456789_/") != std::string_view::npos;
  if (t.empty() || bad_char || t.back() == '/' || t.find("//") != std::string_view::npos ||
      (t.front() >= '0' && t.front() <= '9'))
    throw DdsError(
        fmt::format("'{}' is not a ROS 2 topic name (letters, digits, _ and /, not "
                    "starting with a digit)",
                    ros_topic));
  return fmt::format("rt/{}", t);
}

Participant::Participant(const ParticipantOptions& options) : domain_(options.domain) {
  Domains& d = domains();
  {
    std::lock_guard lock(d.mutex);
    auto it = d.open.find(domain_);
    if (it == d.open.end()) {
      const std::string config = options.config.empty() ? loopback_config() : options.config;
      const dds_entity_t e = dds_create_domain(domain_, config.c_str());
      if (e < 0) fail(fmt::format("cannot start DDS domain {}", domain_), e);
      it = d.open.emplace(domain_, std::pair{e, 0}).first;
    }
    ++it->second.second;
    domain_entity_ = it->second.first;
  }
  participant_ = dds_create_participant(domain_, nullptr, nullptr);
  if (participant_ < 0) {
    const dds_return_t rc = participant_;
    release_domain();
    fail(fmt::format("cannot join DDS domain {}", domain_), rc);
  }
}

Participant::~Participant() {
  dds_delete(participant_);
  release_domain();
}

void Participant::release_domain() {
  if (domain_entity_ == 0) return;
  Domains& d = domains();
  std::lock_guard lock(d.mutex);
  auto it = d.open.find(domain_);
  if (it != d.open.end() && --it->second.second == 0) {
    dds_delete(it->second.first);
    d.open.erase(it);
  }
  domain_entity_ = 0;
}

dds_entity_t Participant::topic(std::string_view ros_topic, const dds_topic_descriptor_t& type) {
  const std::string name = dds_topic_name(ros_topic);
  return check(dds_create_topic(participant_, &type, name.c_str(), nullptr, nullptr),
               fmt::format("cannot create topic {} ({})", name, type.m_typename));
}

RawWriter::RawWriter(Participant& p, std::string_view ros_topic, const dds_topic_descriptor_t& type,
                     const Qos& qos)
    : topic_(ros_topic) {
  const dds_entity_t t = p.topic(ros_topic, type);
  QosHandle q;
  apply(qos, q.q);
  writer_ = check(dds_create_writer(p.handle(), t, q.q, nullptr),
                  fmt::format("cannot create a writer on {}", ros_topic));
}

RawWriter::~RawWriter() {
  dds_delete(writer_);
}

void RawWriter::write(const void* sample) {
  const dds_return_t rc = dds_write(writer_, sample);
  if (rc < 0) fail(fmt::format("cannot write to {}", topic_), rc);
}

std::uint32_t RawWriter::matched() const {
  dds_publication_matched_status_t s{};
  if (dds_get_publication_matched_status(writer_, &s) < 0) return 0;
  return s.current_count;
}

RawReader::RawReader(Participant& p, std::string_view ros_topic, const dds_topic_descriptor_t& type,
                     const Qos& qos, Callback callback)
    : topic_(ros_topic), callback_(std::move(callback)) {
  const dds_entity_t t = p.topic(ros_topic, type);
  QosHandle q;
  apply(qos, q.q);
  reader_ = check(dds_create_reader(p.handle(), t, q.q, nullptr),
                  fmt::format("cannot create a reader on {}", ros_topic));
  waitset_ = check(dds_create_waitset(p.handle()), "cannot create a waitset");
  const dds_entity_t cond =
      check(dds_create_readcondition(reader_, DDS_ANY_STATE), "cannot create a read condition");
  guard_ = check(dds_create_guardcondition(p.handle()), "cannot create a guard condition");
  check(dds_waitset_attach(waitset_, cond, 1), "cannot attach the read condition");
  check(dds_waitset_attach(waitset_, guard_, 0), "cannot attach the guard condition");
  thread_ = std::thread([this] { loop(); });
}

RawReader::~RawReader() {
  dds_set_guardcondition(guard_, true);
  thread_.join();
  dds_delete(waitset_);
  dds_delete(guard_);
  dds_delete(reader_);
}

void RawReader::loop() {
  constexpr int kBatch = 8;
  for (;;) {
    dds_attach_t fired[2];
    const dds_return_t n = dds_waitset_wait(waitset_, fired, 2, DDS_MSECS(200));
    bool stop = false;
    if (dds_read_guardcondition(guard_, &stop) < 0 || stop) return;
    if (n <= 0) continue;
    for (;;) {
      void* samples[kBatch] = {};
      dds_sample_info_t infos[kBatch];
      const dds_return_t got = dds_take(reader_, samples, infos, kBatch, kBatch);
      if (got <= 0) break;
      for (dds_return_t i = 0; i < got; ++i) {
        if (!infos[i].valid_data) continue;
        messages_.fetch_add(1, std::memory_order_relaxed);
        try {
          callback_(samples[i], static_cast<double>(infos[i].source_timestamp) * 1e-9);
        } catch (const std::exception& e) {
          // The reader goes on: one message's trouble is not the topic's end.
          fmt::print(stderr, "ros2: {}: {}\n", topic_, e.what());
        }
      }
      dds_return_loan(reader_, samples, got);
    }
  }
}

ReaderCounts RawReader::counts() const {
  ReaderCounts c;
  c.messages = messages_.load(std::memory_order_relaxed);
  dds_sample_lost_status_t lost{};
  if (dds_get_sample_lost_status(reader_, &lost) >= 0) c.lost = lost.total_count;
  dds_requested_deadline_missed_status_t deadline{};
  if (dds_get_requested_deadline_missed_status(reader_, &deadline) >= 0)
    c.deadlines_missed = deadline.total_count;
  dds_liveliness_changed_status_t alive{};
  if (dds_get_liveliness_changed_status(reader_, &alive) >= 0) {
    c.writers_alive = alive.alive_count;
    c.writers_not_alive = alive.not_alive_count;
  }
  return c;
}

std::uint32_t RawReader::matched() const {
  dds_subscription_matched_status_t s{};
  if (dds_get_subscription_matched_status(reader_, &s) < 0) return 0;
  return s.current_count;
}

}  // namespace sc::ros2
