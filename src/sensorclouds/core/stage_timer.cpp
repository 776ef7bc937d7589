#include "sensorclouds/core/stage_timer.hpp"

#include <algorithm>

namespace sc {

DurationSummary DurationRing::summary() const {
  DurationSummary s;
  s.samples = count_;
  if (count_ == 0) return s;
  std::vector<std::int64_t> v(ns_.begin(), ns_.begin() + static_cast<std::ptrdiff_t>(count_));
  std::sort(v.begin(), v.end());
  const auto at = [&](double q) {
    const auto i = static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5);
    return static_cast<double>(v[i]) / 1000.0;
  };
  s.p50_us = at(0.5);
  s.p99_us = at(0.99);
  s.max_us = static_cast<double>(v.back()) / 1000.0;
  return s;
}

}  // namespace sc
