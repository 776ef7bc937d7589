// Per-stage durations of the last cycles, in a ring allocated up front, summarised on demand.
#pragma once

#include <chrono>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace sc {

struct DurationSummary {
  std::size_t samples = 0;
  double p50_us = 0.0, p99_us = 0.0, max_us = 0.0;
};

class DurationRing {
 public:
  explicit DurationRing(std::size_t capacity = 4096) : ns_(capacity, 0) {}
  void add(std::int64_t ns) {
    ns_[next_] = ns;
    next_ = (next_ + 1) % ns_.size();
    if (count_ < ns_.size()) ++count_;
  }
  std::int64_t last_ns() const {
    return count_ == 0 ? 0 : ns_[(next_ + ns_.size() - 1) % ns_.size()];
  }
  /// Allocates: call outside the real-time cycle.
  DurationSummary summary() const;
  void clear() { count_ = next_ = 0; }

 private:
  std::vector<std::int64_t> ns_;
  std::size_t next_ = 0;
  std::size_t count_ = 0;
};

using Clock = std::chrono::steady_clock;
inline std::int64_t elapsed_ns(Clock::time_point since) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - since).count();
}

}  // namespace sc
