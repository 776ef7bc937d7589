#include "sensorclouds/core/projection_visibility.hpp"

#include <bit>

#if defined(__AVX512F__)
#include <immintrin.h>
#endif

namespace sc {
namespace {

// Without a branch per voxel: whether a voxel is seen follows no pattern.
std::size_t list_scalar(const std::uint32_t* pixel, const float* z, const float* nearest,
                        float margin, std::size_t begin, std::size_t end, std::uint32_t* shown,
                        std::size_t& outside) {
  std::size_t count = 0, out = 0;
  for (std::size_t id = begin; id < end; ++id) {
    const bool in_view = pixel[id] != kNoPixel;
    const bool visible = in_view & !(z[id] > nearest[in_view ? pixel[id] : 0] + margin);
    shown[count] = static_cast<std::uint32_t>(id);
    count += visible;
    out += !in_view;
  }
  outside += out;
  return count;
}

}  // namespace

std::size_t list_visible(const std::uint32_t* pixel, const float* z, const float* nearest,
                         float margin, std::size_t begin, std::size_t end, std::uint32_t* shown,
                         std::size_t& outside) {
#if defined(__AVX512F__)
  // Sixteen voxels at a time: the nearest depths gathered where in view, the seen ids
  // compressed into the list.
  std::size_t count = 0, out = 0, id = begin;
  const __m512i none = _mm512_set1_epi32(static_cast<int>(kNoPixel));
  const __m512i lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m512 within = _mm512_set1_ps(margin);
  for (; id + 16 <= end; id += 16) {
    const __m512i p = _mm512_loadu_si512(pixel + id);
    const __mmask16 in_view = _mm512_cmpneq_epu32_mask(p, none);
    const __m512 near = _mm512_mask_i32gather_ps(_mm512_setzero_ps(), in_view, p, nearest, 4);
    const __m512 depth = _mm512_loadu_ps(z + id);
    // Behind: z > nearest + margin, false for NaN (ordered), as in the scalar loop.
    const __mmask16 behind = _mm512_cmp_ps_mask(depth, _mm512_add_ps(near, within), _CMP_GT_OQ);
    const auto seen = static_cast<__mmask16>(in_view & ~behind);
    const __m512i ids = _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(id)), lane);
    // Compressed in a register and stored whole (the list has room: count <= id - begin), not
    // compressed to memory, which some CPUs run slowly.
    _mm512_storeu_si512(shown + count, _mm512_maskz_compress_epi32(seen, ids));
    count += static_cast<std::size_t>(std::popcount(static_cast<unsigned>(seen)));
    out += 16 - static_cast<std::size_t>(std::popcount(static_cast<unsigned>(in_view)));
  }
  outside += out;
  return count + list_scalar(pixel, z, nearest, margin, id, end, shown + count, outside);
#else
  return list_scalar(pixel, z, nearest, margin, begin, end, shown, outside);
#endif
}

}  // namespace sc
