#include "sensorclouds/view/cell_feed.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstring>
#include <variant>

#include "sensorclouds/modules/log_odds.hpp"
#include "sensorclouds/safety/monitor.hpp"
#include "sensorclouds/view/messages.hpp"

namespace sc::view {

// A colour field of the voxel message: how its value comes from the model's columns.
struct CellFeed::Colour {
  enum class Kind { value, probability, sum, any } kind = Kind::value;
  std::string name;
  FieldType type = FieldType::f32;  // of the columns
  std::vector<std::size_t> columns;
  bool mask() const { return kind == Kind::any || type == FieldType::u8; }
};

struct CellFeed::Capture {
  double stamp_s = 0.0;
  std::uint64_t cycle = 0;
  std::size_t active = 0, n = 0;           // active voxels, and copied of them
  bool clouds = false;                     // the voxels were copied (at cloud_rate_hz)
  std::vector<float> xyz;                  // 3 per voxel
  std::vector<std::vector<float>> values;  // per colour, per voxel
  // The monitor.
  bool monitor = false;
  safety::SafetyState state = safety::SafetyState::stop;
  std::string reason;
  double speed_mps = 0.0;
  std::optional<robot::RobotCommand> command;
  struct Region {
    Eigen::Isometry3d T_world_region = Eigen::Isometry3d::Identity();
    double grow_m = 0.0;
    bool violated = false;
    std::uint32_t fused = 0;
  };
  std::vector<Region> regions;
  std::array<safety::RobotBody::Link, safety::RobotBody::kMaxCapsules> links{};
  std::size_t link_count = 0;
  // Per application device.
  struct Device {
    Eigen::Isometry3d T_world_sensor = Eigen::Isometry3d::Identity();
    std::uint64_t frames = 0;
    bool took = false;
    int sensor = -1;  // index among the monitor's sensors, -1 when not one
    bool healthy = true, masked = false;
    double masked_fraction = 0.0;
  };
  std::vector<Device> devices;
  std::array<std::int64_t, static_cast<std::size_t>(StageId::count)> stage_ns{};
};

namespace {

constexpr std::array<std::string_view, 5> kStageNames = {"reset", "insert", "aggregate", "process",
                                                         "cycle"};

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::uint64_t wall_ns() {
  return static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(
                                        std::chrono::system_clock::now().time_since_epoch())
                                        .count());
}

float read_as_float(FieldType type, const std::byte* p) {
  float out = 0.0f;
  visit_field_type(type, [&](auto tag) {
    using T = decltype(tag);
    if constexpr (std::is_arithmetic_v<T>) {
      T v;
      std::memcpy(&v, p, sizeof(T));
      out = static_cast<float>(v);
    }
  });
  return out;
}

bool scalar(FieldType t) {
  return t != FieldType::vec3f;
}

Rgba region_colour(safety::RegionKind kind, bool violated) {
  if (violated) {
    return kind == safety::RegionKind::protective ? Rgba{0.9, 0.1, 0.1, 0.28}
                                                  : Rgba{1.0, 0.6, 0.0, 0.22};
  }
  return kind == safety::RegionKind::protective ? Rgba{0.9, 0.3, 0.3, 0.10}
                                                : Rgba{1.0, 0.85, 0.2, 0.07};
}

// The shape grown by g, as the viewer draws it (rounded edges drawn square).
void add_region(SceneBuilder& scene, const safety::RegionShape& shape, const Eigen::Isometry3d& T,
                double g, const Rgba& colour) {
  if (const auto* b = std::get_if<safety::Box>(&shape)) {
    Eigen::Isometry3d pose = T;
    pose.translation() = T * (0.5 * (b->min_m + b->max_m));
    scene.cube(pose, (b->max_m - b->min_m).array() + 2 * g, colour);
  } else if (const auto* c = std::get_if<safety::Cylinder>(&shape)) {
    Eigen::Isometry3d pose = T;
    pose.translation() =
        T * Eigen::Vector3d(c->centre_m.x(), c->centre_m.y(), 0.5 * (c->z_min_m + c->z_max_m));
    const double d = 2 * (c->radius_m + g);
    scene.cylinder(pose, {d, d, c->z_max_m - c->z_min_m + 2 * g}, colour);
  } else {
    const auto& k = std::get<safety::Capsule>(shape);
    scene.capsule(T * k.a_m, T * k.b_m, k.radius_m + g, colour);
  }
}

// A camera's frustum to `depth` metres, or a laser's fan to its range (at most 3 m).
std::vector<Eigen::Vector3d> frustum(const Device& d, const Eigen::Isometry3d& T) {
  std::vector<Eigen::Vector3d> lines;
  if (const auto& k = d.intrinsics(); k && k->valid()) {
    const double depth = 1.0;
    const double us[] = {0.0, static_cast<double>(k->width)};
    const double vs[] = {0.0, static_cast<double>(k->height)};
    std::array<Eigen::Vector3d, 4> c;
    int i = 0;
    for (const double v : vs)
      for (const double u : us)
        c[i++] =
            T * Eigen::Vector3d((u - k->cx) / k->fx * depth, (v - k->cy) / k->fy * depth, depth);
    const Eigen::Vector3d o = T.translation();
    for (const auto& p : c) lines.insert(lines.end(), {o, p});
    for (const auto& [a, b] : {std::pair{0, 1}, {1, 3}, {3, 2}, {2, 0}})
      lines.insert(lines.end(), {c[a], c[b]});
  } else if (const auto& l = d.laser(); l && l->beams > 1) {
    const double r = std::min(l->range_max_m, 3.0);
    const int steps = 24;
    const double span = l->angle_increment_rad * (l->beams - 1);
    Eigen::Vector3d prev;
    for (int s = 0; s <= steps; ++s) {
      const double a = l->angle_min_rad + span * s / steps;
      const Eigen::Vector3d p = T * Eigen::Vector3d(r * std::cos(a), r * std::sin(a), 0.0);
      if (s == 0 || s == steps) lines.insert(lines.end(), {T.translation(), p});
      if (s > 0) lines.insert(lines.end(), {prev, p});
      prev = p;
    }
  }
  return lines;
}

}  // namespace

