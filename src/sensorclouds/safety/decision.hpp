// One state for the cell, RUN / SLOW / STOP, from every region's evaluations and the fail-safe
// rules.
//
// Per region, each sensor's own evaluation (from that sensor's points only, once per new frame
// of it) passes a k-of-n filter over that sensor's frames and sets or clears the sensor's
// latch; the region's light switch is on while any sensor's latch is (the first sensor to see a
// violation raises it, the last to see it clear lowers it). Beside it, the fused model's
// evaluation passes its own k-of-n filter over cycles. A region demands its kind's state
// (warning: SLOW, protective: STOP) when its light switch or its fused evaluation is on; a
// fault demands STOP. The state rises to the strictest demand at once, and falls only after the
// demand has stayed at or below the lower state for hold_s with no fault in that time.
#pragma once

#include <bit>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "sensorclouds/safety/region.hpp"

namespace sc::safety {

enum class SafetyState : std::uint8_t { run = 0, slow = 1, stop = 2 };
std::string_view name_of(SafetyState s);

/// Why the monitor must stop whatever the regions say.
enum class Fault : std::uint8_t {
  no_world,             // no valid static world loaded
  sensor_stale,         // a sensor's newest frame is older than two periods
  frame_repeated,       // a frame came again (same sequence or stamp)
  frame_went_back,      // a frame older than the one before
  joint_state_stale,    // older than two controller periods
  joint_state_invalid,  // not finite, or the wrong number of joints
  deadline_missed,      // a cycle took longer than its deadline
  pool_overflow,        // the model ran out of blocks or active voxels
  sensor_masked,        // a sensor's view is suddenly much nearer than the world
};
std::string_view name_of(Fault f);

/// The k of the last n evaluations (n <= 64).
class KOfN {
 public:
  KOfN(int k = 1, int n = 1) : k_(k), mask_(n >= 64 ? ~0ull : (1ull << n) - 1) {}
  bool push(bool violated) {
    bits_ = ((bits_ << 1) | static_cast<std::uint64_t>(violated)) & mask_;
    return on();
  }
  bool on() const { return std::popcount(bits_) >= k_; }
  void reset() { bits_ = 0; }

 private:
  int k_;
  std::uint64_t mask_;
  std::uint64_t bits_ = 0;
};

struct DecisionParams {
  double hold_s = 0.5;  // clear this long before the state may fall
};

/// What the decision says after a cycle.
struct Verdict {
  SafetyState state = SafetyState::stop;
  SafetyState demand = SafetyState::stop;  // before the hold time
  bool changed = false;
  /// Why the state is what it is ("" for run); valid until the next end_cycle().
  std::string_view reason;
};

class Decision {
 public:
  /// Regions with their kind and k-of-n; sensor names, in the order their indices take. Starts
  /// in STOP with the reason "starting": nothing has been seen to be clear yet.
  Decision(const std::vector<RegionSpec>& regions, std::vector<std::string> sensors,
           const DecisionParams& params = {});

  void begin_cycle(double t_s);
  /// Sensor `s`'s own evaluation of region `r` on its new frame.
  void sensor_evaluation(std::size_t s, std::size_t r, bool violated);
  /// The fused model's evaluation of region `r` this cycle.
  void fused_evaluation(std::size_t r, bool violated);
  /// A fault this cycle; `detail` goes into the reason ("sensor 'laser': newest frame 0.09 s old").
  void fault(Fault f, std::string_view detail);
  /// Allocates nothing while the reasons fit the room reserved for them at construction.
  Verdict end_cycle();

  SafetyState state() const { return state_; }
  /// Whether region r's light switch is on (any sensor latched), and its fused filter.
  bool light_on(std::size_t r) const;
  bool fused_on(std::size_t r) const { return regions_[r].fused_filter.on(); }
  std::size_t sensors_latched(std::size_t r) const;
  /// Whether region r demands its kind's state this cycle.
  bool region_violated(std::size_t r) const { return light_on(r) || fused_on(r); }

 private:
  // A sensor's latch is its filter's output: set by its violations, cleared by its clear frames.
  struct RegionState {
    std::string name;
    RegionKind kind;
    std::vector<KOfN> sensor_filter;
    KOfN fused_filter;
  };
  std::vector<RegionState> regions_;
  std::vector<std::string> sensors_;
  DecisionParams params_;
  SafetyState state_ = SafetyState::stop;
  double t_ = 0.0;
  // The first cycle of the current run of cycles whose demand is below the state; NaN: none.
  double clear_since_s_ = std::numeric_limits<double>::quiet_NaN();
  bool fault_this_cycle_ = false;
  // Reasons, reserved at construction: the state's, this cycle's demand's, a fault's, and the
  // verdict's (the state's with the hold time).
  std::string reason_ = "starting";
  std::string demand_reason_;
  std::string fault_reason_;
  std::string verdict_reason_;
};

}  // namespace sc::safety
