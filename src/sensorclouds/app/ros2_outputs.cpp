#include "sensorclouds/app/ros2_outputs.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cstring>

#include "sensorclouds/ros2/point_cloud2.hpp"

namespace sc::app {

namespace {

bool scalar(FieldType t) {
  return t != FieldType::vec3f;
}

std::uint8_t state_code(safety::SafetyState s) {
  return static_cast<std::uint8_t>(s);
}

}  // namespace

struct Ros2Outputs::Capture {
  // Fixed at construction.
  std::vector<std::string> field_names;
  std::vector<FieldType> field_types;
  std::vector<std::size_t> field_columns;
  std::vector<std::size_t> roi_columns;
  std::vector<std::string> stage_names;
  std::vector<std::string> device_names;
  std::vector<std::string> region_names;
  // Each capture.
  double stamp_s = 0.0;
  std::uint64_t cycle = 0;
  bool monitor = false, cloud = false, diagnostics = false;
  safety::SafetyState state = safety::SafetyState::stop;
  std::string reason;
  double speed_fraction = 0.0;
  std::vector<std::uint8_t> violated;  // per region
  std::size_t n = 0, roi_n = 0;
  std::size_t deviating = 0;  // every active voxel a safety sensor's deviation marks
  std::vector<float> x, y, z, roi_x, roi_y, roi_z;
  std::vector<std::vector<std::byte>> values;  // per field, n elements
  std::vector<std::uint64_t> stage_ns;
  std::vector<std::uint64_t> frames;  // per device
  std::vector<std::uint8_t> healthy;  // per device: the monitor's watchdog (1 without a monitor)
};

struct Ros2Outputs::Writers {
  ros2::Writer<ros2::PointCloud2> voxels, roi;
  ros2::Writer<ros2::SafetyState> safety;
  ros2::Writer<ros2::DiagnosticArray> diagnostics;
  ros2::CloudBuffer voxel_buffer, roi_buffer;
  Writers(ros2::Participant& p, const std::string& prefix)
      : voxels(p, prefix + "/voxels", ros2::sensor_data_qos()),
        roi(p, prefix + "/roi", ros2::sensor_data_qos()),
        safety(p, prefix + "/safety", ros2::default_qos()),
        diagnostics(p, "/diagnostics", ros2::default_qos()) {}
};

Ros2Outputs::Ros2Outputs(const Application& app, ros2::Participant& participant,
                         const Ros2OutputOptions& options)
    : options_(options),
      writers_(std::make_unique<Writers>(participant, options.prefix)),
      capture_(std::make_unique<Capture>()) {
  Capture& c = *capture_;
  const Pipeline& p = app.pipeline();
  std::vector<std::string> roi_fields;
  if (const safety::Monitor* m = app.monitor()) {
    for (const safety::MonitorSensor& s : m->sensors()) roi_fields.push_back(s.roi_field);
    for (const safety::RegionSpec& r : m->regions()) c.region_names.push_back(r.name);
  }
  for (const FieldInfo& f : p.fields()) {
    if (std::find(roi_fields.begin(), roi_fields.end(), f.name) != roi_fields.end())
      c.roi_columns.push_back(f.column);
    if (!scalar(f.type) || f.name == "x" || f.name == "y" || f.name == "z") continue;
    c.field_names.push_back(f.name);
    c.field_types.push_back(f.type);
    c.field_columns.push_back(f.column);
  }
  const std::size_t cap = std::min(options_.max_voxels, p.store().active_capacity());
  for (auto* v : {&c.x, &c.y, &c.z, &c.roi_x, &c.roi_y, &c.roi_z}) v->resize(cap);
  for (FieldType t : c.field_types) c.values.emplace_back(cap * size_of(t));
  c.reason.reserve(512);
  c.violated.resize(c.region_names.size());
  c.stage_names = {"reset", "insert", "aggregate", "process", "cycle"};  // StageId's order
  static_assert(static_cast<std::size_t>(StageId::count) == 5);
  c.stage_ns.resize(c.stage_names.size());
  for (const AppDevice& d : app.devices()) c.device_names.push_back(d.device->name());
  c.frames.resize(c.device_names.size());
  c.healthy.resize(c.device_names.size());
  thread_ = std::thread([this] { loop(); });
}

Ros2Outputs::~Ros2Outputs() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  wake_.notify_one();
  thread_.join();
}

