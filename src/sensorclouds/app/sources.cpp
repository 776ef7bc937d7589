#include "sensorclouds/app/sources.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <span>
#include <stdexcept>

#include "sensorclouds/io/depth_images.hpp"
#include "sensorclouds/io/pcd.hpp"
#include "sensorclouds/io/ply.hpp"
#include "sensorclouds/io/world_file.hpp"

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

// Stamps frame `next` of a source, publishes it, advances.
void publish_frame(Device& device, OwnedFrame& f, std::uint32_t width, std::uint32_t height,
                   std::uint64_t& next, double stamp_s) {
  f.width = width;
  f.height = height;
  f.stamp_s = stamp_s;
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
  if (!(rate_hz_ > 0.0)) throw std::invalid_argument("a cloud sequence needs a positive rate");
  read_all();
}

CloudFilesSource::CloudFilesSource(Format format, std::vector<std::filesystem::path> files,
                                   std::vector<double> stamps_s)
    : format_(format), files_(std::move(files)), stamps_s_(std::move(stamps_s)) {
  if (stamps_s_.size() != files_.size())
    throw std::invalid_argument("a stamped cloud sequence needs one stamp per file");
  for (std::size_t i = 0; i < stamps_s_.size(); ++i) {
    if (!std::isfinite(stamps_s_[i]) || (i > 0 && !(stamps_s_[i] > stamps_s_[i - 1])))
      throw std::invalid_argument("a cloud sequence's stamps must be finite and increase strictly");
  }
  read_all();
}

void CloudFilesSource::read_all() {
  if (files_.empty()) throw std::invalid_argument("a cloud sequence needs at least one file");
  std::size_t kept = 0;
  for (std::size_t i = 0; i < files_.size(); ++i) {
    Cloud cloud = read_cloud(i);
    std::size_t bytes = 0;
    for (const auto& c : cloud.columns) bytes += c.size();
    if (kept + bytes > kKeptBytes && i > 0) {
      cloud.columns.clear();  // read again when published
    } else {
      kept += bytes;
    }
    clouds_.push_back(std::move(cloud));
  }
  geometry_.kind = FrameKind::points;
}

