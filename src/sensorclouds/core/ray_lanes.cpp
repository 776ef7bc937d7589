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

constexpr int kEdgeBits = kRayBitsEdge;
constexpr std::int32_t kEdgeMask = (1 << kEdgeBits) - 1;

#if SC_RAY_LANES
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

// Eight rays, one per lane: coordinates and steps in 64-bit lanes beside the doubles. Named
// members, not arrays, so that the walk keeps them in registers.
struct Lanes {
  __m512d tx, ty, tz, dx, dy, dz;
  __m512i x, y, z, sx, sy, sz, visits, word, bits;
  __mmask8 live;
};

// Moves the next rays of the batch into the lanes whose ray ended.
[[gnu::always_inline]] inline void take_rays(Lanes& l, const RayBatch& batch, std::size_t& next) {
  const auto free_lanes = static_cast<unsigned>(static_cast<__mmask8>(~l.live));
  const std::size_t k = std::min<std::size_t>(batch.count - next,
                                              static_cast<std::size_t>(std::popcount(free_lanes)));
  // The lowest k free lanes; each takes the next ray in turn (expand: lane order).
  const auto take = static_cast<__mmask8>(_pdep_u32((1u << k) - 1u, free_lanes));
  const auto pd = [&](__m512d v, const double* column) {
    return _mm512_mask_expand_pd(v, take, _mm512_loadu_pd(column + next));
  };
  const auto pi = [&](__m512i v, const std::int64_t* column) {
    return _mm512_mask_expand_epi64(v, take, _mm512_loadu_si512(column + next));
  };
  l.tx = pd(l.tx, batch.t[0]);
  l.ty = pd(l.ty, batch.t[1]);
  l.tz = pd(l.tz, batch.t[2]);
  l.dx = pd(l.dx, batch.d[0]);
  l.dy = pd(l.dy, batch.d[1]);
  l.dz = pd(l.dz, batch.d[2]);
  l.x = pi(l.x, batch.k[0]);
  l.y = pi(l.y, batch.k[1]);
  l.z = pi(l.z, batch.k[2]);
  l.sx = pi(l.sx, batch.s[0]);
  l.sy = pi(l.sy, batch.s[1]);
  l.sz = pi(l.sz, batch.s[2]);
  l.visits = pi(l.visits, batch.visits);
  l.live = static_cast<__mmask8>(l.live | take);
  next += k;
}

// Logs the (word, bits) of the lanes in `which`.
[[gnu::always_inline]] inline std::size_t log_lanes(const Lanes& l, __mmask8 which, RayLog& log,
                                                    std::size_t at) {
  _mm512_storeu_si512(log.word + at, _mm512_maskz_compress_epi64(which, l.word));
  _mm512_storeu_si512(log.bits + at, _mm512_maskz_compress_epi64(which, l.bits));
  return at + static_cast<std::size_t>(std::popcount(static_cast<unsigned>(which)));
}

