// Occupancy probability as clamped log-odds, updated as OctoMap does: a voxel gets at most one
// update per cycle, a hit if any inserted value says hit (1), otherwise a miss (0).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string_view>
#include <type_traits>

namespace sc {

inline float log_odds(double p) {
  return static_cast<float>(std::log(p / (1.0 - p)));
}
inline double probability(float log_odds_value) {
  return 1.0 / (1.0 + std::exp(-static_cast<double>(log_odds_value)));
}

struct LogOddsOccupancy {
  static constexpr std::string_view name = "log_odds";
  static constexpr bool persistent = true;

  // OctoMap's defaults.
  double prob_hit = 0.7;
  double prob_miss = 0.4;
  double clamp_min = 0.1192;
  double clamp_max = 0.971;

  template <class T>
  static constexpr bool accepts = std::is_same_v<T, std::uint8_t>;
  template <class T>
  using Output = float;
  template <class T>
  struct State {
    std::uint8_t seen = 0;  // bit 0: a hit arrived, bit 1: a miss arrived
  };
  template <class T>
  static float initial() {
    return 0.0f;  // p = 0.5: unknown
  }

  template <class T>
  void accumulate(State<T>& s, const T& v, float /*weight*/) const {
    s.seen |= v != 0 ? 1 : 2;
  }
  template <class T>
  void finalize(const State<T>& s, float& l) const {
    if (s.seen == 0) return;
    const float step = (s.seen & 1) != 0 ? l_hit_ : l_miss_;
    l = std::clamp(l + step, l_min_, l_max_);
  }

  /// Call after changing the probabilities (the pipeline calls it at registration).
  void prepare() {
    l_hit_ = log_odds(prob_hit);
    l_miss_ = log_odds(prob_miss);
    l_min_ = log_odds(clamp_min);
    l_max_ = log_odds(clamp_max);
  }

 private:
  float l_hit_ = log_odds(0.7);
  float l_miss_ = log_odds(0.4);
  float l_min_ = log_odds(0.1192);
  float l_max_ = log_odds(0.971);
};

}  // namespace sc
