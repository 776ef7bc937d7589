#include "sensorclouds/core/ray_lanes.hpp"

#include <bit>

#if defined(__AVX512F__) && defined(__BMI2__)
#include <immintrin.h>
#define SC_RAY_LANES 1
#else
#define SC_RAY_LANES 0
#endif

namespace sc {
namespace {

constexpr int kEdgeBits = 2;  // BlockStore's 4^3 blocks: one word of the bit set each
constexpr std::int32_t kEdgeMask = (1 << kEdgeBits) - 1;

std::int64_t word_of(std::int64_t x, std::int64_t y, std::int64_t z, std::int64_t nb) {
  return ((z >> kEdgeBits) * nb + (y >> kEdgeBits)) * nb + (x >> kEdgeBits);
}
std::uint64_t bit_of(std::int64_t x, std::int64_t y, std::int64_t z) {
  return std::uint64_t{1} << ((x & kEdgeMask) | (y & kEdgeMask) << kEdgeBits |
                              (z & kEdgeMask) << (2 * kEdgeBits));
}
bool outside(std::int64_t x, std::int64_t y, std::int64_t z, int n) {
  const auto u = static_cast<std::uint64_t>(n);
  return static_cast<std::uint64_t>(x) >= u || static_cast<std::uint64_t>(y) >= u ||
         static_cast<std::uint64_t>(z) >= u;
}

// Ors the log into the bit set: four runs interleaved, so that entries of one block (which
// neighbouring lanes log one after the other) do not chain every load on the store before it.
void drain(RayLog& log, std::uint64_t* bits) {
  const std::int64_t* w = log.word;
  const std::uint64_t* b = log.bits;
  const std::size_t m = log.count, q = m / 4;
  for (std::size_t i = 0; i < q; ++i) {
    bits[w[i]] |= b[i];
    bits[w[q + i]] |= b[q + i];
    bits[w[2 * q + i]] |= b[2 * q + i];
    bits[w[3 * q + i]] |= b[3 * q + i];
  }
  for (std::size_t i = 4 * q; i < m; ++i) bits[w[i]] |= b[i];
  log.count = 0;
}

#if SC_RAY_LANES
// Eight rays, one per lane. Coordinates and steps in 64-bit lanes beside the doubles.
struct Lanes {
  __m512d t[3], d[3];
  __m512i k[3], s[3], visits, word, bits;
  __mmask8 live = 0;
};

// Moves the next rays of the batch into the lanes whose ray ended.
[[gnu::always_inline]] inline void take_rays(Lanes& l, const RayBatch& batch, std::size_t& next) {
  const auto free_lanes = static_cast<__mmask8>(~l.live);
  const std::size_t k = std::min<std::size_t>(
      batch.count - next,
      static_cast<std::size_t>(std::popcount(static_cast<unsigned>(free_lanes))));
  // The lowest k free lanes; each takes the next ray in turn (expand: lane order).
  const auto take = static_cast<__mmask8>(_pdep_u32((1u << k) - 1u, free_lanes));
  for (int a = 0; a < 3; ++a) {
    l.t[a] = _mm512_mask_expand_pd(l.t[a], take, _mm512_loadu_pd(batch.t[a] + next));
    l.d[a] = _mm512_mask_expand_pd(l.d[a], take, _mm512_loadu_pd(batch.d[a] + next));
    l.k[a] = _mm512_mask_expand_epi64(l.k[a], take, _mm512_loadu_si512(batch.k[a] + next));
    l.s[a] = _mm512_mask_expand_epi64(l.s[a], take, _mm512_loadu_si512(batch.s[a] + next));
  }
  l.visits = _mm512_mask_expand_epi64(l.visits, take, _mm512_loadu_si512(batch.visits + next));
  l.live |= take;
  next += k;
}

// Marks each live lane's voxel, then steps every lane to its next voxel.
[[gnu::always_inline]] inline void step(Lanes& l, RayLog& log, __m512i nb, __m512i n) {
  const __m512i three = _mm512_set1_epi64(kEdgeMask);
  const __m512i one = _mm512_set1_epi64(1);
  const __m512i zero = _mm512_setzero_si512();
  // Coordinates are below 2^15 here: 32-bit products are exact.
  const __m512i word = _mm512_add_epi64(
      _mm512_mul_epu32(_mm512_add_epi64(_mm512_mul_epu32(_mm512_srli_epi64(l.k[2], kEdgeBits), nb),
                                        _mm512_srli_epi64(l.k[1], kEdgeBits)),
                       nb),
      _mm512_srli_epi64(l.k[0], kEdgeBits));
  const __m512i local = _mm512_or_si512(
      _mm512_and_si512(l.k[0], three),
      _mm512_or_si512(_mm512_slli_epi64(_mm512_and_si512(l.k[1], three), kEdgeBits),
                      _mm512_slli_epi64(_mm512_and_si512(l.k[2], three), 2 * kEdgeBits)));
  const __m512i bit = _mm512_sllv_epi64(one, local);
  // Lanes entering another block log the bits of the one they leave.
  const __mmask8 leaving = l.live & ~_mm512_cmpeq_epi64_mask(word, l.word);
  _mm512_storeu_si512(log.word + log.count, _mm512_maskz_compress_epi64(leaving, l.word));
  _mm512_storeu_si512(log.bits + log.count, _mm512_maskz_compress_epi64(leaving, l.bits));
  log.count += static_cast<std::size_t>(std::popcount(static_cast<unsigned>(leaving)));
  l.word = _mm512_mask_mov_epi64(l.word, leaving, word);
  l.bits = _mm512_mask_mov_epi64(l.bits, leaving, zero);
  l.bits = _mm512_mask_or_epi64(l.bits, l.live, l.bits, bit);
  l.visits = _mm512_mask_sub_epi64(l.visits, l.live, l.visits, one);
  l.live &= _mm512_cmpgt_epi64_mask(l.visits, zero);
  // The axis whose border is nearest, as the scalar walk chooses it.
  const __mmask8 x_lt_y = _mm512_cmp_pd_mask(l.t[0], l.t[1], _CMP_LT_OQ);
  const __mmask8 x_lt_z = _mm512_cmp_pd_mask(l.t[0], l.t[2], _CMP_LT_OQ);
  const __mmask8 y_lt_z = _mm512_cmp_pd_mask(l.t[1], l.t[2], _CMP_LT_OQ);
  const __mmask8 on[3] = {static_cast<__mmask8>(x_lt_y & x_lt_z),
                          static_cast<__mmask8>(~x_lt_y & y_lt_z),
                          static_cast<__mmask8>(~((x_lt_y & x_lt_z) | (~x_lt_y & y_lt_z)))};
  for (int a = 0; a < 3; ++a) {
    l.k[a] = _mm512_mask_add_epi64(l.k[a], on[a], l.k[a], l.s[a]);
    l.t[a] = _mm512_mask_add_pd(l.t[a], on[a], l.t[a], l.d[a]);
  }
  l.live = _kand_mask8(l.live, _kand_mask8(_mm512_cmplt_epu64_mask(l.k[0], n),
                                           _kand_mask8(_mm512_cmplt_epu64_mask(l.k[1], n),
                                                       _mm512_cmplt_epu64_mask(l.k[2], n))));
}

void walk_lanes(RayLanesScratch& scratch, std::uint64_t* bits, int n, FillRays fill,
                void* context) {
  RayBatch& batch = scratch.batch;
  RayLog& log = scratch.log;
  log.count = 0;
  const __m512i nb = _mm512_set1_epi64(((n + kEdgeMask) >> kEdgeBits));
  const __m512i nv = _mm512_set1_epi64(n);
  Lanes l;
  for (int a = 0; a < 3; ++a) {
    l.t[a] = l.d[a] = _mm512_setzero_pd();
    l.k[a] = l.s[a] = _mm512_setzero_si512();
  }
  // Word 0 with no bits: what a lane logs on its first voxel.
  l.visits = l.word = l.bits = _mm512_setzero_si512();
  batch.count = 0;
  std::size_t next = 0;
  bool more = true;
  while (true) {
    if (l.live != 0xff && more) {
      if (next == batch.count) {
        batch.count = 0;
        next = 0;
        more = fill(context, batch) != 0;
      }
      if (next < batch.count) take_rays(l, batch, next);
    }
    if (l.live == 0) {
      if (!more) break;
      continue;
    }
    if (log.count + 8 > RayLog::kEntries) drain(log, bits);
    step(l, log, nb, nv);
  }
  // The blocks the lanes are still in.
  const __mmask8 held = _mm512_cmpneq_epi64_mask(l.bits, _mm512_setzero_si512());
  if (log.count + 8 > RayLog::kEntries) drain(log, bits);
  _mm512_storeu_si512(log.word + log.count, _mm512_maskz_compress_epi64(held, l.word));
  _mm512_storeu_si512(log.bits + log.count, _mm512_maskz_compress_epi64(held, l.bits));
  log.count += static_cast<std::size_t>(std::popcount(static_cast<unsigned>(held)));
  drain(log, bits);
}
#endif

}  // namespace

void RayBatch::add(const RaySetup& r, int n) {
  std::int64_t x = r.k[0], y = r.k[1], z = r.k[2];
  double tx = r.t[0], ty = r.t[1], tz = r.t[2];
  std::int64_t budget = r.budget;
  if (r.skip_first) {
    // One step of the walk, so that every lane marks the voxel it starts in.
    if (budget == 0) return;
    if (tx < ty) {
      if (tx < tz) {
        x += r.s[0];
        tx += r.d[0];
      } else {
        z += r.s[2];
        tz += r.d[2];
      }
    } else if (ty < tz) {
      y += r.s[1];
      ty += r.d[1];
    } else {
      z += r.s[2];
      tz += r.d[2];
    }
    if (outside(x, y, z, n)) return;
    --budget;
  }
  const std::size_t i = count++;
  k[0][i] = x;
  k[1][i] = y;
  k[2][i] = z;
  t[0][i] = tx;
  t[1][i] = ty;
  t[2][i] = tz;
  for (int a = 0; a < 3; ++a) {
    s[a][i] = r.s[a];
    d[a][i] = r.d[a];
  }
  visits[i] = budget + 1;
}

void walk_rays_scalar(RayLanesScratch& scratch, std::uint64_t* bits, int n, FillRays fill,
                      void* context) {
  RayBatch& batch = scratch.batch;
  const std::int64_t nb = (n + kEdgeMask) >> kEdgeBits;
  while (true) {
    batch.count = 0;
    if (fill(context, batch) == 0) return;
    for (std::size_t i = 0; i < batch.count; ++i) {
      std::int64_t x = batch.k[0][i], y = batch.k[1][i], z = batch.k[2][i];
      double tx = batch.t[0][i], ty = batch.t[1][i], tz = batch.t[2][i];
      for (std::int64_t v = batch.visits[i];;) {
        bits[word_of(x, y, z, nb)] |= bit_of(x, y, z);
        if (--v == 0) break;
        if (tx < ty) {
          if (tx < tz) {
            x += batch.s[0][i];
            tx += batch.d[0][i];
          } else {
            z += batch.s[2][i];
            tz += batch.d[2][i];
          }
        } else if (ty < tz) {
          y += batch.s[1][i];
          ty += batch.d[1][i];
        } else {
          z += batch.s[2][i];
          tz += batch.d[2][i];
        }
        if (outside(x, y, z, n)) break;
      }
    }
  }
}

void walk_rays(RayLanesScratch& scratch, std::uint64_t* bits, int n, FillRays fill, void* context) {
#if SC_RAY_LANES
  walk_lanes(scratch, bits, n, fill, context);
#else
  walk_rays_scalar(scratch, bits, n, fill, context);
#endif
}

bool walk_rays_uses_lanes() {
  return SC_RAY_LANES != 0;
}

}  // namespace sc
