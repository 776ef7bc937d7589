// The projection's visibility listing (16 voxels at a time where the CPU has AVX-512) against a
// brute-force reading of its definition, on ranges of every length and alignment, with voxels
// outside the image, NaN depths and depths exactly at the margin.
#include "sensorclouds/core/projection_visibility.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace {

TEST(ProjectionVisibility, ListsWhatTheDefinitionSays) {
  constexpr std::size_t kPixels = 97, kVoxels = 700;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> depth(0.5f, 4.0f);
  std::uniform_int_distribution<std::uint32_t> pixel_of(0, kPixels - 1), pick(0, 9);
  const float margin = 0.25f;
  std::vector<float> nearest(kPixels);
  for (float& d : nearest) d = depth(rng);
  std::vector<std::uint32_t> pixel(kVoxels);
  std::vector<float> z(kVoxels);
  for (std::size_t i = 0; i < kVoxels; ++i) {
    pixel[i] = pick(rng) == 0 ? sc::kNoPixel : pixel_of(rng);
    const std::uint32_t kind = pick(rng);
    const float n = nearest[pixel[i] == sc::kNoPixel ? 0 : pixel[i]];
    z[i] = kind == 1   ? std::numeric_limits<float>::quiet_NaN()
           : kind == 2 ? n + margin                         // at the margin: seen
           : kind == 3 ? std::nextafter(n + margin, 10.0f)  // just beyond it: hidden
                       : depth(rng);
  }
  std::size_t listed_total = 0, hidden_total = 0;
  for (std::size_t begin : {std::size_t{0}, std::size_t{1}, std::size_t{5}, std::size_t{16}}) {
    for (std::size_t end = begin; end <= kVoxels; end += 37) {
      std::vector<std::uint32_t> expected;
      std::size_t expected_outside = 0;
      for (std::size_t id = begin; id < end; ++id) {
        if (pixel[id] == sc::kNoPixel) {
          ++expected_outside;
        } else if (std::isnan(z[id]) || z[id] <= nearest[pixel[id]] + margin) {
          expected.push_back(static_cast<std::uint32_t>(id));
        } else {
          ++hidden_total;
        }
      }
      std::vector<std::uint32_t> shown(end - begin + 1, 0xdeadbeefu);
      std::size_t outside = 3;  // added to, not set
      const std::size_t count = sc::list_visible(pixel.data(), z.data(), nearest.data(), margin,
                                                 begin, end, shown.data(), outside);
      ASSERT_EQ(count, expected.size()) << "range [" << begin << ", " << end << ")";
      EXPECT_EQ(outside, 3 + expected_outside);
      for (std::size_t k = 0; k < count; ++k) EXPECT_EQ(shown[k], expected[k]);
      listed_total += count;
    }
  }
  // The scene has all three outcomes in number.
  EXPECT_GT(listed_total, 1000u);
  EXPECT_GT(hidden_total, 1000u);
}

}  // namespace