// Marks each live lane's voxel, then steps every lane to its next voxel. Returns the log's
// new count.
[[gnu::always_inline]] inline std::size_t step(Lanes& l, RayLog& log, std::size_t logged,
                                               __m512i nb, __m512i n) {
  const __m512i edge = _mm512_set1_epi64(kEdgeMask);
  const __m512i one = _mm512_set1_epi64(1);
  const __m512i zero = _mm512_setzero_si512();
  // Coordinates are below 2^15 here: 32-bit products are exact.
  const __m512i word = _mm512_add_epi64(
      _mm512_mul_epu32(_mm512_add_epi64(_mm512_mul_epu32(_mm512_srli_epi64(l.z, kEdgeBits), nb),
                                        _mm512_srli_epi64(l.y, kEdgeBits)),
                       nb),
      _mm512_srli_epi64(l.x, kEdgeBits));
  const __m512i local = _mm512_or_si512(
      _mm512_and_si512(l.x, edge),
      _mm512_or_si512(_mm512_slli_epi64(_mm512_and_si512(l.y, edge), kEdgeBits),
                      _mm512_slli_epi64(_mm512_and_si512(l.z, edge), 2 * kEdgeBits)));
  const __m512i bit = _mm512_sllv_epi64(one, local);
  // Lanes entering another block log the bits of the one they leave.
  const __mmask8 leaving = _kandn_mask8(_mm512_cmpeq_epi64_mask(word, l.word), l.live);
  logged = log_lanes(l, leaving, log, logged);
  l.word = _mm512_mask_mov_epi64(l.word, leaving, word);
  l.bits = _mm512_mask_mov_epi64(l.bits, leaving, zero);
  l.bits = _mm512_mask_or_epi64(l.bits, l.live, l.bits, bit);
  l.visits = _mm512_mask_sub_epi64(l.visits, l.live, l.visits, one);
  l.live = _kand_mask8(l.live, _mm512_cmpgt_epi64_mask(l.visits, zero));
  // The axis whose border is nearest, as the scalar walk chooses it.
  const __mmask8 x_lt_y = _mm512_cmp_pd_mask(l.tx, l.ty, _CMP_LT_OQ);
  const __mmask8 x_lt_z = _mm512_cmp_pd_mask(l.tx, l.tz, _CMP_LT_OQ);
  const __mmask8 y_lt_z = _mm512_cmp_pd_mask(l.ty, l.tz, _CMP_LT_OQ);
  const __mmask8 on_x = _kand_mask8(x_lt_y, x_lt_z);
  const __mmask8 on_y = _kandn_mask8(x_lt_y, y_lt_z);
  const __mmask8 on_z = _knot_mask8(_kor_mask8(on_x, on_y));
  l.x = _mm512_mask_add_epi64(l.x, on_x, l.x, l.sx);
  l.tx = _mm512_mask_add_pd(l.tx, on_x, l.tx, l.dx);
  l.y = _mm512_mask_add_epi64(l.y, on_y, l.y, l.sy);
  l.ty = _mm512_mask_add_pd(l.ty, on_y, l.ty, l.dy);
  l.z = _mm512_mask_add_epi64(l.z, on_z, l.z, l.sz);
  l.tz = _mm512_mask_add_pd(l.tz, on_z, l.tz, l.dz);
  l.live = _kand_mask8(l.live, _kand_mask8(_mm512_cmplt_epu64_mask(l.x, n),
                                           _kand_mask8(_mm512_cmplt_epu64_mask(l.y, n),
                                                       _mm512_cmplt_epu64_mask(l.z, n))));
  return logged;
}

void walk_lanes(RayLanesScratch& scratch, std::uint64_t* bits, int n, FillRays fill,
                void* context) {
  RayBatch& batch = scratch.batch;
  RayLog& log = scratch.log;
  const __m512i nb = _mm512_set1_epi64(((n + kEdgeMask) >> kEdgeBits));
  const __m512i nv = _mm512_set1_epi64(n);
  Lanes l;
  l.tx = l.ty = l.tz = l.dx = l.dy = l.dz = _mm512_setzero_pd();
  l.x = l.y = l.z = l.sx = l.sy = l.sz = l.visits = _mm512_setzero_si512();
  // Word 0 with no bits: what a lane logs on its first voxel.
  l.word = l.bits = _mm512_setzero_si512();
  l.live = 0;
  log.count = 0;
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
    // Steps without a call (which would put the lanes in memory): until a lane is free while
    // rays wait, or the log could overflow.
    const bool waiting = more || next < batch.count;
    std::size_t logged = log.count;
    const std::size_t last = RayLog::kEntries - 8;
    do {
      logged = step(l, log, logged, nb, nv);
    } while (logged <= last && (waiting ? l.live == 0xff : l.live != 0));
    log.count = logged;
  }
  // The blocks the lanes are still in.
  if (log.count + 8 > RayLog::kEntries) drain(log, bits);
  log.count =
      log_lanes(l, _mm512_cmpneq_epi64_mask(l.bits, _mm512_setzero_si512()), log, log.count);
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
    step_ray(x, y, z, tx, ty, tz, r.s[0], r.s[1], r.s[2], r.d[0], r.d[1], r.d[2]);
    if (outside_grid(x, y, z, n)) return;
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
        bits[ray_bits_word(x, y, z, nb)] |= ray_bits_bit(x, y, z);
        if (--v == 0) break;
        step_ray(x, y, z, tx, ty, tz, batch.s[0][i], batch.s[1][i], batch.s[2][i], batch.d[0][i],
                 batch.d[1][i], batch.d[2][i]);
        if (outside_grid(x, y, z, n)) break;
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
