// Frame logs for record and replay: a folder holding the frames of several devices.
//
// Layout: one binary PCD file per frame, `<device>/<sequence>.pcd` with the sequence number
// zero-padded to 20 digits (so names sort like numbers for every u64), each column one PCD
// field (vec3f: F4 with COUNT 3), WIDTH x HEIGHT the frame's; plus `index.csv` with the header
// line `device,sequence,stamp_s,file` and one line per frame in the order the frames were
// written, stamps printed with 17 significant digits so that they read back exactly. Reading a
// frame back reproduces every byte of every column.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include "sensorclouds/io/pcd.hpp"  // FileError

namespace sc::io {

enum class ColumnType : std::uint8_t { f32, f64, i32, u8, u16, u32, vec3f };

// Bytes of one value (vec3f: 12).
std::size_t column_type_size(ColumnType type) noexcept;

struct LoggedColumn {
  std::string name;
  ColumnType type = ColumnType::f32;
  std::vector<std::byte> data;  // width * height values in host byte order

  friend bool operator==(const LoggedColumn&, const LoggedColumn&) = default;
};

struct LoggedFrame {
  std::string device;  // letters, digits, '_', '-', '.'; not "." or ".."
  std::uint64_t sequence = 0;
  double stamp_s = 0;  // finite
  std::uint32_t width = 0;
  std::uint32_t height = 1;  // 1 for unorganized frames
  std::vector<LoggedColumn> columns;

  friend bool operator==(const LoggedFrame&, const LoggedFrame&) = default;
};

// One index line.
struct FrameLogEntry {
  std::string device;
  std::uint64_t sequence = 0;
  double stamp_s = 0;
  std::filesystem::path file;  // relative to the log folder

  friend bool operator==(const FrameLogEntry&, const FrameLogEntry&) = default;
};

// Records frames into a new log folder. Each write() writes the frame file, then appends and
// flushes its index line, so the index never names a frame that is not complete on disk.
class FrameLogWriter {
 public:
  // Creates `dir` if needed; throws FileError if it already holds an index.csv or cannot be
  // created.
  explicit FrameLogWriter(std::filesystem::path dir);
  ~FrameLogWriter();
  FrameLogWriter(const FrameLogWriter&) = delete;
  FrameLogWriter& operator=(const FrameLogWriter&) = delete;

  // Throws std::invalid_argument for an invalid frame (device name, non-finite stamp, no columns,
  // invalid or duplicate column names, data of the wrong size, a (device, sequence) pair already
  // written) and FileError for file problems or a write after close().
  void write(const LoggedFrame& frame);
  // Flushes and closes the index; throws FileError if that fails. Later calls do nothing.
  void close();

  const std::filesystem::path& dir() const noexcept { return dir_; }
  std::size_t size() const noexcept { return written_.size(); }

 private:
  std::filesystem::path dir_;
  std::ofstream index_;
  bool closed_ = false;
  std::set<std::pair<std::string, std::uint64_t>> written_;
};

// Replays a log folder. The constructor reads and checks the whole index; read(i) reads one
// frame file.
class FrameLogReader {
 public:
  // Throws FileError for a missing index or a bad index line ("<dir>/index.csv:<line>: ...").
  explicit FrameLogReader(std::filesystem::path dir);

  std::size_t size() const noexcept { return entries_.size(); }
  // Throws std::out_of_range for i >= size().
  const FrameLogEntry& entry(std::size_t i) const;
  // Throws FileError if the frame file is missing, unreadable or does not hold a frame log
  // frame (fields of other types or counts).
  LoggedFrame read(std::size_t i) const;

  const std::filesystem::path& dir() const noexcept { return dir_; }

 private:
  std::filesystem::path dir_;
  std::vector<FrameLogEntry> entries_;
};

// The file of a frame, relative to the log folder: "<device>/<20-digit sequence>.pcd".
std::filesystem::path frame_log_file(const std::string& device, std::uint64_t sequence);

}  // namespace sc::io