CellFeed::CellFeed(const app::Application& app, ViewServer& server, const FeedOptions& options)
    : app_(app), server_(server), options_(options), capture_(std::make_unique<Capture>()) {
  const Pipeline& p = app.pipeline();
  const safety::Monitor* m = app.monitor();
  std::vector<std::string> roi_fields;
  if (m != nullptr)
    for (const safety::MonitorSensor& s : m->sensors()) roi_fields.push_back(s.roi_field);
  const auto is_roi = [&](const std::string& n) {
    return std::find(roi_fields.begin(), roi_fields.end(), n) != roi_fields.end();
  };
  Colour count{Colour::Kind::sum, "count", FieldType::u32, {}};
  Colour roi{Colour::Kind::any, "roi", FieldType::u8, {}};
  std::vector<Colour> values, masks;
  for (const FieldInfo& f : p.fields()) {
    if (!scalar(f.type) || f.name == "x" || f.name == "y" || f.name == "z") continue;
    if (f.aggregator == LogOddsOccupancy::name && f.type == FieldType::f32) {
      values.push_back(
          {Colour::Kind::probability,
           f.name == "occupancy" || f.name == "occupied" ? "occupancy" : "occupancy_" + f.name,
           f.type,
           {f.column}});
    } else if (f.aggregator == "count") {
      count.columns.push_back(f.column);
      count.type = f.type;
    } else if (is_roi(f.name)) {
      roi.columns.push_back(f.column);
    } else if (f.type == FieldType::u8) {
      masks.push_back({Colour::Kind::any, f.name, f.type, {f.column}});
    } else {
      values.push_back({Colour::Kind::value, f.name, f.type, {f.column}});
    }
    if (values.empty() || values.back().columns.front() != f.column) continue;
    // A value colour: the devices whose frames give it (a writer is "device/inserter").
    for (const std::string& w : f.writers) {
      const std::string device = w.substr(0, w.find('/'));
      for (std::size_t d = 0; d < app.devices().size(); ++d) {
        if (app.devices()[d].device->name() == device &&
            std::find(colour_devices_.begin(), colour_devices_.end(), d) == colour_devices_.end())
          colour_devices_.push_back(d);
      }
    }
  }
  colours_ = std::move(values);
  if (!count.columns.empty()) colours_.push_back(std::move(count));
  if (!roi.columns.empty()) colours_.push_back(std::move(roi));
  for (Colour& c : masks) colours_.push_back(std::move(c));
  // Float colours first, then the u8 masks (the message's layout).
  std::stable_partition(colours_.begin(), colours_.end(),
                        [](const Colour& c) { return !c.mask(); });

  Capture& c = *capture_;
  c.xyz.resize(3 * options_.max_voxels);
  c.values.assign(colours_.size(), std::vector<float>(options_.max_voxels));
  c.reason.reserve(1024);
  if (m != nullptr) c.regions.resize(m->regions().size());
  c.devices.resize(app.devices().size());
  took_bits_.assign(app.devices().size(), 0u);
  for (std::size_t s = 0; s < app.monitor_devices().size(); ++s)
    c.devices[app.monitor_devices()[s]].sensor = static_cast<int>(s);
  data_.reserve(options_.max_voxels * 40);

  const ChannelSchemas schemas = channel_schemas();
  // The clouds, the scene and the transforms: a slow client gets the newest; the state, the
  // timings and the health: every message, ahead of the clouds.
  enum Kind { keep_all, latest, latched };
  const auto add = [&](std::string topic, std::string_view name, std::string_view schema, Kind k) {
    return server_.add_channel({std::move(topic), "json", std::string(name), std::string(schema),
                                "jsonschema", k == latched, k != keep_all});
  };
  ch_.voxels = add("/sensorclouds/voxels", "foxglove.PointCloud", schemas.point_cloud, latest);
  ch_.roi = add("/sensorclouds/roi", "foxglove.PointCloud", schemas.point_cloud, latest);
  ch_.world =
      add("/sensorclouds/static_world", "foxglove.PointCloud", schemas.point_cloud, latched);
  ch_.scene = add("/sensorclouds/scene", "foxglove.SceneUpdate", schemas.scene_update, latest);
  ch_.tf = add("/tf", "foxglove.FrameTransforms", schemas.frame_transforms, latest);
  ch_.safety =
      add("/sensorclouds/safety", "sensorclouds.SafetyState", schemas.safety_state, keep_all);
  ch_.timings =
      add("/sensorclouds/timings", "sensorclouds.StageTimings", schemas.stage_timings, keep_all);
  ch_.health =
      add("/sensorclouds/health", "sensorclouds.SensorHealth", schemas.sensor_health, keep_all);
}

