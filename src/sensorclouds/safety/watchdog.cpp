#include "sensorclouds/safety/watchdog.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <iterator>
#include <stdexcept>
#include <utility>

namespace sc::safety {

// Stamps are sums of periods: a frame exactly two periods old must not fail on rounding.
constexpr double kStampSlackS = 1e-9;

// Formats into `out`, reusing its buffer.
template <class... Args>
void describe(std::string& out, fmt::format_string<Args...> format, Args&&... args) {
  out.clear();
  fmt::format_to(std::back_inserter(out), format, std::forward<Args>(args)...);
}

Watchdog::Watchdog(std::vector<WatchedSensor> sensors, double joint_period_s,
                   std::size_t joint_count)
    : sensors_(std::move(sensors)),
      seen_(sensors_.size()),
      healthy_(sensors_.size(), false),
      joint_period_s_(joint_period_s),
      joint_count_(joint_count) {
  std::size_t longest = 0;
  for (const WatchedSensor& s : sensors_) {
    if (!(s.period_s > 0.0))
      throw std::invalid_argument("watchdog: sensor '" + s.name + "' needs a period > 0");
    longest = std::max(longest, s.name.size());
  }
  detail_.reserve(256 + longest);
  for (Seen& seen : seen_) seen.detail.reserve(256 + longest);
}

bool Watchdog::frame(std::size_t s, double stamp_s, std::uint64_t sequence) {
  Seen& seen = seen_.at(s);
  if (seen.any && (sequence == seen.sequence || stamp_s == seen.stamp_s)) {
    seen.bad_frame = Fault::frame_repeated;
    describe(seen.detail, "sensor '{}': frame {} at {:.3f} s came again", sensors_[s].name,
             sequence, stamp_s);
    return false;
  }
  if (seen.any && !(stamp_s > seen.stamp_s)) {
    seen.bad_frame = Fault::frame_went_back;
    describe(seen.detail, "sensor '{}': frame {} at {:.3f} s is older than frame {} at {:.3f} s",
             sensors_[s].name, sequence, stamp_s, seen.sequence, seen.stamp_s);
    return false;
  }
  seen.any = true;
  seen.stamp_s = stamp_s;
  seen.sequence = sequence;
  return true;
}

void Watchdog::joint_state(const std::optional<robot::JointState>& state) {
  joints_ = state;
}

bool Watchdog::check(double now_s, Decision& d) {
  if (start_s_ < 0.0) start_s_ = now_s;
  bool all = true;
  for (std::size_t s = 0; s < sensors_.size(); ++s) {
    Seen& seen = seen_[s];
    // Healthy: a frame seen, none refused this cycle, and the newest no older than two periods.
    bool ok = seen.any;
    if (seen.bad_frame) {
      d.fault(*seen.bad_frame, seen.detail);
      seen.bad_frame.reset();
      ok = false;
    }
    const double limit = 2.0 * sensors_[s].period_s + kStampSlackS;
    const double age = now_s - (seen.any ? seen.stamp_s : start_s_);
    if (!(age <= limit)) {
      if (seen.any) {
        describe(detail_, "sensor '{}': newest frame {:.3f} s old (limit {:.3f} s)",
                 sensors_[s].name, age, limit);
      } else {
        describe(detail_, "sensor '{}': no frame yet", sensors_[s].name);
      }
      d.fault(Fault::sensor_stale, detail_);
      ok = false;
    }
    healthy_[s] = ok;
    all = all && ok;
  }
  if (joint_period_s_ > 0.0) {
    const double limit = 2.0 * joint_period_s_ + kStampSlackS;
    if (!joints_) {
      d.fault(Fault::joint_state_stale, "no joint state yet");
      all = false;
    } else if (joints_->count != joint_count_) {
      describe(detail_, "{} joints, the robot has {}", joints_->count, joint_count_);
      d.fault(Fault::joint_state_invalid, detail_);
      all = false;
    } else if (!joints_->finite()) {
      d.fault(Fault::joint_state_invalid, "a joint position or velocity is not finite");
      all = false;
    } else if (!(now_s - joints_->stamp_s <= limit)) {
      describe(detail_, "newest joint state {:.3f} s old (limit {:.3f} s)",
               now_s - joints_->stamp_s, limit);
      d.fault(Fault::joint_state_stale, detail_);
      all = false;
    }
  }
  return all;
}

}  // namespace sc::safety
