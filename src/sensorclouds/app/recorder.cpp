#include "sensorclouds/app/recorder.hpp"

#include <fmt/core.h>

#include <charconv>
#include <cstring>
#include <sstream>

namespace sc::app {
namespace {

constexpr std::size_t kMaxQueued = 8;

void write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  out.close();
  if (!out) throw io::FileError(path, "cannot write the file");
}

io::LoggedFrame logged(const std::string& device, const PointFrame& f) {
  io::LoggedFrame out;
  out.device = device;
  out.sequence = f.sequence;
  out.stamp_s = f.stamp_s;
  const bool organized = std::size_t{f.width} * f.height == f.count && f.count > 0;
  out.width = organized ? f.width : static_cast<std::uint32_t>(f.count);
  out.height = organized ? f.height : 1;
  for (const FrameColumn& c : f.columns) {
    io::LoggedColumn col{std::string(c.name), static_cast<io::ColumnType>(c.type), {}};
    const auto* b = static_cast<const std::byte*>(c.data);
    col.data.assign(b, b + f.count * size_of(c.type));
    out.columns.push_back(std::move(col));
  }
  return out;
}

}  // namespace

Recorder::Recorder(const std::filesystem::path& dir, const Application& app)
    : dir_(dir), log_(dir) {
  write_file(dir / "app.yaml", app.text());
  write_file(dir / "devices.yaml", log_devices_yaml(app));
  poses_.open(dir / "poses.csv", std::ios::binary);
  poses_ << kPosesHeader << '\n';
  if (!poses_) throw io::FileError(dir / "poses.csv", "cannot create the file");
  cycles_.open(dir / "cycles.csv", std::ios::binary);
  cycles_ << "cycle,stamp_s,wall_s,frames\n";
  if (!cycles_) throw io::FileError(dir / "cycles.csv", "cannot create the file");
  writer_ = std::thread([this] { write_loop(); });
}

Recorder::~Recorder() {
  try {
    close();
  } catch (...) {
    // close() reports errors; a destructor cannot.
  }
}

void Recorder::record(const Application& app, const CycleReport& report, double wall_s) {
  Cycle c{report.cycle(), report.stamp_s(), wall_s, {}, {}};
  for (std::size_t i = 0; i < report.devices().size(); ++i) {
    if (!report.devices()[i].took) continue;
    const Device& dev = *app.devices()[i].device;
    c.frames.push_back(logged(dev.name(), *dev.current()));
    c.poses.push_back(dev.moving() ? std::optional(dev.pose_at(c.frames.back().stamp_s))
                                   : std::nullopt);
  }
  std::unique_lock lock(mutex_);
  changed_.wait(lock, [&] { return queue_.size() < kMaxQueued || error_; });
  if (error_) std::rethrow_exception(error_);
  queue_.push_back(std::move(c));
  changed_.notify_all();
}

void Recorder::write_loop() {
  for (;;) {
    Cycle c;
    {
      std::unique_lock lock(mutex_);
      changed_.wait(lock, [&] { return !queue_.empty() || closing_; });
      if (queue_.empty()) return;
      c = std::move(queue_.front());
    }
    try {
      std::string frames;
      for (std::size_t i = 0; i < c.frames.size(); ++i) {
        const io::LoggedFrame& f = c.frames[i];
        log_.write(f);
        if (c.poses[i]) {
          const Eigen::Matrix4d& T = c.poses[i]->matrix();
          std::string row = fmt::format("{},{},{:.17g}", f.device, f.sequence, f.stamp_s);
          for (int r = 0; r < 3; ++r)
            for (int col = 0; col < 4; ++col) row.append(fmt::format(",{:.17g}", T(r, col)));
          poses_ << row << '\n';
        }
        frames.append(frames.empty() ? "" : " ").append(fmt::format("{}:{}", f.device, f.sequence));
      }
      cycles_ << fmt::format("{},{:.17g},{:.17g},{}\n", c.cycle, c.stamp_s, c.wall_s, frames);
      poses_.flush();
      if (!poses_) throw io::FileError(dir_ / "poses.csv", "cannot write the file");
      cycles_.flush();
      if (!cycles_) throw io::FileError(dir_ / "cycles.csv", "cannot write the file");
    } catch (...) {
      std::lock_guard lock(mutex_);
      error_ = std::current_exception();
      queue_.clear();
      changed_.notify_all();
      return;
    }
    std::lock_guard lock(mutex_);
    queue_.pop_front();
    changed_.notify_all();
  }
}

void Recorder::close() {
  {
    std::lock_guard lock(mutex_);
    if (closed_) return;
    closing_ = true;
    closed_ = true;
    changed_.notify_all();
  }
  if (writer_.joinable()) writer_.join();
  if (error_) std::rethrow_exception(error_);
  log_.close();
  poses_.close();
  cycles_.close();
}

std::vector<RecordedCycle> read_cycles(const std::filesystem::path& dir) {
  const std::filesystem::path path = dir / "cycles.csv";
  std::ifstream in(path, std::ios::binary);
  if (!in) throw io::FileError(path, "cannot open the file (is this a recording folder?)");
  std::vector<RecordedCycle> out;
  std::string line;
  std::size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (n == 1) {
      if (line != "cycle,stamp_s,wall_s,frames")
        throw io::FileError(path, n, "expected the header cycle,stamp_s,wall_s,frames");
      continue;
    }
    if (line.empty()) continue;
    std::vector<std::string> parts;
    std::stringstream ss(line);
    for (std::string part; std::getline(ss, part, ',');) parts.push_back(part);
    if (line.back() == ',') parts.emplace_back();
    if (parts.size() != 4) throw io::FileError(path, n, "expected 4 comma-separated values");
    RecordedCycle c;
    try {
      std::size_t used = 0;
      c.cycle = std::stoull(parts[0], &used);
      if (used != parts[0].size()) throw std::invalid_argument("cycle");
      c.stamp_s = std::stod(parts[1]);
      c.wall_s = std::stod(parts[2]);
    } catch (const std::exception&) {
      throw io::FileError(path, n, "bad cycle number or time");
    }
    std::stringstream fs(parts[3]);
    for (std::string item; fs >> item;) {
      const std::size_t colon = item.rfind(':');
      std::uint64_t seq = 0;
      const char* end = item.data() + item.size();
      if (colon == std::string::npos || colon == 0 ||
          std::from_chars(item.data() + colon + 1, end, seq).ptr != end || colon + 1 == item.size())
        throw io::FileError(path, n,
                            fmt::format("bad frame '{}' (expected device:sequence)", item));
      c.frames.emplace_back(item.substr(0, colon), seq);
    }
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace sc::app
