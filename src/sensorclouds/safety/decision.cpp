#include "sensorclouds/safety/decision.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <iterator>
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
  std::size_t longest = 0;
  for (const RegionSpec& r : regions) {
    validate(r);
    regions_.push_back(
        {r.name, r.kind, std::vector<KOfN>(sensors_.size(), KOfN(r.k, r.n)), KOfN(r.k, r.n)});
    longest = std::max(longest, r.name.size());
  }
  // Room for the longest region reason (every sensor named) or fault detail, with the hold.
  std::size_t room = 512 + longest;
  for (const std::string& name : sensors_) room += name.size() + 2;
  for (std::string* r : {&reason_, &demand_reason_, &fault_reason_, &verdict_reason_})
    r->reserve(room);
}

void Decision::begin_cycle(double t_s) {
  t_ = t_s;
  fault_this_cycle_ = false;
}

void Decision::sensor_evaluation(std::size_t s, std::size_t r, bool violated) {
  regions_.at(r).sensor_filter.at(s).push(violated);
}

void Decision::fused_evaluation(std::size_t r, bool violated) {
  regions_.at(r).fused_filter.push(violated);
}

void Decision::fault(Fault f, std::string_view detail) {
  if (!fault_this_cycle_) {
    fault_reason_.assign(name_of(f));
    if (!detail.empty()) fault_reason_.append(": ").append(detail);
  }
  fault_this_cycle_ = true;
}

bool Decision::light_on(std::size_t r) const {
  const auto& f = regions_[r].sensor_filter;
  return std::any_of(f.begin(), f.end(), [](const KOfN& k) { return k.on(); });
}

std::size_t Decision::sensors_latched(std::size_t r) const {
  const auto& f = regions_[r].sensor_filter;
  return static_cast<std::size_t>(
      std::count_if(f.begin(), f.end(), [](const KOfN& k) { return k.on(); }));
}

Verdict Decision::end_cycle() {
  // The strictest region demand (the first region among equals names it), or a fault's STOP.
  // A region without a new evaluation this cycle keeps its filters' last output.
  SafetyState demand = SafetyState::run;
  demand_reason_.clear();
  for (std::size_t r = 0; r < regions_.size(); ++r) {
    const RegionState& reg = regions_[r];
    const SafetyState want =
        reg.kind == RegionKind::protective ? SafetyState::stop : SafetyState::slow;
    if (want <= demand || !region_violated(r)) continue;
    demand = want;
    demand_reason_.assign("region '").append(reg.name).append("' (");
    demand_reason_.append(name_of(reg.kind)).append(") violated: ");
    bool first = true;
    const auto name = [&](std::string_view who) {
      demand_reason_.append(first ? "" : ", ").append(who);
      first = false;
    };
    for (std::size_t s = 0; s < sensors_.size(); ++s) {
      if (reg.sensor_filter[s].on()) name(sensors_[s]);
    }
    if (reg.fused_filter.on()) name("fused model");
  }
  if (fault_this_cycle_) {
    demand = SafetyState::stop;
    demand_reason_.assign(fault_reason_);
  }

  const SafetyState before = state_;
  if (demand >= state_) {
    // Rise at once (or stay); any clear time so far no longer counts.
    state_ = demand;
    clear_since_s_ = std::numeric_limits<double>::quiet_NaN();
    reason_.assign(demand_reason_);
  } else {
    // Clear since the first cycle that saw it clear; fall once that is hold_s ago.
    if (std::isnan(clear_since_s_)) clear_since_s_ = t_;
    if (t_ - clear_since_s_ >= params_.hold_s - 1e-9) {
      state_ = demand;
      clear_since_s_ = std::numeric_limits<double>::quiet_NaN();
      reason_.assign(demand_reason_);
    }
  }
  Verdict v{state_, demand, state_ != before, reason_};
  if (state_ > demand && !v.changed) {
    // Holding: say what is being waited for.
    verdict_reason_.clear();
    fmt::format_to(std::back_inserter(verdict_reason_), "{} (clear for {:.2f} of {:.2f} s)",
                   reason_, t_ - clear_since_s_, params_.hold_s);
    v.reason = verdict_reason_;
  }
  return v;
}

}  // namespace sc::safety