CellFeed::~CellFeed() {
  {
    const std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
}

std::vector<std::string> CellFeed::colour_fields() const {
  std::vector<std::string> names;
  for (const Colour& c : colours_) names.push_back(c.name);
  return names;
}

void CellFeed::start() {
  // The static world, once (latched): every voxel centre, sampled evenly beyond max_voxels.
  const safety::Monitor* m = app_.monitor();
  if (m != nullptr && m->world() != nullptr) {
    const std::vector<VoxelIndex> world = m->world()->voxels();
    const Grid& grid = app_.pipeline().grid();
    const std::size_t n = std::min(world.size(), std::max<std::size_t>(options_.max_voxels, 1));
    std::vector<std::byte> bytes;
    bytes.reserve(n * 12);
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3f p = grid.center_of(world[i * world.size() / n]).cast<float>();
      const auto* b = reinterpret_cast<const std::byte*>(p.data());
      bytes.insert(bytes.end(), b, b + 12);
    }
    const std::array<PackedField, 3> fields{{{"x", 0}, {"y", 4}, {"z", 8}}};
    server_.publish(ch_.world,
                    std::make_shared<const std::string>(point_cloud_json(0.0, fields, 12, bytes)),
                    wall_ns());
  }
  thread_ = std::thread([this] {
    lower_thread_priority();
    encode_loop();
  });
}

