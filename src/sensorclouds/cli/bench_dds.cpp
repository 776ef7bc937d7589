#include "sensorclouds/cli/bench_dds.hpp"

#include <fmt/core.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstring>
#include <mutex>
#include <set>
#include <thread>

#include "sensorclouds/ros2/dds.hpp"
#include "sensorclouds/ros2/point_cloud2.hpp"

extern char** environ;

namespace sc::cli {
namespace {

using namespace std::chrono_literals;

double now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

std::uint32_t bench_domain() {
  return 201 + static_cast<std::uint32_t>(getpid()) % 30;
}

// Starts `sensorclouds bench-dds-peer ARGS...` (this executable).
pid_t spawn_peer(std::vector<std::string> args) {
  args.insert(args.begin(), {"sensorclouds", "bench-dds-peer"});
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, "/proc/self/exe", nullptr, nullptr, argv.data(), environ) != 0)
    throw std::runtime_error("cannot start the DDS bench's publisher");
  return pid;
}

int wait_peer(pid_t pid) {
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128;
}

ros2::Qos latency_qos(bool reliable) {
  ros2::Qos q = reliable ? ros2::default_qos() : ros2::sensor_data_qos();
  q.depth = 2;
  return q;
}

ros2::Qos stream_qos() {
  ros2::Qos q = ros2::default_qos();  // reliable, keep last 10
  q.transient_local = true;           // frames sent before discovery completed count too
  return q;
}

template <class W>
bool wait_matched(const W& w, int readers) {
  for (int i = 0; i < 1000 && w.matched() < static_cast<std::uint32_t>(readers); ++i)
    std::this_thread::sleep_for(10ms);
  return w.matched() >= static_cast<std::uint32_t>(readers);
}

// The peer: clouds stamped just before each write.
int peer_clouds(std::uint32_t domain, bool reliable, int messages, std::size_t points) {
  ros2::Participant p({domain, {}});
  ros2::Writer<ros2::PointCloud2> w(p, "/bench/cloud", latency_qos(reliable));
  if (!wait_matched(w, 1)) return 1;
  std::this_thread::sleep_for(300ms);  // the reader's side of the match
  std::vector<float> x(points), y(points), z(points), intensity(points);
  for (std::size_t i = 0; i < points; ++i) {
    x[i] = static_cast<float>(i % 1000) * 0.01f;
    y[i] = static_cast<float>(i / 1000) * 0.01f;
    z[i] = 1.0f;
    intensity[i] = static_cast<float>(i % 256);
  }
  const FrameColumn cols[] = {{"x", FieldType::f32, x.data()},
                              {"y", FieldType::f32, y.data()},
                              {"z", FieldType::f32, z.data()},
                              {"intensity", FieldType::f32, intensity.data()}};
  ros2::CloudBuffer buffer;
  ros2::PointCloud2 cloud{};
  ros2::pack(cols, points, buffer, cloud);
  static char frame[] = "bench";
  auto next = std::chrono::steady_clock::now();
  for (int m = 0; m < messages; ++m) {
    next += 100ms;
    std::this_thread::sleep_until(next);
    cloud.header = {ros2::to_time(now_s()), frame};
    w.write(cloud);
  }
  std::this_thread::sleep_for(500ms);
  return 0;
}

