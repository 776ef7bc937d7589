// Progress of a long benchmark on stderr: one updating line with an ETA on a terminal, plain
// lines otherwise. Work is planned in estimated seconds, and the ETA scales the estimate of what
// is left by how the estimates compared with the time spent so far.
#pragma once

#include <chrono>
#include <cstdio>
#include <string>

namespace sc::cli {

class Progress {
 public:
  /// `planned_s`: the estimated seconds of all the work; `out` null: silent.
  Progress(double planned_s, std::FILE* out);
  ~Progress();
  Progress(const Progress&) = delete;
  Progress& operator=(const Progress&) = delete;

  /// A new task begins (printed as a plain line when not on a terminal).
  void task(const std::string& label);
  /// `estimated_s` of the planned work is done. Prints at most a few times a second; never call
  /// it inside a timed region.
  void advance(double estimated_s);
  /// Ends the updating line.
  void finish();

  /// Seconds left: the planned seconds left times the spent / estimated ratio so far.
  static double eta_s(double planned_s, double done_estimated_s, double elapsed_s);

 private:
  void print(bool force);

  using Clock = std::chrono::steady_clock;
  double planned_s_;
  double done_s_ = 0.0;
  std::FILE* out_;
  bool tty_ = false;
  bool open_line_ = false;
  std::string task_;
  Clock::time_point start_, last_print_;
};

}  // namespace sc::cli
