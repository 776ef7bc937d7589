// What one cycle did, for the status line and the events file: per device whether a new frame
// was taken and how many of its points were dropped, what the processors found (voxels each
// mask flags, e.g. "human"), the active voxels and the stage times.
#pragma once

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "sensorclouds/app/application.hpp"

namespace sc::app {

struct DeviceCycle {
  std::string name;
  bool took = false;           // the cycle took a new frame of this device
  std::uint64_t sequence = 0;  // of the frame taken
  double stamp_s = 0.0;
  std::uint64_t points = 0;   // points (pixels, beams) of that frame
  std::uint64_t dropped = 0;  // not inserted, over the device's inserters
  std::uint64_t sampled = 0;  // voxels its voxel-driven inserters gave a value
  std::uint64_t frames_total = 0;
};

class CycleReport {
 public:
  explicit CycleReport(const Application& app);

  /// Reads the pipeline after a cycle run at sim time stamp_s.
  void update(const Application& app, double stamp_s);

  std::uint64_t cycle() const { return cycle_; }
  double stamp_s() const { return stamp_s_; }
  const std::vector<DeviceCycle>& devices() const { return devices_; }
  /// Per processor mask (u8 processor outputs): voxels set this cycle; per export: its size.
  const std::vector<std::pair<std::string, std::uint64_t>>& found() const { return found_; }
  /// "human 12 voxels, export0 340 exported".
  std::string found_text() const;
  /// One JSON object, no newline: cycle, stamp_s, us {reset, insert, aggregate, process,
  /// cycle}, devices {name: {frame, sequence, points, dropped, sampled}}, active_voxels,
  /// found {name: count}.
  std::string json(const Pipeline& pipeline) const;

 private:
  struct Mask {
    std::string name;
    std::size_t column;
  };
  std::uint64_t cycle_ = 0;
  double stamp_s_ = 0.0;
  std::vector<DeviceCycle> devices_;
  std::vector<std::uint64_t> taken_;  // per device: Device::frames_taken() at the last update
  std::vector<Mask> masks_;
  std::vector<std::pair<std::string, std::uint64_t>> found_;
};

/// What each of the safety monitor's sensors handed over this cycle, into app.monitor_frames()
/// (allocates nothing).
void fill_monitor_frames(Application& app, const CycleReport& report);

/// One JSON line per cycle into a file.
class EventsWriter {
 public:
  /// Throws io::FileError when the file cannot be created.
  explicit EventsWriter(const std::filesystem::path& file);
  ~EventsWriter();
  EventsWriter(const EventsWriter&) = delete;
  EventsWriter& operator=(const EventsWriter&) = delete;
  void write(const CycleReport& report, const Pipeline& pipeline);
  /// Any one line (newline added), flushed: e.g. the safety monitor's state changes.
  void write_line(std::string_view line);

 private:
  std::filesystem::path file_;
  std::FILE* out_ = nullptr;
};

}  // namespace sc::app
