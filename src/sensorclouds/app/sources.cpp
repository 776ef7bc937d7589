#include "sensorclouds/app/sources.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "sensorclouds/io/depth_images.hpp"
#include "sensorclouds/io/pcd.hpp"
#include "sensorclouds/io/ply.hpp"

namespace sc::app {
namespace {

// Logged columns carry the frame's field types one to one.
static_assert(static_cast<int>(io::ColumnType::f32) == static_cast<int>(FieldType::f32) &&
              static_cast<int>(io::ColumnType::u32) == static_cast<int>(FieldType::u32) &&
              static_cast<int>(io::ColumnType::vec3f) == static_cast<int>(FieldType::vec3f));

std::uint64_t first_due_at_or_after(double t, double rate_hz) {
  if (t <= 0.0) return 0;
  return static_cast<std::uint64_t>(std::ceil(t * rate_hz - 1e-9));
}

std::optional<FieldType> pcd_field_type(const io::PcdField& f) {
  using io::PcdType;
  if (f.count == 3 && f.type == PcdType::kFloat && f.size == 4) return FieldType::vec3f;
  if (f.count != 1) return std::nullopt;
  if (f.type == PcdType::kFloat) {
    if (f.size == 4) return FieldType::f32;
    if (f.size == 8) return FieldType::f64;
  }
  if (f.type == PcdType::kSigned && f.size == 4) return FieldType::i32;
  if (f.type == PcdType::kUnsigned) {
    if (f.size == 1) return FieldType::u8;
    if (f.size == 2) return FieldType::u16;
    if (f.size == 4) return FieldType::u32;
  }
  return std::nullopt;
}

std::optional<FieldType> ply_field_type(io::PlyType t) {
  switch (t) {
    case io::PlyType::kFloat32:
      return FieldType::f32;
    case io::PlyType::kFloat64:
      return FieldType::f64;
    case io::PlyType::kInt32:
      return FieldType::i32;
    case io::PlyType::kUint8:
      return FieldType::u8;
    case io::PlyType::kUint16:
      return FieldType::u16;
    case io::PlyType::kUint32:
      return FieldType::u32;
    default:
      return std::nullopt;
  }
}

std::string fields_text(const std::vector<FieldDecl>& fields) {
  std::string s;
  for (const FieldDecl& f : fields) {
    if (!s.empty()) s.append(", ");
    s.append(fmt::format("{} {}", f.name, name_of(f.type)));
  }
  return s;
}

}  // namespace

std::uint64_t frames_due(double t, double rate_hz) {
  if (t < 0.0) return 0;
  return static_cast<std::uint64_t>(std::floor(t * rate_hz + 1e-9)) + 1;
}

void Source::publish_due(Device& device, double t) {
  for (std::optional<double> n = next_time(); n && *n <= t; n = next_time()) publish_next(device);
}

namespace {

// Stamps frame `next` of a source at `rate_hz` (time next / rate), publishes it, advances.
void publish_frame(Device& device, OwnedFrame& f, std::uint32_t width, std::uint32_t height,
                   std::uint64_t& next, double rate_hz) {
  f.width = width;
  f.height = height;
  f.stamp_s = static_cast<double>(next) / rate_hz;
  f.sequence = next;
  device.publish();
  ++next;
}

}  // namespace

// --- SimSource ---------------------------------------------------------------------------------

SimSource::SimSource(CellDevices& cell, Device& device)
    : cell_(cell), rate_hz_(cell.rate_hz(device)) {}

std::string SimSource::describe() const {
  return fmt::format("simulated cell, {:g} Hz", rate_hz_);
}

std::optional<double> SimSource::next_time() const {
  return static_cast<double>(next_) / rate_hz_;
}

void SimSource::publish_next(Device& device) {
  cell_.publish(device, static_cast<double>(next_) / rate_hz_);
  ++next_;
}

void SimSource::prepare_next(Device& device) {
  publish_prepared_ = cell_.render(device, static_cast<double>(next_) / rate_hz_);
  prepared_ = true;
}

void SimSource::publish_prepared(Device& device) {
  if (!prepared_) return publish_next(device);
  if (publish_prepared_) device.publish();
  prepared_ = false;
  ++next_;
}

void SimSource::publish_due(Device& device, double t) {
  // As CellDevices::publish_due: every due frame is rendered (the noise generator advances as
  // it would in real time), the newest is the one a cycle takes.
  const std::uint64_t due = frames_due(t, rate_hz_);
  while (next_ < due) publish_next(device);
}

void SimSource::skip_to(double t) {
  // A frame rendered ahead belongs to next_: skipping renders a new one.
  const std::uint64_t next = std::max(next_, first_due_at_or_after(t, rate_hz_));
  if (next != next_) prepared_ = false;
  next_ = next;
}

// --- CloudFilesSource -------------------------------------------------------------------------

CloudFilesSource::CloudFilesSource(Format format, std::vector<std::filesystem::path> files,
                                   double rate_hz, bool loop)
    : format_(format), files_(std::move(files)), rate_hz_(rate_hz), loop_(loop) {
  if (files_.empty()) throw std::invalid_argument("a cloud sequence needs at least one file");
  for (std::size_t i = 0; i < files_.size(); ++i) {
    const std::filesystem::path& path = files_[i];
    std::vector<FieldDecl> fields;
    Cloud cloud;
    if (format_ == Format::pcd) {
      const io::PcdCloud pcd = io::read_pcd(path);
      cloud.width = static_cast<std::uint32_t>(pcd.width());
      cloud.height = static_cast<std::uint32_t>(pcd.height());
      for (const io::PcdField& f : pcd.fields()) {
        const auto t = pcd_field_type(f);
        if (!t || f.name == "_") continue;
        fields.push_back({f.name, *t});
        cloud.columns.push_back(f.data);
      }
    } else {
      const io::PlyCloud ply = io::read_ply(path);
      cloud.width = static_cast<std::uint32_t>(ply.size());
      cloud.height = 1;
      for (const io::PlyColumn& c : ply.columns()) {
        const auto t = ply_field_type(c.type);
        if (!t) continue;
        fields.push_back({c.name, *t});
        cloud.columns.push_back(c.data);
      }
    }
    if (i == 0) {
      geometry_.fields = fields;
    } else {
      bool same = fields.size() == geometry_.fields.size();
      for (std::size_t k = 0; same && k < fields.size(); ++k)
        same = fields[k].name == geometry_.fields[k].name &&
               fields[k].type == geometry_.fields[k].type;
      if (!same) {
        throw io::FileError(
            path, fmt::format("fields ({}) differ from those of {} ({})", fields_text(fields),
                              files_.front().string(), fields_text(geometry_.fields)));
      }
    }
    clouds_.push_back(std::move(cloud));
  }
  geometry_.kind = FrameKind::points;
}

std::string CloudFilesSource::describe() const {
  return fmt::format("{} {} file(s) from {}, {:g} Hz{}", format_ == Format::pcd ? "PCD" : "PLY",
                     files_.size(), files_.front().string(), rate_hz_, loop_ ? ", looping" : "");
}

std::optional<double> CloudFilesSource::next_time() const {
  if (!loop_ && next_ >= clouds_.size()) return std::nullopt;
  return static_cast<double>(next_) / rate_hz_;
}

void CloudFilesSource::publish_next(Device& device) {
  const Cloud& c = clouds_[next_ % clouds_.size()];
  OwnedFrame& f = device.frame_to_fill();
  const std::size_t count = std::size_t{c.width} * c.height;
  f.reshape(geometry_.fields, count);
  for (std::size_t k = 0; k < geometry_.fields.size(); ++k)
    std::memcpy(f.data(geometry_.fields[k].name), c.columns[k].data(), c.columns[k].size());
  publish_frame(device, f, c.width, c.height, next_, rate_hz_);
}

void CloudFilesSource::skip_to(double t) {
  next_ = std::max(next_, first_due_at_or_after(t, rate_hz_));
}

// --- DepthSequenceSource ----------------------------------------------------------------------

DepthSequenceSource::DepthSequenceSource(const std::filesystem::path& dir, double rate_hz,
                                         bool loop, std::optional<PinholeIntrinsics> intrinsics)
    : dir_(dir), rate_hz_(rate_hz), loop_(loop) {
  const std::vector<io::SequenceFrame> frames = io::list_sequence_frames(dir);
  if (frames.empty()) throw io::FileError(dir, "no depth images in this folder");
  bool all_rgb = true;
  for (const io::SequenceFrame& f : frames) {
    depth_.push_back(f.depth);
    rgb_.push_back(f.rgb);
    all_rgb = all_rgb && !f.rgb.empty();
  }
  if (!all_rgb) rgb_.clear();
  // The first image fixes the size; the intrinsics come from its XML unless given.
  const io::DepthImage16 first = io::read_depth_image(depth_.front());
  if (intrinsics) {
    if (intrinsics->width != first.width || intrinsics->height != first.height) {
      throw io::FileError(
          depth_.front(),
          fmt::format("the image is {} x {} but the intrinsics say {} x {}", first.width,
                      first.height, intrinsics->width, intrinsics->height));
    }
    geometry_.intrinsics = intrinsics;
  } else {
    if (frames.front().intrinsics.empty())
      throw io::FileError(dir, "no intrinsics XML file beside the first depth image");
    const io::PinholeIntrinsics k = io::read_intrinsics_xml(frames.front().intrinsics);
    if ((k.width != 0 && k.width != first.width) || (k.height != 0 && k.height != first.height)) {
      throw io::FileError(frames.front().intrinsics,
                          fmt::format("states {} x {} but the depth image is {} x {}", k.width,
                                      k.height, first.width, first.height));
    }
    depth_scale_m_ = k.depth_scale_m;
    geometry_.intrinsics = PinholeIntrinsics{first.width, first.height, k.fx, k.fy, k.cx, k.cy};
  }
  geometry_.kind = FrameKind::depth_image;
  geometry_.fields = {{"depth", FieldType::f32}};
  if (!rgb_.empty()) geometry_.fields.push_back({"rgb", FieldType::vec3f});
}

std::string DepthSequenceSource::describe() const {
  return fmt::format("depth images, {} frame(s) from {}, {:g} Hz{}", depth_.size(), dir_.string(),
                     rate_hz_, loop_ ? ", looping" : "");
}

std::optional<double> DepthSequenceSource::next_time() const {
  if (!loop_ && next_ >= depth_.size()) return std::nullopt;
  return static_cast<double>(next_) / rate_hz_;
}

void DepthSequenceSource::publish_next(Device& device) {
  const std::size_t i = next_ % depth_.size();
  const io::DepthImage16 depth = io::read_depth_image(depth_[i]);
  const PinholeIntrinsics& k = *geometry_.intrinsics;
  if (depth.width != k.width || depth.height != k.height) {
    throw io::FileError(depth_[i], fmt::format("the image is {} x {}, the sequence's {} x {}",
                                               depth.width, depth.height, k.width, k.height));
  }
  OwnedFrame& f = device.frame_to_fill();
  const std::size_t n = depth.depth.size();
  f.reshape(geometry_.fields, n);
  float* z = f.column<float>("depth");
  for (std::size_t p = 0; p < n; ++p) {
    const std::uint16_t d = depth.depth[p];
    z[p] = d == 0 ? std::numeric_limits<float>::quiet_NaN()
                  : static_cast<float>(static_cast<double>(d) * depth_scale_m_);
  }
  if (!rgb_.empty()) {
    const io::RgbImage8 rgb = io::read_rgb_image(rgb_[i]);
    if (rgb.width != depth.width || rgb.height != depth.height)
      throw io::FileError(rgb_[i], "the colour image's size differs from the depth image's");
    Vec3f* c = f.column<Vec3f>("rgb");
    for (std::size_t p = 0; p < n; ++p) {
      c[p] = {static_cast<float>(rgb.rgb[3 * p]) / 255.0f,
              static_cast<float>(rgb.rgb[3 * p + 1]) / 255.0f,
              static_cast<float>(rgb.rgb[3 * p + 2]) / 255.0f};
    }
  }
  publish_frame(device, f, depth.width, depth.height, next_, rate_hz_);
}

void DepthSequenceSource::skip_to(double t) {
  next_ = std::max(next_, first_due_at_or_after(t, rate_hz_));
}

// --- ReplaySource -------------------------------------------------------------------------------

ReplaySource::ReplaySource(std::shared_ptr<const io::FrameLogReader> log, std::string device,
                           SourceGeometry geometry)
    : log_(std::move(log)), device_(std::move(device)), geometry_(std::move(geometry)) {
  bool any = false;
  for (std::size_t i = 0; i < log_->size(); ++i) {
    const io::FrameLogEntry& e = log_->entry(i);
    t0_ = any ? std::min(t0_, e.stamp_s) : e.stamp_s;
    any = true;
    if (e.device != device_) continue;
    by_sequence_[e.sequence] = entries_.size();
    entries_.push_back(i);
  }
}

std::string ReplaySource::describe() const {
  return fmt::format("replay of {} frame(s) from {}", entries_.size(), log_->dir().string());
}

std::optional<double> ReplaySource::next_time() const {
  if (next_ >= entries_.size()) return std::nullopt;
  return log_->entry(entries_[next_]).stamp_s - t0_;
}

void ReplaySource::publish_next(Device& device) {
  publish_entry(device, entries_[next_]);
  ++next_;
}

void ReplaySource::skip_to(double t) {
  while (next_ < entries_.size() && log_->entry(entries_[next_]).stamp_s - t0_ < t) ++next_;
}

void ReplaySource::publish_sequence(Device& device, std::uint64_t sequence) {
  const auto it = by_sequence_.find(sequence);
  if (it == by_sequence_.end()) {
    throw io::FileError(log_->dir(),
                        fmt::format("the log holds no frame {} of device '{}'", sequence, device_));
  }
  publish_entry(device, entries_[it->second]);
  next_ = it->second + 1;
}

void ReplaySource::publish_entry(Device& device, std::size_t log_index) {
  publish_logged(log_->read(log_index), device);
}

void publish_logged(const io::LoggedFrame& frame, Device& device) {
  OwnedFrame& f = device.frame_to_fill();
  std::vector<FieldDecl> fields;
  for (const io::LoggedColumn& c : frame.columns)
    fields.push_back({c.name, static_cast<FieldType>(c.type)});
  const std::size_t count = std::size_t{frame.width} * frame.height;
  f.reshape(fields, count);
  for (const io::LoggedColumn& c : frame.columns) {
    if (c.data.size() != count * size_of(static_cast<FieldType>(c.type)))
      throw std::invalid_argument("a logged column does not match its frame's size");
    std::memcpy(f.data(c.name), c.data.data(), c.data.size());
  }
  f.width = frame.width;
  f.height = frame.height;
  f.stamp_s = frame.stamp_s;
  f.sequence = frame.sequence;
  device.publish();
}

}  // namespace sc::app
