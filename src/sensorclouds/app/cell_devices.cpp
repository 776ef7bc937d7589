#include "sensorclouds/app/cell_devices.hpp"

#include <cmath>
#include <cstring>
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

void CellDevices::render(Device& device, double t) {
  Sensor& s = sensor_of(device);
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