// The peer: three depth streams at 30 Hz, frame j of stream s named "s:j".
int peer_streams(std::uint32_t domain, double seconds) {
  ros2::Participant p({domain, {}});
  std::vector<std::unique_ptr<ros2::Writer<ros2::Image>>> writers;
  for (int s = 0; s < 3; ++s)
    writers.push_back(std::make_unique<ros2::Writer<ros2::Image>>(
        p, fmt::format("/bench/cam{}/depth", s), stream_qos()));
  for (auto& w : writers) {
    if (!wait_matched(*w, 1)) return 1;
  }
  std::vector<float> depth(640 * 480);
  for (std::size_t i = 0; i < depth.size(); ++i)
    depth[i] = 1.0f + static_cast<float>(i % 640) * 1e-3f;
  static char encoding[] = "32FC1";
  const auto frames = static_cast<int>(seconds * 30.0);
  auto next = std::chrono::steady_clock::now();
  std::string name;
  for (int j = 0; j < frames; ++j) {
    next += std::chrono::microseconds(33333);
    std::this_thread::sleep_until(next);
    for (int s = 0; s < 3; ++s) {
      name = fmt::format("{}:{}", s, j);
      ros2::Image img{};
      img.header = {ros2::to_time(now_s()), name.data()};
      img.width = 640;
      img.height = 480;
      img.encoding = encoding;
      img.step = 640 * 4;
      img.data = ros2::borrow<dds_sequence_uint8>(std::span(
          reinterpret_cast<const std::uint8_t*>(depth.data()), depth.size() * sizeof(float)));
      writers[static_cast<std::size_t>(s)]->write(img);
    }
  }
  std::this_thread::sleep_for(2s);  // reliable: the last frames' acknowledgements
  return 0;
}

WorkloadResult latency(bool reliable, int messages, Progress& progress) {
  const std::uint32_t domain = bench_domain();
  ros2::Participant p({domain, {}});
  std::mutex mutex;
  std::vector<double> us;
  std::atomic<int> received{0};
  ros2::Reader<ros2::PointCloud2> reader(
      p, "/bench/cloud", latency_qos(reliable), [&](const ros2::PointCloud2& m, double) {
        const double d = (now_s() - ros2::seconds(m.header.stamp)) * 1e6;
        std::lock_guard lock(mutex);
        us.push_back(d);
        ++received;
      });
  const pid_t peer =
      spawn_peer({"clouds", std::to_string(domain), reliable ? "reliable" : "best-effort",
                  std::to_string(messages), std::to_string(kDdsLatencyPoints)});
  const auto start = std::chrono::steady_clock::now();
  while (received < messages &&
         std::chrono::steady_clock::now() - start < std::chrono::seconds(10 + messages / 5)) {
    std::this_thread::sleep_for(100ms);
    progress.advance(0.1);
  }
  const int rc = wait_peer(peer);
  WorkloadResult r;
  r.workload = "dds-latency";
  r.label = fmt::format("PointCloud2 of {} points (4.8 MB) between processes, {}",
                        kDdsLatencyPoints, reliable ? "reliable" : "best effort");
  r.points = kDdsLatencyPoints;
  {
    std::lock_guard lock(mutex);
    // The first tenth warms the sockets and caches up.
    std::vector<double> timed(
        us.begin() + std::min<std::ptrdiff_t>(static_cast<std::ptrdiff_t>(us.size() / 10),
                                              static_cast<std::ptrdiff_t>(us.size())),
        us.end());
    r.cycle_us = summarize(timed);
    r.numbers.push_back({"messages_sent", static_cast<double>(messages)});
    r.numbers.push_back({"messages_received", static_cast<double>(us.size())});
  }
  r.numbers.push_back({"publisher_exit", static_cast<double>(rc)});
  r.strings.push_back({"qos", reliable ? "reliable, keep last 2" : "best effort, keep last 2"});
  // The floor: one copy of the message's bytes.
  std::vector<std::byte> a(kDdsLatencyPoints * 16, std::byte{1}), b(a.size());
  std::vector<double> copy;
  for (int i = 0; i < 50; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    std::memcpy(b.data(), a.data(), a.size());
    copy.push_back(
        std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count());
  }
  r.peers.push_back(
      {"memcpy", "one memcpy of the 4.8 MB", summarize(copy), 0, "the floor of any copy", 0.0});
  return r;
}