const std::vector<std::string>& Ros2Outputs::fields() const {
  return capture_->field_names;
}

Ros2OutputStats Ros2Outputs::stats() const {
  return {states_.load(), clouds_.load(), skipped_.load(), diagnostics_.load()};
}

void Ros2Outputs::on_cycle(const Application& app, const CycleReport& report) {
  std::unique_lock lock(mutex_, std::try_to_lock);
  if (!lock.owns_lock() || ready_) {
    skipped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  Capture& c = *capture_;
  const Pipeline& p = app.pipeline();
  const BlockStore& store = p.store();
  const Grid& grid = p.grid();
  c.stamp_s = report.stamp_s();
  c.cycle = report.cycle();
  c.cloud = c.stamp_s >= next_cloud_s_;
  if (c.cloud) next_cloud_s_ = c.stamp_s + 1.0 / options_.cloud_rate_hz;
  c.diagnostics = c.stamp_s >= next_diag_s_;
  if (c.diagnostics) next_diag_s_ = c.stamp_s + 1.0;
  c.n = c.roi_n = 0;
  const auto in_roi = [&](std::uint32_t id) {
    for (const std::size_t col : c.roi_columns) {
      if (std::to_integer<std::uint8_t>(*store.element(col, id)) != 0) return true;
    }
    return false;
  };
  // The deviating voxels, counted every cycle for the state (the ROI cloud samples them).
  c.deviating = 0;
  for (std::uint32_t id = 0, active = static_cast<std::uint32_t>(store.active_count());
       id < active && !c.roi_columns.empty(); ++id)
    c.deviating += in_roi(id) ? 1 : 0;
  if (c.cloud) {
    const std::size_t active = store.active_count();
    const std::size_t n = std::min(active, c.x.size());
    const std::span<const std::uint32_t> slots = store.active_slots();
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t id = n == active ? i : i * active / n;
      const Eigen::Vector3d centre = grid.center_of(store.voxel_of_slot(slots[id]));
      const auto vid = static_cast<std::uint32_t>(id);
      c.x[i] = static_cast<float>(centre.x());
      c.y[i] = static_cast<float>(centre.y());
      c.z[i] = static_cast<float>(centre.z());
      for (std::size_t k = 0; k < c.field_columns.size(); ++k) {
        const std::size_t bytes = size_of(c.field_types[k]);
        std::memcpy(c.values[k].data() + i * bytes, store.element(c.field_columns[k], vid), bytes);
      }
      if (in_roi(vid)) {
        c.roi_x[c.roi_n] = c.x[i];
        c.roi_y[c.roi_n] = c.y[i];
        c.roi_z[c.roi_n] = c.z[i];
        ++c.roi_n;
      }
    }
    c.n = n;
  }
  for (std::size_t s = 0; s < c.stage_ns.size(); ++s)
    c.stage_ns[s] = p.timing(static_cast<StageId>(s)).last_ns();
  const safety::Monitor* m = app.monitor();
  c.monitor = m != nullptr;
  std::fill(c.healthy.begin(), c.healthy.end(), std::uint8_t{1});
  if (m != nullptr) {
    c.state = m->state();
    c.reason.assign(m->verdict().reason);
    c.speed_fraction = m->last_command() ? m->last_command()->speed_fraction : 0.0;
    for (std::size_t r = 0; r < c.violated.size(); ++r) c.violated[r] = m->region_violated(r);
    const auto idx = app.monitor_devices();
    for (std::size_t s = 0; s < idx.size(); ++s) c.healthy[idx[s]] = m->sensor_healthy(s);
  }
  const auto& cycles = report.devices();
  for (std::size_t d = 0; d < c.frames.size() && d < cycles.size(); ++d)
    c.frames[d] = cycles[d].frames_total;
  ready_ = true;
  lock.unlock();
  wake_.notify_one();
}

void Ros2Outputs::loop() {
  std::unique_lock lock(mutex_);
  for (;;) {
    wake_.wait(lock, [&] { return stop_ || ready_; });
    if (stop_) return;
    try {
      send(*capture_);
    } catch (const std::exception& e) {
      fmt::print(stderr, "ros2: outputs: {}\n", e.what());
    }
    ready_ = false;
  }
}

