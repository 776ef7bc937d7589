#include "sensorclouds/safety/decision.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace sc::safety {

std::string_view name_of(SafetyState s) {
  switch (s) {
    case SafetyState::run:
      return "RUN";
    case SafetyState::slow:
      return "SLOW";
    case SafetyState::stop:
      return "STOP";
  }
  return "STOP";
}

std::string_view name_of(Fault f) {
  switch (f) {
    case Fault::no_world:
      return "no_world";
    case Fault::sensor_stale:
      return "sensor_stale";
    case Fault::frame_repeated:
      return "frame_repeated";
    case Fault::frame_went_back:
      return "frame_went_back";
    case Fault::joint_state_stale:
      return "joint_state_stale";
    case Fault::joint_state_invalid:
      return "joint_state_invalid";
    case Fault::deadline_missed:
      return "deadline_missed";
    case Fault::pool_overflow:
      return "pool_overflow";
    case Fault::sensor_masked:
      return "sensor_masked";
  }
  return "fault";
}

Decision::Decision(const std::vector<RegionSpec>& regions, std::vector<std::string> sensors,
                   const DecisionParams& params)
    : sensors_(std::move(sensors)), params_(params) {
  if (!(params.hold_s >= 0.0)) throw std::invalid_argument("decision: hold time must be >= 0");
  for (const RegionSpec& r : regions) {
    validate(r);
    RegionState st{r.name, r.kind, std::vector<KOfN>(sensors_.size(), KOfN(r.k, r.n)),
                   std::vector<bool>(sensors_.size(), false), KOfN(r.k, r.n)};
    regions_.push_back(std::move(st));
  }
  fused_on_.assign(regions_.size(), false);
  fused_seen_.assign(regions_.size(), false);
}

void Decision::begin_cycle(double t_s) {
  t_ = t_s;
  fault_this_cycle_ = false;
  fault_reason_.clear();
  std::fill(fused_seen_.begin(), fused_seen_.end(), false);
}

void Decision::sensor_evaluation(std::size_t s, std::size_t r, bool violated) {
  RegionState& reg = regions_.at(r);
  reg.latched.at(s) = reg.sensor_filter[s].push(violated);
}

void Decision::fused_evaluation(std::size_t r, bool violated) {
  fused_on_.at(r) = regions_[r].fused_filter.push(violated);
  fused_seen_[r] = true;
}

void Decision::fault(Fault f, std::string_view detail) {
  if (!fault_this_cycle_) {
    fault_reason_ = std::string(name_of(f));
    if (!detail.empty()) fault_reason_ += ": " + std::string(detail);
  }
  fault_this_cycle_ = true;
}

bool Decision::light_on(std::size_t r) const {
  const auto& l = regions_[r].latched;
  return std::find(l.begin(), l.end(), true) != l.end();
}

std::size_t Decision::sensors_latched(std::size_t r) const {
  const auto& l = regions_[r].latched;
  return static_cast<std::size_t>(std::count(l.begin(), l.end(), true));
}

Verdict Decision::end_cycle() {
  // A region without a fused evaluation this cycle keeps its last one (none was computed).
  SafetyState demand = SafetyState::run;
  std::string demand_reason;
  for (std::size_t r = 0; r < regions_.size(); ++r) {
    if (!region_violated(r)) continue;
    const RegionState& reg = regions_[r];
    const SafetyState want =
        reg.kind == RegionKind::protective ? SafetyState::stop : SafetyState::slow;
    if (want <= demand && !demand_reason.empty()) continue;
    demand = want;
    std::string who;
    for (std::size_t s = 0; s < sensors_.size(); ++s) {
      if (!reg.latched[s]) continue;
      who += (who.empty() ? "" : ", ") + sensors_[s];
    }
    if (fused_on_[r]) who += (who.empty() ? "" : ", ") + std::string("fused model");
    demand_reason =
        "region '" + reg.name + "' (" + std::string(name_of(reg.kind)) + ") violated: " + who;
  }
  if (fault_this_cycle_) {
    demand = SafetyState::stop;
    demand_reason = fault_reason_;
  }

  Verdict v;
  v.demand = demand;
  const SafetyState before = state_;
  if (demand >= state_) {
    // Rise at once (or stay); any clear time so far no longer counts.
    state_ = demand;
    clear_since_s_ = std::numeric_limits<double>::quiet_NaN();
    if (demand > SafetyState::run || state_ != before) reason_ = demand_reason;
    if (state_ == SafetyState::run) reason_.clear();
  } else {
    // Clear since the first cycle that saw it clear; fall once that is hold_s ago.
    if (std::isnan(clear_since_s_)) clear_since_s_ = t_;
    if (t_ - clear_since_s_ >= params_.hold_s - 1e-9) {
      state_ = demand;
      clear_since_s_ = std::numeric_limits<double>::quiet_NaN();
      reason_ = demand_reason;
    }
  }
  v.state = state_;
  v.changed = state_ != before;
  v.reason = state_ == SafetyState::run ? std::string() : reason_;
  if (state_ > demand && !v.changed) {
    // Holding: say what is being waited for.
    v.reason = fmt::format("{} (clear for {:.2f} of {:.2f} s)", reason_, t_ - clear_since_s_,
                           params_.hold_s);
  }
  return v;
}

}  // namespace sc::safety
