#include "sensorclouds/cli/bench_progress.hpp"

#include <fmt/core.h>
#include <unistd.h>

#include <algorithm>

namespace sc::cli {
namespace {

std::string clock_text(double s) {
  const auto t = static_cast<long>(std::max(0.0, s) + 0.5);
  return t >= 3600 ? fmt::format("{}:{:02}:{:02}", t / 3600, t / 60 % 60, t % 60)
                   : fmt::format("{}:{:02}", t / 60, t % 60);
}

}  // namespace

Progress::Progress(double planned_s, std::FILE* out)
    : planned_s_(std::max(planned_s, 1e-9)),
      out_(out),
      tty_(out != nullptr && isatty(fileno(out)) != 0),
      start_(Clock::now()),
      last_print_(start_) {}

Progress::~Progress() {
  finish();
}

double Progress::eta_s(double planned_s, double done_estimated_s, double elapsed_s) {
  const double left = std::max(0.0, planned_s - done_estimated_s);
  // Until a few percent are done, the ratio says little: trust the plan.
  if (done_estimated_s < 0.03 * planned_s) return left;
  return left * elapsed_s / done_estimated_s;
}

void Progress::task(const std::string& label) {
  task_ = label;
  if (out_ == nullptr) return;
  if (tty_) {
    print(true);
  } else {
    const double elapsed = std::chrono::duration<double>(Clock::now() - start_).count();
    fmt::print(out_, "bench: {:3.0f} % | {} | elapsed {} | ETA {}\n",
               100.0 * std::min(1.0, done_s_ / planned_s_), task_, clock_text(elapsed),
               clock_text(eta_s(planned_s_, done_s_, elapsed)));
    std::fflush(out_);
  }
}

void Progress::advance(double estimated_s) {
  done_s_ += estimated_s;
  if (tty_) print(false);
}

void Progress::print(bool force) {
  const auto now = Clock::now();
  if (!force && now - last_print_ < std::chrono::milliseconds(250)) return;
  last_print_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  fmt::print(out_, "\rbench: {:3.0f} % | {} | elapsed {} | ETA {}\x1b[K",
             100.0 * std::min(1.0, done_s_ / planned_s_), task_, clock_text(elapsed),
             clock_text(eta_s(planned_s_, done_s_, elapsed)));
  std::fflush(out_);
  open_line_ = true;
}

void Progress::finish() {
  if (out_ != nullptr && tty_ && open_line_) {
    fmt::print(out_, "\r\x1b[K");
    std::fflush(out_);
  }
  open_line_ = false;
}

}  // namespace sc::cli
