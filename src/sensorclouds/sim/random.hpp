#pragma once
// Random variates that do not depend on the standard library's implementation.
//
// std::uniform_real_distribution and std::normal_distribution use implementation-defined
// algorithms, so the same seed gives different numbers under libstdc++ and libc++. The raw output
// of std::mt19937_64 is fixed by the standard, so we build our variates on it directly. What is
// left to the platform is std::log in the normal variates: sqrt is exactly rounded by IEEE 754,
// log is not required to be, though mainstream libms agree on it in practice.

#include <cmath>
#include <cstdint>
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

// SplitMix64's output function (Steele, Lea & Flood 2014): a bijective 64-bit mix, so
// mix64(seed + i * golden gamma) is a counter-based stream of independent-looking words that any
// pixel can draw without waiting for the one before it.
inline std::uint64_t mix64(std::uint64_t z) {
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
inline constexpr std::uint64_t kGoldenGamma = 0x9e3779b97f4a7c15ULL;

// The standard normal quantile Phi^-1(p) for p in (0, 1), by Acklam's rational approximation
// (relative error below 1.2e-9): a rational function in the centre, one in sqrt(-2 ln p) in the
// tails (p < 0.02425 or p > 0.97575).
inline double normal_quantile(double p) {
  static constexpr double a[] = {-3.969683028665376e+01, 2.209460984245205e+02,
                                 -2.759285104469687e+02, 1.383577518672690e+02,
                                 -3.066479806614716e+01, 2.506628277459239e+00};
  static constexpr double b[] = {-5.447609879822406e+01, 1.615858368580409e+02,
                                 -1.556989798598866e+02, 6.680131188771972e+01,
                                 -1.328068155288572e+01};
  static constexpr double c[] = {-7.784894002430293e-03, -3.223964580411365e-01,
                                 -2.400758277161838e+00, -2.549732539343734e+00,
                                 4.374664141464968e+00,  2.938163982698783e+00};
  static constexpr double d[] = {7.784695709041462e-03, 3.224671290700398e-01,
                                 2.445134137142996e+00, 3.754408661907416e+00};
  constexpr double kLow = 0.02425;
  if (p < kLow || p > 1.0 - kLow) {
    const double q = std::sqrt(-2.0 * std::log(p < kLow ? p : 1.0 - p));
    const double x = (((((c[0] * q + c[1]) * q + c[2]) * q + c[3]) * q + c[4]) * q + c[5]) /
                     ((((d[0] * q + d[1]) * q + d[2]) * q + d[3]) * q + 1.0);
    return p < kLow ? x : -x;
  }
  const double q = p - 0.5;
  const double r = q * q;
  return (((((a[0] * r + a[1]) * r + a[2]) * r + a[3]) * r + a[4]) * r + a[5]) * q /
         (((((b[0] * r + b[1]) * r + b[2]) * r + b[3]) * r + b[4]) * r + 1.0);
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
