// sensorclouds node: one application split over processes and machines, its frames on ROS 2
// topics over DDS (Cyclone DDS; ROS 2 nodes on either middleware read and write them).
//   node sensor --sim rgbd|laser|thermal   one of the simulated cell's sensors, publishing
//   node monitor [APP.yaml]                the fusion and safety monitor, fed from the topics
// Every node counts data time from one epoch (--epoch, by default the start of the current UTC
// hour), so that the simulated sensors, the simulated robot and the monitor agree on it.
#include <fmt/chrono.h>
#include <fmt/core.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/embedded_cell.hpp"
#include "sensorclouds/app/ros2_bridge.hpp"
#include "sensorclouds/app/ros2_outputs.hpp"
#include "sensorclouds/cli/commands.hpp"
#include "sensorclouds/cli/status_line.hpp"

namespace sc::cli {
namespace {

std::atomic<bool> g_node_stop{false};
extern "C" void on_node_signal(int) {
  g_node_stop.store(true);
}

double now_s() {
  return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
}

struct DdsOptions {
  std::uint32_t domain = 0;
  std::string config_file;
  double epoch_s = 0.0;  // 0: the start of the current UTC hour
  bool reliable = false;

  void add(CLI::App& sub) {
    sub.add_option("--domain", domain, "DDS domain (ROS_DOMAIN_ID)")
        ->envname("ROS_DOMAIN_ID")
        ->capture_default_str()
        ->check(CLI::Range(0, 232));
    sub.add_option("--dds-config", config_file,
                   "Cyclone DDS configuration (XML) to use instead of the built-in loopback-only "
                   "one: to reach other machines")
        ->check(CLI::ExistingFile);
    sub.add_option("--epoch", epoch_s,
                   "Unix time that is data time 0 for every node (default: the start of the "
                   "current UTC hour)");
    sub.add_flag("--reliable", reliable,
                 "reliable QoS (keep last 10) instead of ROS 2's sensor-data profile (best "
                 "effort, keep last 5)");
  }
  double epoch() const { return epoch_s > 0.0 ? epoch_s : std::floor(now_s() / 3600.0) * 3600.0; }
  ros2::ParticipantOptions participant() const {
    ros2::ParticipantOptions p{domain, {}};
    if (!config_file.empty()) {
      std::ifstream in(config_file);
      std::stringstream s;
      s << in.rdbuf();
      p.config = s.str();
    }
    return p;
  }
  ros2::Qos qos() const { return reliable ? ros2::default_qos() : ros2::sensor_data_qos(); }
};

/// The topic a device's frames travel on by default.
std::string default_topic(const Device& d) {
  switch (d.kind()) {
    case FrameKind::laser_scan:
      return fmt::format("/sensorclouds/{}/scan", d.name());
    case FrameKind::depth_image:
      return fmt::format("/sensorclouds/{}/depth/image", d.name());
    case FrameKind::image:
      return fmt::format("/sensorclouds/{}/image", d.name());
    case FrameKind::points:
      return fmt::format("/sensorclouds/{}/points", d.name());
  }
  return {};
}

std::string utc(double t) {
  return fmt::format("{:%Y-%m-%dT%H:%M:%SZ}", fmt::gmtime(static_cast<std::time_t>(std::floor(t))));
}

int run_sensor(const std::string& sensor, std::string topic, double duration_s,
               const DdsOptions& dds) {
  std::signal(SIGINT, on_node_signal);
  std::signal(SIGTERM, on_node_signal);
  // The simulated cell as the monitor's application makes it (seed 1).
  const sim::RobotCell cell{sim::CellOptions{}};
  app::CellDevices devices(cell, 1);
  Device* dev = sensor == "rgbd"      ? &devices.rgbd()
                : sensor == "laser"   ? &devices.laser()
                : sensor == "thermal" ? &devices.thermal()
                                      : nullptr;
  if (dev == nullptr)
    throw std::invalid_argument(
        fmt::format("unknown simulated sensor '{}' (expected rgbd, laser or thermal)", sensor));
  if (topic.empty()) topic = default_topic(*dev);
  const double epoch = dds.epoch();
  ros2::Participant participant(dds.participant());
  app::FramePublisher publisher(participant, *dev, topic, dds.qos(), epoch);
  app::SimSource source(devices, *dev);
  // The simulated arm moves as the monitor's does: it follows the monitor's commands.
  app::CommandFollower follower(cell.controller(), participant,
                                std::string(app::kRobotCommandTopic), epoch);
  const double start = now_s() - epoch;
  source.skip_to(start);
  fmt::print(
      "node sensor {}: {} at {:g} Hz on {} ({}), domain {}; data time 0 is {} (--epoch "
      "{:.0f})\n",
      sensor, app::name_of(publisher.message()), devices.rate_hz(*dev), topic,
      dds.reliable ? "reliable" : "best effort", participant.domain(), utc(epoch), epoch);
  std::fflush(stdout);
  const auto sleep_until_data = [&](double t) {
    for (;;) {
      if (g_node_stop) return false;
      const double wait = t + epoch - now_s();
      if (wait <= 0) return true;
      std::this_thread::sleep_for(std::chrono::duration<double>(std::min(wait, 0.02)));
    }
  };
  std::uint64_t sent = 0;
  double next_status = start + 1.0;
  for (;;) {
    const std::optional<double> due = source.next_time();
    if (!due || (duration_s > 0 && *due - start >= duration_s)) break;
    if (!sleep_until_data(*due - source.lead_s())) break;
    source.prepare_next(*dev);
    if (!sleep_until_data(*due)) break;
    source.publish_prepared(*dev);
    if (const std::optional<PointFrame> f = dev->take()) {
      publisher.publish(*f);
      ++sent;
    }
    const double now = now_s() - epoch;
    if (now > *due + 0.5) source.skip_to(now);  // far behind: drop what is stale
    if (now >= next_status) {
      fmt::print(stderr, "t {:.1f} s  {} frames sent, {} subscriber(s), {} robot commands\n", now,
                 sent, publisher.matched(), follower.received());
      next_status = now + 1.0;
    }
  }
  fmt::print("node sensor {}: {} frames sent\n", sensor, sent);
  return kOk;
}

}  // namespace

Command add_node(CLI::App& app) {
  struct Options {
    DdsOptions dds;
    std::string sim, topic, config, world;
    std::vector<std::string> topics;  // DEVICE=TOPIC
    double duration_s = 0.0;
    LiveOptions live;
  };
  auto o = std::make_shared<Options>();
  CLI::App* node = app.add_subcommand(
      "node",
      "One part of an application split over processes or machines, talking ROS 2 "
      "over DDS: a sensor node or the monitor node");
  node->require_subcommand(1);
  node->footer(
      "Every node binds to loopback only unless --dds-config names a Cyclone DDS configuration. "
      "Topics are ROS 2's (rt/<name>, sensor_msgs types): `ros2 topic echo` sees them.\n"
      "Examples (four terminals):\n"
      "  sensorclouds node sensor --sim rgbd\n"
      "  sensorclouds node sensor --sim laser\n"
      "  sensorclouds node sensor --sim thermal\n"
      "  sensorclouds node monitor --duration 30");

  CLI::App* sensor = node->add_subcommand(
      "sensor",
      "One of the simulated cell's sensors, publishing its frames as ROS 2 messages "
      "(LaserScan; Image 32FC1 with CameraInfo) in real time");
  sensor->add_option("--sim", o->sim, "rgbd, laser or thermal")->required();
  sensor->add_option("--topic", o->topic,
                     "topic (default /sensorclouds/<sensor>/scan, .../depth/image, .../image)");
  sensor->add_option("--duration", o->duration_s, "seconds to publish (default: until Ctrl-C)")
      ->check(CLI::PositiveNumber);
  o->dds.add(*sensor);
  sensor->footer("Example:\n  sensorclouds node sensor --sim laser --epoch 1766412000");

  CLI::App* monitor = node->add_subcommand(
      "monitor",
      "The fusion and safety monitor of an application (the built-in monitor.yaml by "
      "default), every device fed from its ROS 2 topic");
  monitor->add_option("config", o->config, "application file (default: the built-in monitor)");
  monitor->add_option("--world", o->world,
                      "static world (default: the simulated cell's, scanned first)");
  monitor->add_option("--topic", o->topics, "DEVICE=TOPIC (default /sensorclouds/<device>/...)");
  o->dds.add(*monitor);
  add_live_options(*monitor, o->live);
  monitor->footer(
      "It publishes /sensorclouds/voxels and /sensorclouds/roi (PointCloud2, 5 Hz), "
      "/sensorclouds/safety (sensorclouds_msgs/SafetyState, every cycle) and /diagnostics.\n"
      "A silent sensor node makes its frames stale: the monitor stops the arm (sensor_stale).\n"
      "Example:\n  sensorclouds node monitor --duration 30 --epoch 1766412000 --view");

  return [o, sensor, monitor]() -> int {
    if (sensor->parsed()) return run_sensor(o->sim, o->topic, o->duration_s, o->dds);
    if (!monitor->parsed()) return kBadInput;
    if (o->live.as_fast_as_possible || o->live.fast)
      throw std::invalid_argument("a monitor node runs in real time: its frames arrive so");
    std::map<std::string, std::string> topics;
    for (const std::string& t : o->topics) {
      const std::size_t eq = t.find('=');
      if (eq == std::string::npos || eq == 0)
        throw std::invalid_argument(fmt::format("--topic {}: expected DEVICE=TOPIC", t));
      topics[t.substr(0, eq)] = t.substr(eq + 1);
    }
    const double epoch = o->dds.epoch();
    auto participant = std::make_shared<ros2::Participant>(o->dds.participant());
    if (o->world.empty() && !o->config.empty())
      throw std::invalid_argument("give --world: only the built-in cell is scanned here");
    const app::AppLoader load = monitor_app_loader(o->config);
    const WorldForMonitor world(o->world, load, load_options(o->live),
                                "1. scanning the simulated cell's static world");
    app::LoadOptions l = load_options(o->live);
    l.world = world.path();
    l.replace_source = [&](Device& d, std::unique_ptr<app::Source> original) {
      app::TopicSourceOptions t;
      const auto it = topics.find(d.name());
      t.topic = it != topics.end() ? it->second : default_topic(d);
      t.message = app::default_message(d.kind());
      t.qos = o->dds.qos();
      t.rate_hz = original->rate_hz();
      t.epoch_s = epoch;
      return std::make_unique<app::TopicSource>(participant, d, std::move(t));
    };
    // The sensor nodes' simulated arms follow this monitor's commands.
    l.wrap_robot = [&](robot::RobotConnection& inner) -> std::unique_ptr<robot::RobotConnection> {
      return std::make_unique<app::CommandRelay>(inner, *participant,
                                                 std::string(app::kRobotCommandTopic), epoch);
    };
    const auto application = load(l);
    fmt::print("{}", application->describe());
    fmt::print("2. monitoring from DDS domain {}; data time 0 is {} (--epoch {:.0f})\n",
               participant->domain(), utc(epoch), epoch);
    app::Ros2OutputOptions out;
    out.epoch_s = epoch;
    app::Ros2Outputs outputs(*application, *participant, out);
    LiveOptions live = o->live;
    live.start_time_s = now_s() - epoch;
    live.on_cycle = [&](const app::Application& a, const app::CycleReport& r) {
      outputs.on_cycle(a, r);
    };
    return run_live(*application, live);
  };
}

}  // namespace sc::cli