void CellFeed::on_cycle(const app::Application& app, const app::CycleReport& report) {
  // Which devices hand a frame to (nearly) every cycle: over the last 32 cycles, 24 or more.
  const auto& taken = report.devices();
  for (std::size_t d = 0; d < took_bits_.size() && d < taken.size(); ++d)
    took_bits_[d] = took_bits_[d] << 1 | (taken[d].took ? 1u : 0u);
  const std::int64_t now = now_ns();
  if (now < next_due_ns_) return;
  const bool clouds = now >= next_cloud_ns_;
  // A cycle's model holds the frames it took, and a frame field (the thermal camera's
  // temperature) values only in the cycles that took its device's frame: wait up to four cycles
  // for one that took a frame of every device that gives a value colour and of every device
  // that feeds nearly every cycle.
  bool fresh = true;
  for (std::size_t d = 0; d < took_bits_.size() && d < taken.size(); ++d) {
    const bool needed =
        std::popcount(took_bits_[d]) >= 24 ||
        std::find(colour_devices_.begin(), colour_devices_.end(), d) != colour_devices_.end();
    if (needed && !taken[d].took) fresh = false;
  }
  if (clouds && !fresh && ++waited_ < kMaxWaitCycles) return;
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock() || ready_) {
    skipped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  next_due_ns_ = now + static_cast<std::int64_t>(1e9 / options_.rate_hz);
  if (clouds) {
    next_cloud_ns_ = now + static_cast<std::int64_t>(1e9 / options_.cloud_rate_hz);
    waited_ = 0;
  }
  capture(app, report, clouds);
  ready_ = true;
  lock.unlock();
  wake_.notify_one();
  captures_.fetch_add(1, std::memory_order_relaxed);
}

void CellFeed::capture(const app::Application& app, const app::CycleReport& report, bool clouds) {
  Capture& c = *capture_;
  const Pipeline& p = app.pipeline();
  const BlockStore& store = p.store();
  const Grid& grid = p.grid();
  c.stamp_s = report.stamp_s();
  c.cycle = report.cycle();
  c.active = store.active_count();
  c.clouds = clouds;
  // At most max_voxels, evenly spread over the active set's order.
  const std::size_t n =
      clouds ? std::min(c.active, std::max<std::size_t>(options_.max_voxels, 1)) : 0;
  const std::span<const std::uint32_t> slots = store.active_slots();
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t id = n == c.active ? i : i * c.active / n;
    const Eigen::Vector3d centre = grid.center_of(store.voxel_of_slot(slots[id]));
    c.xyz[3 * i] = static_cast<float>(centre.x());
    c.xyz[3 * i + 1] = static_cast<float>(centre.y());
    c.xyz[3 * i + 2] = static_cast<float>(centre.z());
    const auto vid = static_cast<std::uint32_t>(id);
    for (std::size_t k = 0; k < colours_.size(); ++k) {
      const Colour& col = colours_[k];
      float v = 0.0f;
      for (const std::size_t column : col.columns) {
        const float x = read_as_float(col.type, store.element(column, vid));
        if (col.kind == Colour::Kind::any) {
          v = std::max(v, x != 0.0f ? 1.0f : 0.0f);
        } else {
          v += x;
        }
      }
      if (col.kind == Colour::Kind::probability) v = static_cast<float>(probability(v));
      c.values[k][i] = v;
    }
  }
  c.n = n;
  for (std::size_t s = 0; s < c.stage_ns.size(); ++s)
    c.stage_ns[s] = p.timing(static_cast<StageId>(s)).last_ns();

  const safety::Monitor* m = app.monitor();
  c.monitor = m != nullptr;
  if (m != nullptr) {
    c.state = m->state();
    c.reason.assign(m->verdict().reason);
    c.speed_mps = m->robot_speed_mps();
    c.command = m->last_command();
    for (std::size_t r = 0; r < c.regions.size(); ++r) {
      const safety::PlacedRegion& placed = m->placed(r);
      c.regions[r] = {placed.T_world_region(), placed.grow_m(), m->region_violated(r),
                      m->fused_cluster(r)};
    }
    const safety::RobotBody& body = m->robot_body();
    c.link_count = std::min(body.size(), c.links.size());
    for (std::size_t i = 0; i < c.link_count; ++i) c.links[i] = body.link(i);
  }
  const auto devices = app.devices();
  const auto& cycles = report.devices();
  for (std::size_t d = 0; d < c.devices.size(); ++d) {
    Capture::Device& out = c.devices[d];
    const Device& dev = *devices[d].device;
    out.T_world_sensor = dev.moving() ? dev.pose_at(c.stamp_s) : dev.T_world_sensor();
    if (d < cycles.size()) {
      out.frames = cycles[d].frames_total;
      out.took = cycles[d].took;
    }
    if (m != nullptr && out.sensor >= 0) {
      const auto s = static_cast<std::size_t>(out.sensor);
      out.healthy = m->sensor_healthy(s);
      out.masked = m->sensor_masked(s);
      out.masked_fraction = m->masked_fraction(s);
    }
  }
}

