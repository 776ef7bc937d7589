// field_cast: the defined conversion a kernel uses to write a value of another type into a
// field, checked against the rule written out by hand for the edge cases and against a
// long-double reference over many random values (UBSan runs this file too).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include "sensorclouds/core/field_type.hpp"

namespace sc {
namespace {

constexpr float kNanF = std::numeric_limits<float>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(FieldCast, FloatingIntoIntegerTruncatesClampsAndMapsNanToZero) {
  EXPECT_EQ(field_cast<std::uint8_t>(kNanF), 0u);
  EXPECT_EQ(field_cast<std::uint8_t>(2.9f), 2u);
  EXPECT_EQ(field_cast<std::uint8_t>(255.5), 255u);
  EXPECT_EQ(field_cast<std::uint8_t>(256.0), 255u);
  EXPECT_EQ(field_cast<std::uint8_t>(-0.5f), 0u);
  EXPECT_EQ(field_cast<std::uint8_t>(-kInf), 0u);
  EXPECT_EQ(field_cast<std::uint8_t>(kInf), 255u);
  EXPECT_EQ(field_cast<std::int32_t>(-2.9), -2);
  EXPECT_EQ(field_cast<std::int32_t>(3e9), std::numeric_limits<std::int32_t>::max());
  EXPECT_EQ(field_cast<std::int32_t>(-3e9f), std::numeric_limits<std::int32_t>::min());
  EXPECT_EQ(field_cast<std::int32_t>(2147483647.0), 2147483647);
  EXPECT_EQ(field_cast<std::uint32_t>(4294967296.0f), 4294967295u);
  EXPECT_EQ(field_cast<std::uint32_t>(4294967040.0f), 4294967040u);  // the largest float below
  EXPECT_EQ(field_cast<std::uint16_t>(std::nan("")), 0u);
}

TEST(FieldCast, IntegersAndBoolsAreClamped) {
  EXPECT_EQ(field_cast<std::uint8_t>(true), 1u);
  EXPECT_EQ(field_cast<std::uint8_t>(false), 0u);
  EXPECT_EQ(field_cast<std::uint8_t>(300), 255u);
  EXPECT_EQ(field_cast<std::uint8_t>(-1), 0u);
  EXPECT_EQ(field_cast<std::uint16_t>(std::uint32_t{70000}), 65535u);
  EXPECT_EQ(field_cast<std::int32_t>(std::uint32_t{4000000000u}),
            std::numeric_limits<std::int32_t>::max());
  EXPECT_EQ(field_cast<std::uint32_t>(std::int32_t{-5}), 0u);
  EXPECT_EQ(field_cast<std::int32_t>(std::int32_t{-5}), -5);
  EXPECT_EQ(field_cast<float>(16777217), 16777216.0f);  // rounded as float arithmetic rounds
}

TEST(FieldCast, IntoFloatingBeyondTheRangeIsAnInfinity) {
  EXPECT_EQ(field_cast<float>(1e300), std::numeric_limits<float>::infinity());
  EXPECT_EQ(field_cast<float>(-1e300), -std::numeric_limits<float>::infinity());
  EXPECT_TRUE(std::isnan(field_cast<float>(std::nan(""))));
  EXPECT_EQ(field_cast<float>(0.1), 0.1f);
  EXPECT_EQ(field_cast<double>(0.1f), static_cast<double>(0.1f));
}

// Random values, including ones far outside every range, against the rule computed in long
// double by hand.
TEST(FieldCast, MatchesTheRuleOnRandomValues) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> exponent(-5.0, 12.0);
  std::bernoulli_distribution negative(0.5);
  const auto reference = [](long double v, long double lo, long double hi) -> long double {
    if (std::isnan(v)) return 0.0L;
    const long double t = std::trunc(v);
    return t < lo ? lo : t > hi ? hi : t;
  };
  for (int i = 0; i < 100000; ++i) {
    double v = std::pow(10.0, exponent(rng));
    if (negative(rng)) v = -v;
    EXPECT_EQ(static_cast<long double>(field_cast<std::int32_t>(v)),
              reference(v, -2147483648.0L, 2147483647.0L))
        << v;
    EXPECT_EQ(static_cast<long double>(field_cast<std::uint16_t>(v)), reference(v, 0.0L, 65535.0L))
        << v;
    const auto f = static_cast<float>(v);  // in range of float: |v| < 1e12
    EXPECT_EQ(static_cast<long double>(field_cast<std::uint32_t>(f)),
              reference(f, 0.0L, 4294967295.0L))
        << f;
  }
}

}  // namespace
}  // namespace sc
