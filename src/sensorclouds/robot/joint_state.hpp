// Timestamped joint states and a short history of them, interpolated to a sensor frame's time.
#pragma once

#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <span>

namespace sc::robot {

/// The most joints a state carries (a 6-axis arm on a 7th, linear axis has room to spare).
inline constexpr std::size_t kMaxJoints = 8;

struct JointState {
  double stamp_s = std::numeric_limits<double>::quiet_NaN();  // the controller's data time
  std::size_t count = 0;                                      // joints used, <= kMaxJoints
  std::array<double, kMaxJoints> q_rad{};
  std::array<double, kMaxJoints> qd_radps{};

  std::span<const double> q() const { return {q_rad.data(), count}; }
  std::span<const double> qd() const { return {qd_radps.data(), count}; }
  /// Stamp, positions and velocities all finite, and at most kMaxJoints joints.
  bool finite() const {
    if (!std::isfinite(stamp_s) || count > kMaxJoints) return false;
    for (std::size_t j = 0; j < count; ++j) {
      if (!std::isfinite(q_rad[j]) || !std::isfinite(qd_radps[j])) return false;
    }
    return true;
  }
};

/// The last N joint states, oldest first; fixed size, allocates nothing.
template <std::size_t N = 64>
class JointHistory {
 public:
  /// Keeps a finite state newer than the newest; returns false (and keeps nothing) otherwise.
  /// A state with another joint count starts the history afresh.
  bool push(const JointState& s) {
    if (!s.finite() || (size_ > 0 && !(s.stamp_s > newest().stamp_s))) return false;
    if (size_ > 0 && s.count != newest().count) clear();
    ring_[(first_ + size_) % N] = s;
    if (size_ < N) {
      ++size_;
    } else {
      first_ = (first_ + 1) % N;
    }
    return true;
  }
  void clear() { first_ = size_ = 0; }
  std::size_t size() const { return size_; }
  const JointState& newest() const { return ring_[(first_ + size_ - 1) % N]; }
  const JointState& oldest() const { return ring_[first_]; }

  /// The state at t: positions interpolated linearly between the two states around t (and
  /// velocities likewise); nullopt when t lies before the oldest or after the newest state by
  /// more than `max_ahead_s`, where the newest is carried on at its velocity.
  std::optional<JointState> at(double t_s, double max_ahead_s = 0.0) const {
    if (size_ == 0 || !std::isfinite(t_s) || t_s < oldest().stamp_s) return std::nullopt;
    const JointState& last = newest();
    if (t_s >= last.stamp_s) {
      if (t_s - last.stamp_s > max_ahead_s) return std::nullopt;
      JointState s = last;
      const double dt = t_s - last.stamp_s;
      for (std::size_t j = 0; j < s.count; ++j) s.q_rad[j] += dt * s.qd_radps[j];
      s.stamp_s = t_s;
      return s;
    }
    // The first state newer than t (binary search over the ring).
    std::size_t lo = 0, hi = size_ - 1;
    while (lo < hi) {
      const std::size_t mid = (lo + hi) / 2;
      if (get(mid).stamp_s > t_s) {
        hi = mid;
      } else {
        lo = mid + 1;
      }
    }
    const JointState& b = get(lo);
    const JointState& a = get(lo - 1);
    const double w = (t_s - a.stamp_s) / (b.stamp_s - a.stamp_s);
    JointState s = a;
    s.stamp_s = t_s;
    for (std::size_t j = 0; j < s.count; ++j) {
      s.q_rad[j] = a.q_rad[j] + w * (b.q_rad[j] - a.q_rad[j]);
      s.qd_radps[j] = a.qd_radps[j] + w * (b.qd_radps[j] - a.qd_radps[j]);
    }
    return s;
  }

 private:
  const JointState& get(std::size_t i) const { return ring_[(first_ + i) % N]; }

  std::array<JointState, N> ring_{};
  std::size_t first_ = 0, size_ = 0;
};

}  // namespace sc::robot