void CellFeed::encode_loop() {
  std::unique_lock lock(mutex_);
  for (;;) {
    wake_.wait(lock, [this] { return ready_ || stop_; });
    if (stop_) return;
    encode();  // holding the lock: the cycle skips its copies meanwhile
    ready_ = false;
    lock.unlock();  // counted as done once the next copy can go ahead
    encoded_.fetch_add(1, std::memory_order_relaxed);
    lock.lock();
  }
}

FeedStats CellFeed::stats() const {
  return {captures_.load(), skipped_.load(), encoded_.load(), last_active_.load(),
          last_sent_.load()};
}

void CellFeed::encode() {
  const Capture& c = *capture_;
  const std::uint64_t t = wall_ns();
  last_active_ = c.active;
  if (c.clouds) last_sent_ = c.n;
  const auto publish = [&](std::uint32_t ch, std::string text) {
    server_.publish(ch, std::make_shared<const std::string>(std::move(text)), t);
  };

  // Voxels: x, y, z, the float colours, then the u8 masks.
  std::vector<PackedField> fields{{"x", 0}, {"y", 4}, {"z", 8}};
  std::uint32_t stride = 12;
  for (const Colour& col : colours_) {
    fields.push_back({col.name, stride, col.mask() ? NumericType::uint8 : NumericType::float32});
    stride += col.mask() ? 1 : 4;
  }
  if (c.clouds && server_.subscribed(ch_.voxels)) {
    data_.resize(c.n * stride);
    std::byte* o = data_.data();
    for (std::size_t i = 0; i < c.n; ++i) {
      std::memcpy(o, &c.xyz[3 * i], 12);
      o += 12;
      for (std::size_t k = 0; k < colours_.size(); ++k) {
        if (colours_[k].mask()) {
          *o++ = static_cast<std::byte>(c.values[k][i] != 0.0f ? 1 : 0);
        } else {
          std::memcpy(o, &c.values[k][i], 4);
          o += 4;
        }
      }
    }
    publish(ch_.voxels, point_cloud_json(c.stamp_s, fields, stride, data_));
  }
  const auto roi = std::find_if(colours_.begin(), colours_.end(),
                                [](const Colour& col) { return col.name == "roi"; });
  if (c.clouds && server_.subscribed(ch_.roi) && roi != colours_.end()) {
    const auto& flags = c.values[static_cast<std::size_t>(roi - colours_.begin())];
    data_.clear();
    for (std::size_t i = 0; i < c.n; ++i) {
      if (flags[i] == 0.0f) continue;
      const auto* b = reinterpret_cast<const std::byte*>(&c.xyz[3 * i]);
      data_.insert(data_.end(), b, b + 12);
    }
    publish(ch_.roi, point_cloud_json(c.stamp_s, std::span(fields).first(3), 12, data_));
  }

  const safety::Monitor* m = app_.monitor();
  const auto devices = app_.devices();
  if (server_.subscribed(ch_.scene)) {
    SceneBuilder scene(c.stamp_s);
    if (m != nullptr) {
      for (std::size_t r = 0; r < c.regions.size(); ++r) {
        const safety::RegionSpec& spec = m->regions()[r];
        const Capture::Region& g = c.regions[r];
        const std::array<std::pair<std::string_view, std::string>, 3> meta{
            {{"kind", std::string(safety::name_of(spec.kind))},
             {"violated", g.violated ? "true" : "false"},
             {"grow_m", fmt::format("{:.3f}", g.grow_m)}}};
        scene.entity(fmt::format("region/{}", spec.name), meta);
        add_region(scene, spec.shape, g.T_world_region, g.grow_m,
                   region_colour(spec.kind, g.violated));
      }
      scene.entity("robot");
      for (std::size_t i = 0; i < c.link_count; ++i) {
        const safety::RobotBody::Link& l = c.links[i];
        scene.capsule(l.a.cast<double>(), l.b.cast<double>(), l.radius_m, {0.55, 0.6, 0.7, 0.35});
      }
    }
    for (std::size_t d = 0; d < devices.size(); ++d) {
      const Device& dev = *devices[d].device;
      const std::vector<Eigen::Vector3d> lines = frustum(dev, c.devices[d].T_world_sensor);
      if (lines.empty()) continue;
      scene.entity(fmt::format("sensor/{}", dev.name()));
      const bool ok = c.devices[d].healthy && !c.devices[d].masked;
      scene.lines(lines, 1.5, ok ? Rgba{0.2, 0.8, 1.0, 0.9} : Rgba{1.0, 0.2, 0.2, 1.0});
      scene.text(c.devices[d].T_world_sensor.translation(), dev.name(), 12, {1, 1, 1, 1});
    }
    publish(ch_.scene, scene.finish());
  }
  if (server_.subscribed(ch_.tf)) {
    std::string tf = R"({"transforms":[)";
    for (std::size_t d = 0; d < devices.size(); ++d) {
      if (d > 0) tf += ',';
      const Eigen::Isometry3d& T = c.devices[d].T_world_sensor;
      Eigen::Quaterniond q(T.linear());
      q.normalize();
      tf += fmt::format(
          R"({{"timestamp":{},"parent_frame_id":"world","child_frame_id":{},)"
          R"("translation":{{"x":{},"y":{},"z":{}}},"rotation":{{"x":{},"y":{},"z":{},"w":{}}}}})",
          time_json(c.stamp_s), json_string(devices[d].device->name()), T.translation().x(),
          T.translation().y(), T.translation().z(), q.x(), q.y(), q.z(), q.w());
    }
    tf += "]}";
    publish(ch_.tf, std::move(tf));
  }
  if (server_.subscribed(ch_.safety)) {
    std::string regions;
    if (m != nullptr) {
      for (std::size_t r = 0; r < c.regions.size(); ++r) {
        const safety::RegionSpec& spec = m->regions()[r];
        if (r > 0) regions += ',';
        regions += fmt::format(
            R"({{"name":{},"kind":"{}","violated":{},"fused_points":{},"min_points":{}}})",
            json_string(spec.name), safety::name_of(spec.kind), c.regions[r].violated,
            c.regions[r].fused, spec.density.min_points);
      }
    }
    std::string command = "null";
    if (c.command) {
      command = fmt::format(R"({{"kind":"{}","speed_fraction":{},"stamp":{}}})",
                            c.command->kind == robot::MotionCommand::run    ? "run"
                            : c.command->kind == robot::MotionCommand::slow ? "slow"
                                                                            : "stop",
                            c.command->speed_fraction, time_json(c.command->stamp_s));
    }
    publish(ch_.safety,
            fmt::format(R"({{"timestamp":{},"cycle":{},"monitor":{},"state":"{}","reason":{},)"
                        R"("robot_speed_mps":{},"command":{},"regions":[{}]}})",
                        time_json(c.stamp_s), c.cycle, c.monitor,
                        c.monitor ? safety::name_of(c.state) : "NONE", json_string(c.reason),
                        std::isfinite(c.speed_mps) ? c.speed_mps : 0.0, command, regions));
  }
  if (server_.subscribed(ch_.timings)) {
    std::string stages;
    for (std::size_t s = 0; s < kStageNames.size(); ++s) {
      if (s > 0) stages += ',';
      stages +=
          fmt::format(R"("{}":{:.1f})", kStageNames[s], static_cast<double>(c.stage_ns[s]) / 1e3);
    }
    publish(ch_.timings, fmt::format(R"({{"timestamp":{},"cycle":{},"stage_us":{{{}}}}})",
                                     time_json(c.stamp_s), c.cycle, stages));
  }
  if (server_.subscribed(ch_.health)) {
    std::string list;
    for (std::size_t d = 0; d < devices.size(); ++d) {
      const Capture::Device& dv = c.devices[d];
      if (d > 0) list += ',';
      list += fmt::format(
          R"({{"name":{},"safety_sensor":{},"frames":{},"took":{},"healthy":{},"masked":{},)"
          R"("masked_fraction":{}}})",
          json_string(devices[d].device->name()), dv.sensor >= 0, dv.frames, dv.took, dv.healthy,
          dv.masked, std::isfinite(dv.masked_fraction) ? dv.masked_fraction : 0.0);
    }
    const ServerStats s = server_.stats();
    publish(ch_.health,
            fmt::format(R"({{"timestamp":{},"devices":[{}],"viewer":{{"voxels_active":{},)"
                        R"("voxels_sent":{},"clients":{},"dropped":{},"skipped_captures":{}}}}})",
                        time_json(c.stamp_s), list, c.active, last_sent_.load(), s.clients,
                        s.dropped, skipped_.load()));
  }
}

}  // namespace sc::view
