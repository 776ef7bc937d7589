#pragma once
// Random variates that do not depend on the standard library's implementation.
//
// std::uniform_real_distribution and std::normal_distribution use implementation-defined
// algorithms, so the same seed gives different numbers under libstdc++ and libc++. The raw output
// of std::mt19937_64 is fixed by the standard, so we build our variates on it directly. What is
// left to the platform is std::log in the normal variates: sqrt is exactly rounded by IEEE 754,
// log is not required to be, though mainstream libms agree on it in practice.

#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <utility>

namespace sc::sim {

// Uniform in [0, 1): the top 53 bits of one draw, scaled by 2^-53 (exact in a double).
inline double uniform01(std::mt19937_64& rng) {
  return static_cast<double>(rng() >> 11) * 0x1.0p-53;
}

// Two independent N(0, 1) variates by Marsaglia's polar method (Marsaglia & Bray 1964): draw
// (x, y) uniform in the unit disc by rejection from the square (accepts pi/4 of the time), then
// (x, y) * sqrt(-2 ln s / s) with s = x^2 + y^2. Box-Muller without its sine and cosine. The
// number of draws depends only on the stream itself (2 per attempt, 2.55 per pair on average).
inline std::pair<double, double> standard_normal_pair(std::mt19937_64& rng) {
  for (;;) {
    const double x = 2.0 * uniform01(rng) - 1.0;
    const double y = 2.0 * uniform01(rng) - 1.0;
    const double s = x * x + y * y;
    if (s > 0.0 && s < 1.0) {
      const double f = std::sqrt(-2.0 * std::log(s) / s);
      return {x * f, y * f};
    }
  }
}

// Standard deviation of N(0, 1) truncated to [-k, k]:
// sqrt(1 - 2 k phi(k) / (2 Phi(k) - 1)), with 2 Phi(k) - 1 = erf(k / sqrt 2).
inline double truncated_normal_sd(double k) {
  if (!(k < std::numeric_limits<double>::infinity())) {
    return 1.0;
  }
  const double phi = std::exp(-0.5 * k * k) / std::sqrt(2.0 * std::numbers::pi);
  return std::sqrt(1.0 - 2.0 * k * phi / std::erf(k / std::numbers::sqrt2));
}

// One N(0, 1) variate per call, optionally truncated to |n| <= truncation by rejection. Serves
// both values of each polar-method pair, so the draws taken from the generator depend only on the
// generator's own output, never on when or why the caller asks.
class NormalSource {
 public:
  explicit NormalSource(double truncation = std::numeric_limits<double>::infinity())
      : truncation_(truncation) {}

  double operator()(std::mt19937_64& rng) {
    for (;;) {
      double n = 0.0;
      if (has_cached_) {
        n = cached_;
        has_cached_ = false;
      } else {
        const auto pair = standard_normal_pair(rng);
        n = pair.first;
        cached_ = pair.second;
        has_cached_ = true;
      }
      if (std::abs(n) <= truncation_) {
        return n;
      }
    }
  }

 private:
  double truncation_;
  double cached_ = 0.0;
  bool has_cached_ = false;
};

}  // namespace sc::sim
