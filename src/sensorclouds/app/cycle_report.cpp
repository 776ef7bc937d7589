#include "sensorclouds/app/cycle_report.hpp"

#include <fmt/core.h>

#include <span>

#include "sensorclouds/io/pcd.hpp"

namespace sc::app {
namespace {

// JSON string of a name (names are letters, digits and a few marks; escape the rest).
std::string json_string(std::string_view s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') {
      out.push_back('\\');
      out.push_back(c);
    } else if (static_cast<unsigned char>(c) < 0x20) {
      out.append(fmt::format("\\u{:04x}", static_cast<int>(c)));
    } else {
      out.push_back(c);
    }
  }
  out.push_back('"');
  return out;
}

double us(const DurationRing& r) {
  return static_cast<double>(r.last_ns()) / 1000.0;
}

}  // namespace

CycleReport::CycleReport(const Application& app) {
  for (const AppDevice& d : app.devices()) devices_.push_back({d.device->name()});
  taken_.assign(devices_.size(), 0);
  for (const FieldInfo& f : app.pipeline().fields()) {
    if (f.aggregator.empty() && f.type == FieldType::u8 && f.lifetime == Lifetime::frame)
      masks_.push_back({f.name, f.column});
  }
}

void CycleReport::update(const Application& app, double stamp_s) {
  const Pipeline& p = app.pipeline();
  cycle_ = p.cycles();
  stamp_s_ = stamp_s;
  for (std::size_t i = 0; i < devices_.size(); ++i) {
    DeviceCycle& d = devices_[i];
    const Device& dev = *app.devices()[i].device;
    const std::optional<PointFrame> f = dev.current();
    // A frame taken this cycle; one that repeats the last (a fault) counts, for the watchdog.
    d.took = f && dev.frames_taken() != taken_[i];
    taken_[i] = dev.frames_taken();
    d.points = d.dropped = d.sampled = 0;
    if (!d.took) continue;
    d.sequence = f->sequence;
    d.stamp_s = f->stamp_s;
    d.points = f->count;
    ++d.frames_total;
    for (const InserterStats& s : p.inserter_stats()) {
      if (s.device == d.name) d.dropped += s.cycle.dropped();
    }
    for (const auto& proj : dev.projections()) d.sampled += proj->counts().sampled;
  }
  found_.clear();
  const std::size_t n = p.active_voxels();
  for (const Mask& m : masks_) {
    const auto* v = p.store().frame_values<std::uint8_t>(m.column);
    std::uint64_t set = 0;
    for (std::size_t k = 0; k < n; ++k) set += v[k] != 0;
    found_.emplace_back(m.name, set);
  }
  for (const NamedExport& x : app.exports()) found_.emplace_back(x.name, x.buffer->size());
}

std::string CycleReport::found_text() const {
  std::string s;
  for (const auto& [name, count] : found_) {
    if (!s.empty()) s.append(", ");
    s.append(fmt::format("{} {} voxels", name, count));
  }
  return s.empty() ? "no processor output" : s;
}

std::string CycleReport::json(const Pipeline& p) const {
  std::string s = fmt::format(
      "{{\"cycle\":{},\"stamp_s\":{:.6f},\"us\":{{\"reset\":{:.1f},\"insert\":{:.1f},"
      "\"aggregate\":{:.1f},\"process\":{:.1f},\"cycle\":{:.1f}}},\"devices\":{{",
      cycle_, stamp_s_, us(p.timing(StageId::reset)), us(p.timing(StageId::insert)),
      us(p.timing(StageId::aggregate)), us(p.timing(StageId::process)),
      us(p.timing(StageId::cycle)));
  for (std::size_t i = 0; i < devices_.size(); ++i) {
    const DeviceCycle& d = devices_[i];
    s.append(
        fmt::format("{}{}:{{\"frames\":{},\"sequence\":{},\"points\":{},\"dropped\":{},"
                    "\"sampled\":{}}}",
                    i == 0 ? "" : ",", json_string(d.name), d.took ? 1 : 0,
                    d.took ? fmt::format("{}", d.sequence) : std::string("null"), d.points,
                    d.dropped, d.sampled));
  }
  s.append(fmt::format("}},\"active_voxels\":{},\"found\":{{", p.active_voxels()));
  for (std::size_t i = 0; i < found_.size(); ++i) {
    s.append(
        fmt::format("{}{}:{}", i == 0 ? "" : ",", json_string(found_[i].first), found_[i].second));
  }
  s.append("}}");
  return s;
}

void fill_monitor_frames(Application& app, const CycleReport& report) {
  const std::span<safety::SensorFrame> frames = app.monitor_frames();
  const std::span<const std::size_t> index = app.monitor_devices();
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const DeviceCycle& d = report.devices()[index[i]];
    frames[i] = {d.took, d.stamp_s, d.sequence, {}, 0, 0};
    const Device& dev = *app.devices()[index[i]].device;
    if (!d.took || dev.kind() != FrameKind::depth_image) continue;
    const std::optional<PointFrame> f = dev.current();
    const FrameColumn* depth = f ? f->find("depth") : nullptr;
    if (depth == nullptr || depth->type != FieldType::f32) continue;
    frames[i].depth_m = {static_cast<const float*>(depth->data), f->count};
    frames[i].width = f->width;
    frames[i].height = f->height;
  }
}

EventsWriter::EventsWriter(const std::filesystem::path& file) : file_(file) {
  const std::filesystem::path parent = file.parent_path();
  std::error_code ec;
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  out_ = std::fopen(file.c_str(), "w");
  if (out_ == nullptr) throw io::FileError(file, "cannot create the events file");
}

EventsWriter::~EventsWriter() {
  if (out_ != nullptr) std::fclose(out_);
}

void EventsWriter::write(const CycleReport& report, const Pipeline& pipeline) {
  const std::string line = report.json(pipeline);
  if (std::fprintf(out_, "%s\n", line.c_str()) < 0)
    throw io::FileError(file_, "cannot write the events file");
}

void EventsWriter::write_line(std::string_view line) {
  if (std::fwrite(line.data(), 1, line.size(), out_) != line.size() || std::fputc('\n', out_) == EOF ||
      std::fflush(out_) != 0)
    throw io::FileError(file_, "cannot write the events file");
}

}  // namespace sc::app