WorkloadResult streams(double seconds, Progress& progress) {
  const std::uint32_t domain = bench_domain();
  ros2::Participant p({domain, {}});
  struct Stream {
    std::mutex mutex;
    std::set<int> frames;
    std::vector<double> latency_us;
  };
  std::array<Stream, 3> got;
  std::vector<std::unique_ptr<ros2::Reader<ros2::Image>>> readers;
  for (int s = 0; s < 3; ++s) {
    readers.push_back(std::make_unique<ros2::Reader<ros2::Image>>(
        p, fmt::format("/bench/cam{}/depth", s), stream_qos(),
        [&, s](const ros2::Image& m, double) {
          const double d = (now_s() - ros2::seconds(m.header.stamp)) * 1e6;
          const char* colon =
              m.header.frame_id != nullptr ? std::strchr(m.header.frame_id, ':') : nullptr;
          Stream& st = got[static_cast<std::size_t>(s)];
          std::lock_guard lock(st.mutex);
          if (colon != nullptr) st.frames.insert(std::atoi(colon + 1));
          st.latency_us.push_back(d);
        }));
  }
  const pid_t peer = spawn_peer({"streams", std::to_string(domain), fmt::format("{}", seconds)});
  const auto start = std::chrono::steady_clock::now();
  for (;;) {
    int status = 0;
    if (waitpid(peer, &status, WNOHANG) == peer) break;
    std::this_thread::sleep_for(200ms);
    progress.advance(0.2);
    if (std::chrono::steady_clock::now() - start > std::chrono::duration<double>(seconds + 30)) {
      kill(peer, SIGKILL);
      waitpid(peer, &status, 0);
      break;
    }
  }
  const auto frames = static_cast<int>(seconds * 30.0);
  WorkloadResult r;
  r.workload = "dds-streams";
  r.label = fmt::format("three 640 x 480 depth streams at 30 Hz, reliable, {:g} s", seconds);
  std::vector<double> all;
  double lost = 0;
  for (int s = 0; s < 3; ++s) {
    Stream& st = got[static_cast<std::size_t>(s)];
    std::lock_guard lock(st.mutex);
    const double received = static_cast<double>(st.frames.size());
    r.numbers.push_back({fmt::format("stream{}_received", s), received});
    lost += frames - received;
    all.insert(all.end(), st.latency_us.begin(), st.latency_us.end());
  }
  r.cycle_us = summarize(all);
  r.numbers.push_back({"frames_sent_per_stream", static_cast<double>(frames)});
  r.numbers.push_back({"frames_lost", lost});
  r.numbers.push_back({"mib_per_s", 3 * 30 * 640 * 480 * 4 / double(1 << 20)});
  return r;
}

}  // namespace

std::vector<WorkloadResult> dds_workloads(int messages, double stream_s, Progress& progress,
                                          std::vector<TargetCheck>& targets) {
  std::vector<WorkloadResult> out;
  progress.task("dds-latency: 300,000-point clouds between processes, best effort");
  out.push_back(latency(false, messages, progress));
  progress.task("dds-latency: reliable");
  out.push_back(latency(true, messages, progress));
  for (const WorkloadResult& r : out)
    targets.push_back({fmt::format("dds-latency p99 ({})", r.strings.front().second),
                       r.cycle_us.p99 / 1000.0, "<=", 2.0, "ms"});
  progress.task(fmt::format("dds-streams: three 30 Hz depth streams, reliable, {:g} s", stream_s));
  out.push_back(streams(stream_s, progress));
  double lost = 0;
  for (const auto& [k, v] : out.back().numbers) {
    if (k == "frames_lost") lost = v;
  }
  targets.push_back({"dds-streams frames lost (reliable)", lost, "<=", 0.0, "frames"});
  return out;
}

int run_dds_peer(const std::vector<std::string>& a) {
  if (a.size() == 5 && a[0] == "clouds")
    return peer_clouds(static_cast<std::uint32_t>(std::stoul(a[1])), a[2] == "reliable",
                       std::stoi(a[3]), std::stoul(a[4]));
  if (a.size() == 3 && a[0] == "streams")
    return peer_streams(static_cast<std::uint32_t>(std::stoul(a[1])), std::stod(a[2]));
  fmt::print(stderr,
             "bench-dds-peer: clouds DOMAIN reliable|best-effort MESSAGES POINTS | "
             "streams DOMAIN SECONDS\n");
  return 2;
}

}  // namespace sc::cli
