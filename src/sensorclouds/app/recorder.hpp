// --record DIR: every frame a cycle took (after take(): the frames the model actually used),
// written with io::FrameLogWriter, plus what replay needs to rebuild the same model:
//
//   DIR/app.yaml      the application file as loaded
//   DIR/devices.yaml  each device's kind, fields, intrinsics, laser geometry and pose
//   DIR/index.csv     the frame log (FrameLogWriter), DIR/<device>/<sequence>.pcd
//   DIR/poses.csv     "device,sequence,stamp_s" and the top three rows of T_world_sensor for
//                     every frame of a moving device (a robot link, per-file viewpoints)
//   DIR/cycles.csv    "cycle,stamp_s,wall_s,frames": per cycle the frames it took, as
//                     "device:sequence" separated by spaces (empty when it took none)
//
// Frames are copied on the caller's thread (they are only valid until the next cycle) and
// written by a writer thread; when it falls 8 cycles behind, record() waits.
#pragma once

#include <condition_variable>
#include <deque>
#include <exception>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <thread>

#include "sensorclouds/app/cycle_report.hpp"
#include "sensorclouds/io/frame_log.hpp"

namespace sc::app {

class Recorder {
 public:
  /// Creates the folder's files; throws io::FileError (e.g. a folder that already holds a log).
  Recorder(const std::filesystem::path& dir, const Application& app);
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  /// The frames `report`'s cycle took (call right after the cycle).
  void record(const Application& app, const CycleReport& report, double wall_s);
  /// Writes what is queued and closes the files; rethrows a writer error.
  void close();

 private:
  struct Cycle {
    std::uint64_t cycle = 0;
    double stamp_s = 0.0, wall_s = 0.0;
    std::vector<io::LoggedFrame> frames;
    std::vector<std::optional<Eigen::Isometry3d>> poses;  // per frame, where its device moves
  };
  void write_loop();

  std::filesystem::path dir_;
  io::FrameLogWriter log_;
  std::ofstream poses_, cycles_;
  std::mutex mutex_;
  std::condition_variable changed_;
  std::deque<Cycle> queue_;
  bool closing_ = false, closed_ = false;
  std::exception_ptr error_;
  std::thread writer_;
};

/// One line of cycles.csv.
struct RecordedCycle {
  std::uint64_t cycle = 0;
  double stamp_s = 0.0, wall_s = 0.0;
  std::vector<std::pair<std::string, std::uint64_t>> frames;  // device, sequence
};
/// Reads DIR/cycles.csv; throws io::FileError naming the line.
std::vector<RecordedCycle> read_cycles(const std::filesystem::path& dir);

}  // namespace sc::app