CloudFilesSource::Cloud CloudFilesSource::read_cloud(std::size_t i) {
  const std::filesystem::path& path = files_[i];
  std::vector<FieldDecl> fields;
  Cloud cloud;
  if (format_ == Format::pcd) {
    const io::PcdFile file = io::read_pcd_file(path);
    const io::PcdCloud& pcd = file.cloud;
    cloud.width = static_cast<std::uint32_t>(pcd.width());
    cloud.height = static_cast<std::uint32_t>(pcd.height());
    for (const io::PcdField& f : pcd.fields()) {
      const auto t = pcd_field_type(f);
      if (!t || f.name == "_") continue;
      fields.push_back({f.name, *t});
      cloud.columns.push_back(f.data);
    }
    if (file.viewpoint_stated) {
      const io::PcdCloud::Viewpoint& v = pcd.viewpoint();
      const Eigen::Quaterniond q(v[3], v[4], v[5], v[6]);
      if (!(q.norm() > 1e-9))
        throw io::FileError(path, "the VIEWPOINT's orientation quaternion is zero");
      Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
      T.linear() = q.normalized().toRotationMatrix();
      T.translation() = Eigen::Vector3d(v[0], v[1], v[2]);
      cloud.viewpoint = T;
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
  if (clouds_.empty()) {  // the first file sets the fields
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
  return cloud;
}

namespace {

// 1 / the median interval of increasing stamps (none for fewer than two).
std::optional<double> median_rate_hz(std::span<const double> stamps_s) {
  if (stamps_s.size() < 2) return std::nullopt;
  std::vector<double> dt;
  for (std::size_t i = 1; i < stamps_s.size(); ++i) dt.push_back(stamps_s[i] - stamps_s[i - 1]);
  const auto mid = dt.begin() + static_cast<std::ptrdiff_t>(dt.size() / 2);
  std::nth_element(dt.begin(), mid, dt.end());
  if (!(*mid > 0.0)) return std::nullopt;
  return 1.0 / *mid;
}

}  // namespace

std::string CloudFilesSource::describe() const {
  const char* format = format_ == Format::pcd ? "PCD" : "PLY";
  if (!stamps_s_.empty()) {
    const std::optional<double> rate = rate_hz();
    return fmt::format("{} {} file(s) from {}, stamped {:.3f} to {:.3f} s{}", format,
                       files_.size(), files_.front().string(), stamps_s_.front(),
                       stamps_s_.back(),
                       rate ? fmt::format(" (median {:.3g} Hz)", *rate) : std::string());
  }
  return fmt::format("{} {} file(s) from {}, {:g} Hz{}", format, files_.size(),
                     files_.front().string(), rate_hz_, loop_ ? ", looping" : "");
}

std::optional<double> CloudFilesSource::rate_hz() const {
  if (stamps_s_.empty()) return rate_hz_;
  return median_rate_hz(stamps_s_);
}

double CloudFilesSource::time_of(std::uint64_t frame) const {
  return stamps_s_.empty() ? static_cast<double>(frame) / rate_hz_ : stamps_s_[frame];
}

std::optional<double> CloudFilesSource::next_time() const {
  if (!loop_ && next_ >= clouds_.size()) return std::nullopt;
  return time_of(next_);
}

void CloudFilesSource::publish_next(Device& device) {
  const std::size_t i = file_of(next_);
  const Cloud* c = &clouds_[i];
  Cloud reread;
  if (c->columns.empty() && !geometry_.fields.empty()) {
    reread = read_cloud(i);
    c = &reread;
  }
  OwnedFrame& f = device.frame_to_fill();
  const std::size_t count = std::size_t{c->width} * c->height;
  f.reshape(geometry_.fields, count);
  for (std::size_t k = 0; k < geometry_.fields.size(); ++k)
    std::memcpy(f.data(geometry_.fields[k].name), c->columns[k].data(), c->columns[k].size());
  publish_frame(device, f, c->width, c->height, next_, time_of(next_));
}

void CloudFilesSource::skip_to(double t) {
  if (stamps_s_.empty()) {
    next_ = std::max(next_, first_due_at_or_after(t, rate_hz_));
    return;
  }
  while (next_ < stamps_s_.size() && stamps_s_[next_] < t) ++next_;
}

std::vector<Eigen::Isometry3d> CloudFilesSource::viewpoints() const {
  std::vector<Eigen::Isometry3d> out;
  for (std::size_t i = 0; i < clouds_.size(); ++i) {
    if (!clouds_[i].viewpoint) {
      throw io::FileError(files_[i], format_ == Format::pcd
                                         ? "the header has no VIEWPOINT line"
                                         : "a PLY file has no VIEWPOINT (only PCD files do)");
    }
    out.push_back(*clouds_[i].viewpoint);
  }
  return out;
}

PoseSource CloudFilesSource::viewpoint_poses() const {
  struct Table {
    std::vector<Eigen::Isometry3d> poses;  // per file
    std::vector<double> stamps_s;          // per file; empty: frame j at j / rate
    double rate_hz = 0.0;
  };
  auto table = std::make_shared<const Table>(Table{viewpoints(), stamps_s_, rate_hz_});
  return [table](double stamp_s) -> Eigen::Isometry3d {
    const Table& t = *table;
    std::size_t file = 0;
    if (t.stamps_s.empty()) {
      const std::uint64_t frame = stamp_s < 0.0 ? 0 : frames_due(stamp_s, t.rate_hz) - 1;
      file = static_cast<std::size_t>(frame % t.poses.size());
    } else {
      const auto it = std::upper_bound(t.stamps_s.begin(), t.stamps_s.end(), stamp_s);
      file = it == t.stamps_s.begin() ? 0 : static_cast<std::size_t>(it - t.stamps_s.begin()) - 1;
    }
    return t.poses[file];
  };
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
  publish_frame(device, f, depth.width, depth.height, next_,
                static_cast<double>(next_) / rate_hz_);
}

void DepthSequenceSource::skip_to(double t) {
  next_ = std::max(next_, first_due_at_or_after(t, rate_hz_));
}

// --- RecordedPoses ---------------------------------------------------------------------------

Eigen::Isometry3d RecordedPoses::at(double stamp_s) const {
  const auto it = std::upper_bound(stamps_s.begin(), stamps_s.end(), stamp_s);
  const std::size_t i =
      it == stamps_s.begin() ? 0 : static_cast<std::size_t>(it - stamps_s.begin()) - 1;
  return poses[i];
}

std::map<std::string, RecordedPoses> read_recorded_poses(const std::filesystem::path& dir) {
  const std::filesystem::path path = dir / "poses.csv";
  std::map<std::string, RecordedPoses> out;
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return out;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw io::FileError(path, "cannot open the file");
  std::string line;
  std::size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (n == 1) {
      if (line != kPosesHeader)
        throw io::FileError(path, n, fmt::format("expected the header {}", kPosesHeader));
      continue;
    }
    if (line.empty()) continue;
    std::vector<std::string_view> parts;
    std::string_view rest(line);
    for (std::size_t comma; (comma = rest.find(',')) != std::string_view::npos;) {
      parts.push_back(rest.substr(0, comma));
      rest.remove_prefix(comma + 1);
    }
    parts.push_back(rest);
    if (parts.size() != 15) throw io::FileError(path, n, "expected 15 comma-separated values");
    double v[13];  // stamp, then the 12 matrix entries
    for (std::size_t i = 0; i < 13; ++i) {
      const std::string_view text = parts[i + 2];
      const auto [end, err] = std::from_chars(text.data(), text.data() + text.size(), v[i]);
      if (err != std::errc{} || end != text.data() + text.size() || !std::isfinite(v[i]))
        throw io::FileError(path, n,
                            fmt::format("value {} is not a finite number: '{}'", i + 3, text));
    }
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) T.matrix()(r, c) = v[1 + 4 * r + c];
    if (!io::is_rigid(T)) throw io::FileError(path, n, "the rotation is not orthonormal");
    RecordedPoses& p = out[std::string(parts[0])];
    if (!p.stamps_s.empty() && v[0] <= p.stamps_s.back()) {
      if (v[0] == p.stamps_s.back()) continue;  // a repeated frame: its pose is logged already
      throw io::FileError(path, n,
                          fmt::format("device '{}': stamp {} goes back in time", parts[0], v[0]));
    }
    p.stamps_s.push_back(v[0]);
    p.poses.push_back(T);
  }
  return out;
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
  std::vector<double> stamps;
  for (const std::size_t i : entries_) stamps.push_back(log_->entry(i).stamp_s);
  std::sort(stamps.begin(), stamps.end());
  rate_hz_ = median_rate_hz(stamps);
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
