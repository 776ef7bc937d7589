// The viewer's feed against the model it shows: the monitored cell runs stepped with a feed on
// every cycle, a client subscribes to every channel, and the last messages are decoded and
// compared with the pipeline's own state after that cycle (app::snapshot, the monitor): every
// active voxel's centre and colour fields, the even sample when the cap is lower, the state,
// the regions, the robot's capsules, the devices.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <nlohmann/json.hpp>
#include <set>
#include <thread>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/embedded_cell.hpp"
#include "sensorclouds/app/model_snapshot.hpp"
#include "sensorclouds/app/runner.hpp"
#include "sensorclouds/safety/monitor.hpp"
#include "sensorclouds/view/cell_feed.hpp"
#include "sensorclouds/view/client.hpp"
#include "sensorclouds/view/server.hpp"
#include "view/base64_decode.hpp"
#include "view/eventually.hpp"

namespace sc::view {
namespace {

using test::eventually;

struct Cloud {
  std::size_t count = 0;
  std::vector<Eigen::Vector3f> xyz;
  std::map<std::string, std::vector<float>> fields;
};

Cloud decode_cloud(const nlohmann::json& m) {
  const std::string data = test::decode_base64(m["data"].get<std::string>());
  const std::size_t stride = m["point_stride"].get<std::size_t>();
  Cloud c;
  c.count = data.size() / stride;
  EXPECT_EQ(data.size() % stride, 0u);
  std::map<std::string, std::pair<std::size_t, int>> at;
  for (const auto& f : m["fields"])
    at[f["name"]] = {f["offset"].get<std::size_t>(), f["type"].get<int>()};
  for (std::size_t i = 0; i < c.count; ++i) {
    const char* p = data.data() + i * stride;
    Eigen::Vector3f v;
    std::memcpy(&v.x(), p + at["x"].first, 4);
    std::memcpy(&v.y(), p + at["y"].first, 4);
    std::memcpy(&v.z(), p + at["z"].first, 4);
    c.xyz.push_back(v);
    for (const auto& [name, f] : at) {
      if (name == "x" || name == "y" || name == "z") continue;
      float value = 0.0f;
      if (f.second == 1) {
        value = static_cast<unsigned char>(p[f.first]);
      } else {
        EXPECT_EQ(f.second, 7) << name;
        std::memcpy(&value, p + f.first, 4);
      }
      c.fields[name].push_back(value);
    }
  }
  return c;
}

template <class T>
T value_at(const app::ModelSnapshot& s, const std::string& field, std::size_t i) {
  for (const app::FieldValues& f : s.fields) {
    if (f.name != field) continue;
    T v;
    std::memcpy(&v, f.bytes.data() + i * sizeof(T), sizeof(T));
    return v;
  }
  ADD_FAILURE() << "no field " << field;
  return T{};
}

bool same(float a, float b) {
  return (std::isnan(a) && std::isnan(b)) || a == b;
}

// The monitored cell without a world (the monitor stays in STOP), stepped for `cycles`, a
// feed capturing every cycle (each waits until the encoder took it), a client on every channel.
struct FedCell {
  FedCell(std::size_t max_voxels, int cycles) {
    application = app::Application::load_text(std::string(app::embedded_monitor_yaml()),
                                              "monitor.yaml (built in)", ".");
    ServerOptions o;
    o.port = 0;
    o.log = [](std::string_view) {};
    server = std::make_unique<ViewServer>(o);
    feed = std::make_unique<CellFeed>(*application, *server, FeedOptions{1e6, 1e6, max_voxels});
    server->start();
    feed->start();
    client = std::make_unique<ViewClient>("127.0.0.1", server->port());
    client->subscribe_all();
    EXPECT_TRUE(eventually([&] { return server->subscribed(0) && server->subscribed(7); }));
    app::RunOptions r;
    r.stepped = true;
    r.max_cycles = static_cast<std::uint64_t>(cycles);
    r.on_cycle = [&](const app::Application& a, const app::CycleReport& report) {
      const std::uint64_t before = feed->stats().captures;
      feed->on_cycle(a, report);
      if (feed->stats().captures == before) return;
      EXPECT_TRUE(eventually([&] { return feed->stats().encoded == before + 1; }));
      // Delivered before the next: a cloud still waiting would be replaced by the next one.
      EXPECT_TRUE(eventually([&] {
        const ClientCounts c = client->counts();
        const auto it = c.messages.find("/sensorclouds/health");
        return it != c.messages.end() && it->second == before + 1;
      }));
      // What the last message must show: the model, the monitor, the devices at this cycle.
      model = app::snapshot(a.pipeline());
      devices = report.devices();
      thermal_took.push_back(report.devices()[2].took);
      cycle = a.pipeline().cycles();
      verdict_reason = std::string(a.monitor()->verdict().reason);
      violated = {a.monitor()->region_violated(0), a.monitor()->region_violated(1)};
      fused = {a.monitor()->fused_cluster(0), a.monitor()->fused_cluster(1)};
    };
    app::run(*application, r);
    captures = feed->stats().captures;
    EXPECT_GT(captures, 0u);
    // Every channel's last message is the last capture's.
    EXPECT_TRUE(eventually([&] {
      const ClientCounts c = client->counts();
      for (const char* t :
           {"/sensorclouds/voxels", "/sensorclouds/safety", "/sensorclouds/scene",
            "/sensorclouds/health", "/sensorclouds/timings", "/tf", "/sensorclouds/roi"}) {
        const auto it = c.messages.find(t);
        if (it == c.messages.end() || it->second != captures) return false;
      }
      return true;
    }));
  }
  nlohmann::json last(const std::string& topic) const {
    const std::optional<std::string> m = client->last(topic);
    EXPECT_TRUE(m.has_value()) << topic;
    return nlohmann::json::parse(m.value_or("{}"));
  }
  std::unique_ptr<app::Application> application;
  std::unique_ptr<ViewServer> server;
  std::unique_ptr<CellFeed> feed;
  std::unique_ptr<ViewClient> client;
  std::uint64_t captures = 0;
  // At the last capture:
  app::ModelSnapshot model;
  std::vector<app::DeviceCycle> devices;
  std::vector<bool> thermal_took;  // per capture
  std::uint64_t cycle = 0;
  std::string verdict_reason;
  std::array<bool, 2> violated{};
  std::array<std::uint32_t, 2> fused{};
};

TEST(CellFeed, TheVoxelMessageIsTheModelAfterTheCycle) {
  FedCell cell(1u << 20, 12);
  const Pipeline& p = cell.application->pipeline();
  const app::ModelSnapshot& s = cell.model;
  // The feed waits (up to four cycles) for cycles that took the thermal camera's frame (9 Hz
  // among 30 Hz cycles, a third of them) and the camera's and laser's that feed nearly every one.
  ASSERT_GE(cell.captures, 3u);
  EXPECT_GE(std::count(cell.thermal_took.begin(), cell.thermal_took.end(), true),
            static_cast<long>(cell.captures) - 1);
  const Cloud c = decode_cloud(cell.last("/sensorclouds/voxels"));
  ASSERT_GT(s.voxels.size(), 10000u);
  ASSERT_EQ(c.count, s.voxels.size());
  EXPECT_EQ(cell.feed->colour_fields(),
            (std::vector<std::string>{"temperature", "count", "roi", "human"}));
  std::size_t seen_warm = 0, roi = 0;
  for (std::size_t i = 0; i < c.count; ++i) {
    ASSERT_EQ(c.xyz[i], p.grid().center_of(s.voxels[i]).cast<float>()) << i;
    const float t = value_at<float>(s, "temperature", i);
    ASSERT_TRUE(same(c.fields.at("temperature")[i], t)) << i;
    seen_warm += std::isfinite(t) ? 1 : 0;
    const auto count = static_cast<float>(value_at<std::uint32_t>(s, "points_rgbd", i) +
                                          value_at<std::uint32_t>(s, "points_laser", i));
    ASSERT_EQ(c.fields.at("count")[i], count) << i;
    const bool any = value_at<std::uint8_t>(s, "roi_rgbd", i) != 0 ||
                     value_at<std::uint8_t>(s, "roi_laser", i) != 0;
    ASSERT_EQ(c.fields.at("roi")[i], any ? 1.0f : 0.0f) << i;
    roi += any ? 1 : 0;
    const bool h = value_at<std::uint8_t>(s, "human", i) != 0;
    ASSERT_EQ(c.fields.at("human")[i], h ? 1.0f : 0.0f) << i;
  }
  // Without a world every voxel with points deviates; the thermal camera gives a temperature to
  // the voxels it sees (NaN elsewhere, compared as NaN above).
  EXPECT_GT(roi, 1000u);
  EXPECT_GT(seen_warm, 1000u);
  // The ROI channel: exactly the voxels the roi field marks.
  const Cloud r = decode_cloud(cell.last("/sensorclouds/roi"));
  EXPECT_EQ(r.count, roi);
}

TEST(CellFeed, BeyondTheCapTheVoxelsAreAnEvenSampleOfTheActiveSet) {
  constexpr std::size_t kCap = 5000;
  FedCell cell(kCap, 6);
  const Pipeline& p = cell.application->pipeline();
  const app::ModelSnapshot& s = cell.model;
  ASSERT_GT(s.voxels.size(), 4 * kCap);
  const Cloud c = decode_cloud(cell.last("/sensorclouds/voxels"));
  ASSERT_EQ(c.count, kCap);
  std::map<std::tuple<float, float, float>, std::size_t> order;  // centre -> active index
  for (std::size_t i = 0; i < s.voxels.size(); ++i) {
    const Eigen::Vector3f v = p.grid().center_of(s.voxels[i]).cast<float>();
    order[{v.x(), v.y(), v.z()}] = i;
  }
  std::set<std::size_t> taken;
  std::size_t deciles[10] = {};
  for (const Eigen::Vector3f& v : c.xyz) {
    const auto it = order.find({v.x(), v.y(), v.z()});
    ASSERT_NE(it, order.end()) << "a voxel that is not active";
    taken.insert(it->second);
    ++deciles[it->second * 10 / s.voxels.size()];
  }
  EXPECT_EQ(taken.size(), kCap);  // no voxel twice
  for (const std::size_t d : deciles) EXPECT_NEAR(static_cast<double>(d), kCap / 10.0, 2.0);
}

TEST(CellFeed, StateSceneAndHealthAreTheMonitorsAfterTheCycle) {
  FedCell cell(1u << 20, 8);
  const safety::Monitor& m = *cell.application->monitor();
  const nlohmann::json st = cell.last("/sensorclouds/safety");
  EXPECT_EQ(st["state"], "STOP");
  EXPECT_EQ(st["state"], std::string(safety::name_of(m.state())));
  EXPECT_EQ(st["reason"], cell.verdict_reason);
  EXPECT_NE(st["reason"].get<std::string>().find("no static world"), std::string::npos);
  EXPECT_EQ(st["cycle"], cell.cycle);
  ASSERT_EQ(st["regions"].size(), 2u);
  EXPECT_EQ(st["regions"][0]["name"], "arm_zone");
  EXPECT_EQ(st["regions"][0]["kind"], "protective");
  EXPECT_EQ(st["regions"][1]["name"], "approach");
  for (std::size_t r = 0; r < 2; ++r) {
    EXPECT_EQ(st["regions"][r]["violated"], cell.violated[r]);
    EXPECT_EQ(st["regions"][r]["fused_points"], cell.fused[r]);
  }

  const nlohmann::json scene = cell.last("/sensorclouds/scene");
  std::map<std::string, nlohmann::json> entities;
  for (const auto& e : scene["entities"]) entities[e["id"]] = e;
  for (const char* id : {"region/arm_zone", "region/approach", "robot", "sensor/rgbd",
                         "sensor/laser", "sensor/thermal"})
    EXPECT_TRUE(entities.contains(id)) << id;
  // A cylinder and two spheres per capsule of the robot's body.
  EXPECT_EQ(entities["robot"]["cylinders"].size(), m.robot_body().size());
  EXPECT_EQ(entities["robot"]["spheres"].size(), 2 * m.robot_body().size());
  ASSERT_GT(m.robot_body().size(), 0u);
  const auto& c0 = entities["robot"]["cylinders"][0];
  const safety::RobotBody::Link& l0 = m.robot_body().link(0);
  EXPECT_NEAR(c0["size"]["z"].get<double>(), (l0.b - l0.a).norm(), 1e-5);
  EXPECT_NEAR(c0["size"]["x"].get<double>(), 2 * l0.radius_m, 1e-6);
  // The regions as placed: the arm zone's cylinder is its radius grown by its growth.
  const auto& zone = entities["region/arm_zone"];
  ASSERT_EQ(zone["cylinders"].size(), 1u);
  EXPECT_NEAR(zone["cylinders"][0]["size"]["x"].get<double>(), 2 * (0.55 + m.placed(0).grow_m()),
              1e-6);

  const nlohmann::json health = cell.last("/sensorclouds/health");
  ASSERT_EQ(health["devices"].size(), 3u);
  for (std::size_t d = 0; d < 3; ++d) {
    EXPECT_EQ(health["devices"][d]["name"], cell.devices[d].name);
    EXPECT_EQ(health["devices"][d]["frames"], cell.devices[d].frames_total);
  }
  EXPECT_EQ(health["devices"][0]["safety_sensor"], true);
  EXPECT_EQ(health["devices"][2]["safety_sensor"], false);

  const nlohmann::json tf = cell.last("/tf");
  ASSERT_EQ(tf["transforms"].size(), 3u);
  const Eigen::Vector3d at = cell.application->devices()[0].device->T_world_sensor().translation();
  EXPECT_NEAR(tf["transforms"][0]["translation"]["x"].get<double>(), at.x(), 1e-9);
  EXPECT_NEAR(tf["transforms"][0]["translation"]["z"].get<double>(), at.z(), 1e-9);
}

}  // namespace
}  // namespace sc::view