void Ros2Outputs::send(Capture& c) {
  Writers& w = *writers_;
  const ros2::Time stamp = ros2::to_time(c.stamp_s + options_.epoch_s);
  ros2::Header header{stamp, options_.frame_id.data()};
  if (c.cloud) {
    std::vector<FrameColumn> cols = {{"x", FieldType::f32, c.x.data()},
                                     {"y", FieldType::f32, c.y.data()},
                                     {"z", FieldType::f32, c.z.data()}};
    for (std::size_t k = 0; k < c.field_names.size(); ++k)
      cols.push_back({c.field_names[k], c.field_types[k], c.values[k].data()});
    ros2::PointCloud2 cloud{};
    ros2::pack(cols, c.n, w.voxel_buffer, cloud);
    cloud.header = header;
    cloud.is_dense = false;
    w.voxels.write(cloud);
    const FrameColumn roi_cols[] = {{"x", FieldType::f32, c.roi_x.data()},
                                    {"y", FieldType::f32, c.roi_y.data()},
                                    {"z", FieldType::f32, c.roi_z.data()}};
    ros2::PointCloud2 roi{};
    ros2::pack(roi_cols, c.roi_n, w.roi_buffer, roi);
    roi.header = header;
    w.roi.write(roi);
    clouds_.fetch_add(1);
  }
  if (c.monitor) {
    std::vector<char*> names;
    for (std::size_t r = 0; r < c.violated.size(); ++r) {
      if (c.violated[r]) names.push_back(c.region_names[r].data());
    }
    std::string fault;
    if (c.state == safety::SafetyState::stop) {
      const std::size_t colon = c.reason.find(':');
      const std::string_view head = std::string_view(c.reason).substr(0, colon);
      if (colon != std::string::npos && head.find(' ') == std::string_view::npos) fault = head;
    }
    ros2::SafetyState s{};
    s.header = header;
    s.cycle = c.cycle;
    s.state = state_code(c.state);
    s.reason = c.reason.data();
    s.fault = fault.data();
    s.speed_scale = c.speed_fraction;
    s.violated_regions = ros2::borrow<dds_sequence_string>(std::span(names));
    s.deviating_voxels = static_cast<std::uint32_t>(c.deviating);
    w.safety.write(s);
    states_.fetch_add(1);
  }
  if (c.diagnostics) {
    std::vector<std::string> text;
    text.reserve(c.stage_names.size() + 2 * c.device_names.size() + 4);
    std::vector<ros2::KeyValue> timing;
    for (std::size_t s = 0; s < c.stage_names.size(); ++s) {
      text.push_back(fmt::format("{:.1f}", static_cast<double>(c.stage_ns[s]) * 1e-3));
      timing.push_back({c.stage_names[s].data(), text.back().data()});
    }
    std::vector<ros2::DiagnosticStatus> status;
    static char kTiming[] = "sensorclouds: stage timings (us)";
    static char kOk[] = "";
    static char kHw[] = "sensorclouds";
    status.push_back(
        {0, kTiming, kOk, kHw,
         ros2::borrow<dds_sequence_diagnostic_msgs_msg_dds__KeyValue_>(std::span(timing))});
    std::vector<std::string> names, messages;
    std::vector<std::array<ros2::KeyValue, 1>> frames(c.device_names.size());
    names.reserve(c.device_names.size());
    messages.reserve(c.device_names.size());
    for (std::size_t d = 0; d < c.device_names.size(); ++d) {
      names.push_back(fmt::format("sensorclouds: device {}", c.device_names[d]));
      messages.push_back(c.healthy[d] ? "ok" : "fault: the monitor's watchdog");
      text.push_back(fmt::format("{}", c.frames[d]));
      static char kFrames[] = "frames";
      frames[d][0] = {kFrames, text.back().data()};
      status.push_back({static_cast<std::uint8_t>(c.healthy[d] ? 0 : 2), names.back().data(),
                        messages.back().data(), kHw,
                        ros2::borrow<dds_sequence_diagnostic_msgs_msg_dds__KeyValue_>(
                            std::span<ros2::KeyValue>(frames[d]))});
    }
    ros2::DiagnosticArray a{};
    a.header = header;
    a.status =
        ros2::borrow<dds_sequence_diagnostic_msgs_msg_dds__DiagnosticStatus_>(std::span(status));
    w.diagnostics.write(a);
    diagnostics_.fetch_add(1);
  }
}

}  // namespace sc::app
