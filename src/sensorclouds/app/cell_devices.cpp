#include "sensorclouds/app/cell_devices.hpp"

#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "sensorclouds/modules/depth_inserter.hpp"
#include "sensorclouds/modules/laser_inserter.hpp"
#include "sensorclouds/modules/thermal_projection.hpp"

namespace sc::app {

PinholeIntrinsics to_intrinsics(const sim::PinholeIntrinsics& k) {
  return {static_cast<std::uint32_t>(k.width),
          static_cast<std::uint32_t>(k.height),
          k.fx,
          k.fy,
          k.cx,
          k.cy};
}

namespace {

const std::vector<FieldDecl> kRgbdFields = {{"depth", FieldType::f32}, {"rgb", FieldType::vec3f}};
const std::vector<FieldDecl> kLaserFields = {{"range", FieldType::f32}};
const std::vector<FieldDecl> kThermalFields = {{"temperature", FieldType::f32}};

LaserGeometry laser_geometry(const sim::LaserScannerSpec& s) {
  return {s.angle_min_rad, s.angle_increment_rad, static_cast<std::uint32_t>(s.beam_count),
          s.range_min_m, s.range_max_m};
}

}  // namespace

CellDevices::CellDevices(const sim::RobotCell& cell, std::uint64_t seed)
    : cell_(cell),
      rgbd_("rgbd", kRgbdFields, cell.rgbd_camera().T_world_sensor()),
      laser_("laser", kLaserFields, cell.laser_scanner().T_world_sensor()),
      thermal_("thermal", kThermalFields, cell.thermal_camera().T_world_sensor()) {
  rgbd_.set_kind(FrameKind::depth_image)
      .set_intrinsics(to_intrinsics(cell.rgbd_camera().intrinsics()));
  laser_.set_kind(FrameKind::laser_scan).set_laser(laser_geometry(cell.laser_scanner().spec()));
  thermal_.set_kind(FrameKind::image)
      .set_intrinsics(to_intrinsics(cell.thermal_camera().intrinsics()));
  for (std::size_t i = 0; i < sensors_.size(); ++i)
    sensors_[i].rng.seed(seed * 1000003u + i * 7919u + 17u);
}

double CellDevices::rate_hz(const Device& device) const {
  if (&device == &rgbd_) return cell_.rgbd_camera().rate_hz();
  if (&device == &laser_) return cell_.laser_scanner().spec().rate_hz;
  if (&device == &thermal_) return cell_.thermal_camera().rate_hz();
  throw std::invalid_argument("device '" + device.name() + "' is not one of the cell's sensors");
}

CellDevices::Sensor& CellDevices::sensor_of(const Device& device) {
  if (&device == &rgbd_) return sensors_[0];
  if (&device == &laser_) return sensors_[1];
  if (&device == &thermal_) return sensors_[2];
  throw std::invalid_argument("device '" + device.name() + "' is not one of the cell's sensors");
}

std::string_view name_of(SensorFault::Kind k) {
  switch (k) {
    case SensorFault::Kind::drop:
      return "drop";
    case SensorFault::Kind::freeze:
      return "freeze";
    case SensorFault::Kind::repeat:
      return "repeat";
    case SensorFault::Kind::reorder:
      return "reorder";
    case SensorFault::Kind::delay:
      return "delay";
    case SensorFault::Kind::mask:
      return "mask";
  }
  return "?";
}

std::optional<robot::JointState> NanJointsFrom::joint_state(double now_s) {
  std::optional<robot::JointState> s = inner_.joint_state(now_s);
  if (s && s->stamp_s >= from_s_ - 1e-9) {
    for (std::size_t j = 0; j < s->count; ++j) s->q_rad[j] = std::numeric_limits<double>::quiet_NaN();
  }
  return s;
}

void CellDevices::inject(const SensorFault& fault) {
  Device* device = nullptr;
  for (Device* d : all()) {
    if (d->name() == fault.device) device = d;
  }
  if (device == nullptr)
    throw std::invalid_argument("no simulated sensor is named '" + fault.device + "'");
  Sensor& s = sensor_of(*device);
  s.fault = fault;
  s.faulty_frames = 0;
}

void CellDevices::render_at(Device& device, Sensor& s, double t) {
  OwnedFrame& f = device.frame_to_fill();
  if (&device == &rgbd_) {
    cell_.render_rgbd(t, s.rng, rgbd_scratch_);
    const std::size_t n = rgbd_scratch_.depth.depth_m.size();
    f.reshape(kRgbdFields, n);
    std::memcpy(f.data("depth"), rgbd_scratch_.depth.depth_m.data(), n * sizeof(float));
    std::memcpy(f.data("rgb"), rgbd_scratch_.rgb.data(), n * 3 * sizeof(float));
    f.width = static_cast<std::uint32_t>(rgbd_scratch_.width());
    f.height = static_cast<std::uint32_t>(rgbd_scratch_.height());
  } else if (&device == &laser_) {
    const sim::LaserScan scan = cell_.render_laser(t, s.rng);
    f.reshape(kLaserFields, scan.size());
    std::memcpy(f.data("range"), scan.range_m.data(), scan.size() * sizeof(float));
    f.width = static_cast<std::uint32_t>(scan.size());
    f.height = 1;
  } else {
    const sim::ThermalImage img = cell_.render_thermal(t, s.rng);
    f.reshape(kThermalFields, img.temperature_c.size());
    std::memcpy(f.data("temperature"), img.temperature_c.data(),
                img.temperature_c.size() * sizeof(float));
    f.width = static_cast<std::uint32_t>(img.width);
    f.height = static_cast<std::uint32_t>(img.height);
  }
  f.stamp_s = t;
  f.sequence = s.sequence++;
}

namespace {

// Something 0.4 m in front of the lens over a centred rectangle of 80 % of the image (of the
// scan's beams): the view a hand or a sheet of cardboard leaves.
void cover(OwnedFrame& f, double area) {
  constexpr float kNear = 0.4f;
  const double side = std::sqrt(area);
  if (float* range = f.column<float>("range")) {
    const auto n = static_cast<std::size_t>(f.count());
    const auto skip = static_cast<std::size_t>(0.5 * (1.0 - area) * static_cast<double>(n));
    for (std::size_t i = skip; i < n - skip; ++i) range[i] = kNear;
    return;
  }
  float* depth = f.column<float>("depth");
  float* rgb = f.column<float>("rgb");
  const auto margin = [side](std::uint32_t n) {
    return static_cast<std::uint32_t>(0.5 * (1.0 - side) * n);
  };
  for (std::uint32_t v = margin(f.height); v < f.height - margin(f.height); ++v) {
    for (std::uint32_t u = margin(f.width); u < f.width - margin(f.width); ++u) {
      const std::size_t i = std::size_t{v} * f.width + u;
      if (depth != nullptr) depth[i] = kNear;
      if (rgb != nullptr) rgb[3 * i] = rgb[3 * i + 1] = rgb[3 * i + 2] = 0.3f;
    }
  }
}

}  // namespace

bool CellDevices::render_faulty(Device& device, Sensor& s, double t) {
  using Kind = SensorFault::Kind;
  const double period = 1.0 / rate_hz(device);
  const int k = s.faulty_frames++;  // 0: the first frame due at or after the fault's time
  OwnedFrame& f = device.frame_to_fill();
  const auto again = [&] {  // the held frame once more: its stamp and sequence
    const std::uint64_t next = s.sequence;
    render_at(device, s, s.held_stamp_s);
    f.sequence = s.held_sequence;
    s.sequence = next;
  };
  switch (s.fault->kind) {
    case Kind::drop:
      return false;
    case Kind::delay:
      if (k < 3) return false;  // in flight
      render_at(device, s, t - 3.0 * period);
      return true;
    case Kind::freeze:
    case Kind::repeat:
      if (k == 0) {
        render_at(device, s, t);
        s.held_stamp_s = f.stamp_s;
        s.held_sequence = f.sequence;
        return true;
      }
      if (k == 1 || s.fault->kind == Kind::freeze) {
        again();
        return true;
      }
      break;
    case Kind::reorder:
      if (k == 0) {  // held back: it arrives after the next frame
        s.held_stamp_s = t;
        s.held_sequence = s.sequence++;
        return false;
      }
      if (k == 2) {
        again();
        return true;
      }
      break;
    case Kind::mask:
      render_at(device, s, t);
      cover(f, s.fault->area);
      return true;
  }
  render_at(device, s, t);
  return true;
}

bool CellDevices::render(Device& device, double t) {
  Sensor& s = sensor_of(device);
  if (s.fault && t >= s.fault->from_s - 1e-9) return render_faulty(device, s, t);
  render_at(device, s, t);
  return true;
}

int CellDevices::publish_due(double t) {
  int published = 0;
  for (Device* d : all()) {
    Sensor& s = sensor_of(*d);
    const double rate = rate_hz(*d);
    // Frame j is due at j / rate; publish the newest due one, counting those it replaces.
    const auto due = static_cast<std::uint64_t>(std::floor(t * rate + 1e-9)) + 1;
    if (due <= s.next_frame) continue;
    const std::uint64_t newest = due - 1;
    // Frames skipped here would have been replaced before any cycle could take them; the
    // generator still advances for each, as rendering them would have.
    for (std::uint64_t j = s.next_frame; j < newest; ++j) {
      publish(*d, static_cast<double>(j) / rate);
      ++published;
    }
    publish(*d, static_cast<double>(newest) / rate);
    ++published;
    s.next_frame = due;
  }
  return published;
}

void register_default_inserters(CellDevices& devices) {
  devices.rgbd().register_inserter(RgbdInserter(*devices.rgbd().intrinsics()));
  devices.laser().register_inserter(LaserScanInserter(*devices.laser().laser()));
  devices.thermal().register_inserter(ThermalProjection{
      .intrinsics = *devices.thermal().intrinsics(), .occlusion_margin_m = 0.10f});
}

}  // namespace sc::app
