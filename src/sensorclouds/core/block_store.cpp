#include "sensorclouds/core/block_store.hpp"

#include <algorithm>
#include <cstring>
#if defined(__AVX512F__)
#include <immintrin.h>
#endif
#include <new>
#include <stdexcept>

namespace sc {
namespace {

constexpr std::size_t kCacheLine = 64;

std::size_t round_up(std::size_t v, std::size_t a) {
  return (v + a - 1) / a * a;
}

void fill(std::byte* base, const ColumnSpec& c, std::size_t count) {
  for (std::size_t i = 0; i < count; ++i)
    std::memcpy(base + i * c.element_bytes, c.reset_value.data(), c.element_bytes);
}

#if defined(__AVX512F__) && defined(__AVX512CD__)
// Sixteen entries of touch_all in touch_run's order (entry k, entry h + k, entry k + 1, ...),
// and what their blocks' masks say of them.
struct PairGroup {
  __m512i slot, block, local, same_slot;
  __mmask16 seen;            // the voxel was active before the group
  __mmask16 empty;           // its block had no active voxel
  __mmask16 repeat;          // an earlier lane has the same slot
  __mmask16 first_in_block;  // no earlier lane has the same block
  __mmask16 fresh;           // the first entry of a voxel new to the active set
  std::uint32_t entering;    // how many are
};

PairGroup load_pairs(const std::uint32_t* slots, std::size_t k, std::size_t h, bool drops,
                     std::uint32_t scratch_first, const BlockStore::Mask* masks) {
  const __m512i weave = _mm512_setr_epi32(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
  const __m512i one = _mm512_set1_epi64(1);
  PairGroup g;
  const __m512i a =
      _mm512_castsi256_si512(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(slots + k)));
  const __m512i b =
      _mm512_castsi256_si512(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(slots + h + k)));
  g.slot = _mm512_permutex2var_epi32(a, weave, b);
  // A dropped point (kNone) counts as a voxel of the scratch block: seen, numbered kNone.
  if (drops) g.slot = _mm512_min_epu32(g.slot, _mm512_set1_epi32(static_cast<int>(scratch_first)));
  g.block = _mm512_srli_epi32(g.slot, 3 * BlockStore::kEdgeBits);  // slot / kVoxels
  g.local = _mm512_and_si512(g.slot, _mm512_set1_epi32(BlockStore::kVoxels - 1));
  const __m512i mask_lo = _mm512_i32gather_epi64(_mm512_castsi512_si256(g.block), masks, 8);
  const __m512i mask_hi = _mm512_i32gather_epi64(_mm512_extracti64x4_epi64(g.block, 1), masks, 8);
  const __m512i bit_lo =
      _mm512_sllv_epi64(one, _mm512_cvtepu32_epi64(_mm512_castsi512_si256(g.local)));
  const __m512i bit_hi =
      _mm512_sllv_epi64(one, _mm512_cvtepu32_epi64(_mm512_extracti64x4_epi64(g.local, 1)));
  g.seen = static_cast<__mmask16>(_mm512_test_epi64_mask(mask_lo, bit_lo) |
                                  static_cast<unsigned>(_mm512_test_epi64_mask(mask_hi, bit_hi))
                                      << 8);
  g.empty = static_cast<__mmask16>(
      _mm512_testn_epi64_mask(mask_lo, mask_lo) |
      static_cast<unsigned>(_mm512_testn_epi64_mask(mask_hi, mask_hi)) << 8);
  g.same_slot = _mm512_conflict_epi32(g.slot);
  g.repeat = _mm512_test_epi32_mask(g.same_slot, g.same_slot);
  const __m512i same_block = _mm512_conflict_epi32(g.block);
  g.first_in_block = _mm512_testn_epi32_mask(same_block, same_block);
  g.fresh = static_cast<__mmask16>(~g.seen & ~g.repeat);
  g.entering = static_cast<std::uint32_t>(std::popcount(static_cast<unsigned>(g.fresh)));
  return g;
}

// The group's new voxels numbered from `active` in lane order, and its repeats of them given
// the first entry's number; `id` holds the seen voxels' numbers.
__m512i number_new(const PairGroup& g, __m512i id, std::uint32_t active) {
  const __m512i lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  id = _mm512_mask_expand_epi32(id, g.fresh,
                                _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(active)), lane));
  const auto repeat_of_fresh = static_cast<__mmask16>(g.repeat & ~g.seen);
  if (repeat_of_fresh != 0) {
    // The lowest earlier lane with the same slot: 31 - lzcnt(c & -c).
    const __m512i lowest =
        _mm512_and_si512(g.same_slot, _mm512_sub_epi32(_mm512_setzero_si512(), g.same_slot));
    const __m512i first = _mm512_sub_epi32(_mm512_set1_epi32(31), _mm512_lzcnt_epi32(lowest));
    id = _mm512_mask_permutexvar_epi32(id, repeat_of_fresh, first, id);
  }
  return id;
}

// The group's blocks touched for the first time listed, its new voxels' slots appended to the
// slot list (from `active` on).
void list_pairs(const PairGroup& g, std::uint32_t* touched_blocks, std::size_t& touched,
                std::uint32_t* slot_of_id, std::uint32_t active) {
  const auto listed = static_cast<__mmask16>(g.empty & g.first_in_block);
  const auto entered = static_cast<std::uint32_t>(std::popcount(static_cast<unsigned>(listed)));
  _mm512_mask_storeu_epi32(touched_blocks + touched, static_cast<__mmask16>((1u << entered) - 1u),
                           _mm512_maskz_compress_epi32(listed, g.block));
  touched += entered;
  _mm512_mask_storeu_epi32(slot_of_id + active, static_cast<__mmask16>((1u << g.entering) - 1u),
                           _mm512_maskz_compress_epi32(g.fresh, g.slot));
}

// The table entries of the slots a few groups on fetched (a prefetch never faults; entries past
// the group are other slots or out of range): the table is large and visited out of order.
template <class Address>
void prefetch_pairs(const std::uint32_t* slots, std::size_t k, std::size_t h, std::size_t k_end,
                    Address address) {
  constexpr std::size_t kPairsAhead = 32;
  if (k + kPairsAhead + 8 > k_end) return;
  for (const std::size_t e :
       {k + kPairsAhead, k + kPairsAhead + 7, h + k + kPairsAhead, h + k + kPairsAhead + 7}) {
    __builtin_prefetch(address(slots[e]), 1);
  }
}

// The group's numbers back in its entries' places.
void store_pairs(__m512i id, std::uint32_t* slots, std::size_t k, std::size_t h) {
  const __m512i unweave = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 1, 3, 5, 7, 9, 11, 13, 15);
  const __m512i out = _mm512_permutexvar_epi32(unweave, id);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(slots + k), _mm512_castsi512_si256(out));
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(slots + h + k), _mm512_extracti64x4_epi64(out, 1));
}
#endif

}  // namespace

void BlockStore::AlignedDelete::operator()(std::byte* p) const {
  ::operator delete[](p, std::align_val_t{kCacheLine});
}

BlockStore::Buffer BlockStore::allocate(std::size_t bytes) {
  return Buffer(static_cast<std::byte*>(
      ::operator new[](std::max<std::size_t>(bytes, 1), std::align_val_t{kCacheLine})));
}

BlockStore::BlockStore(const Grid& grid, std::vector<ColumnSpec> columns,
                       const StoreCapacity& capacity)
    : columns_(std::move(columns)), capacity_(capacity) {
  if (capacity_.blocks == 0 || capacity_.active_voxels == 0) {
    throw std::invalid_argument("block store: capacities must be at least one block and one voxel");
  }
  // Both tables' gathers take signed 32-bit offsets: at most 2^27 index entries (four per
  // block) and 2^31 number entries (two per active voxel).
  if (capacity_.blocks >= (std::size_t{1} << 25) ||
      capacity_.active_voxels >= (std::size_t{1} << 30)) {
    throw std::invalid_argument("block store: capacity beyond 2^25 blocks or 2^30 active voxels");
  }
  const std::size_t blocks = capacity_.blocks, active = capacity_.active_voxels;

  // Persistent columns: each starts on a cache line, shifted by one more line than the last, so
  // a voxel's values in different columns do not share a cache set.
  std::size_t offset = 0, frame_bytes = 0;
  block_offset_.assign(columns_.size(), 0);
  std::vector<std::size_t> frame_offset(columns_.size(), 0);
  for (std::size_t c = 0; c < columns_.size(); ++c) {
    const ColumnSpec& spec = columns_[c];
    if (spec.reset_value.size() != spec.element_bytes || spec.element_bytes == 0) {
      throw std::invalid_argument("block store: column '" + spec.name +
                                  "' has a reset value of the wrong size");
    }
    if (spec.lifetime == Lifetime::persistent) {
      has_persistent_ = true;
      offset = round_up(offset, kCacheLine) + kCacheLine;
      block_offset_[c] = offset;
      offset += spec.element_bytes * kVoxels;
    } else {
      frame_bytes = round_up(frame_bytes, kCacheLine) + kCacheLine;
      frame_offset[c] = frame_bytes;
      frame_bytes += spec.element_bytes * (active + 1);  // the spare element
    }
  }
  block_bytes_ = has_persistent_ ? round_up(offset, kCacheLine) + kCacheLine : 0;
  pool_ = allocate(blocks * block_bytes_);
  frame_arena_ = allocate(frame_bytes);
  frame_base_.assign(columns_.size(), nullptr);
  zero_reset_.assign(columns_.size(), false);
  for (std::size_t c = 0; c < columns_.size(); ++c) {
    const ColumnSpec& spec = columns_[c];
    zero_reset_[c] = std::all_of(spec.reset_value.begin(), spec.reset_value.end(),
                                 [](std::byte b) { return b == std::byte{0}; });
    if (spec.reset_on_touch && spec.lifetime == Lifetime::frame) touch_reset_.push_back(c);
  }
  for (std::size_t c = 0; c < columns_.size(); ++c) {
    if (columns_[c].lifetime == Lifetime::frame) {
      frame_base_[c] = frame_arena_.get() + frame_offset[c];
      fill(frame_base_[c], columns_[c], active + 1);
    } else {
      for (std::uint32_t b = 0; b < blocks; ++b) fill(block_column(b, c), columns_[c], kVoxels);
    }
  }

  if (blocks_per_axis(grid.n()) > (1u << kKeyBits)) {
    throw std::invalid_argument("block store: more than 1024 blocks per axis");
  }
  // The block index: direct up to 256^3 voxels (at most 4^3 tiles of 16^3 entries), else
  // hashed, at most a quarter full so that lookups mostly end at the home entry.
  direct_index_ = blocks_per_axis(grid.n()) <= (4u << kTileBits);
  std::size_t index_bytes = 0;
  if (direct_index_) {
    tiles_per_axis_ = (blocks_per_axis(grid.n()) + (1u << kTileBits) - 1) >> kTileBits;
    const std::size_t tiles = std::size_t{tiles_per_axis_} * tiles_per_axis_ * tiles_per_axis_;
    direct_blocks_.assign(tiles << (3 * kTileBits), kNone);
    index_bytes = direct_blocks_.size() * sizeof(std::uint32_t);
  } else {
    const std::size_t key_entries = std::max<std::size_t>(64, std::bit_ceil(4 * blocks));
    key_mask_ = static_cast<std::uint32_t>(key_entries - 1);
    key_shift_ = 32 - std::countr_zero(key_entries);
    block_entries_ = std::make_unique<std::uint64_t[]>(key_entries);
    std::fill_n(block_entries_.get(), key_entries, ~std::uint64_t{0});
    index_bytes = key_entries * sizeof(std::uint64_t);
  }

  free_.resize(blocks);
  for (std::size_t i = 0; i < blocks; ++i) free_[i] = static_cast<std::uint32_t>(blocks - 1 - i);
  free_count_ = blocks;
  coords_.assign(blocks, {0, 0, 0});
  live_ = std::make_unique<std::uint32_t[]>(blocks);
  live_pos_.assign(blocks, kNone);
  // One block more than the pool: touch_all's scratch block for dropped points, all of its
  // voxels active and numbered kNone, never listed as touched.
  active_mask_.assign(blocks + 1, 0);
  active_mask_[blocks] = ~Mask{0};
  // The numbers: a table of 64 per block (and the scratch block's, all kNone), or a hash table
  // in windows of a block's 64 entries, at most a quarter full (a window per block where that is
  // smaller: then no two slots share a home). Its entries start neither live nor holding a slot.
  const std::size_t direct_bytes = (blocks + 1) * kVoxels * sizeof(std::uint32_t);
  const std::size_t id_entries = std::max<std::size_t>(
      kVoxels,
      std::min(std::bit_ceil(4 * (active + 1)), std::bit_ceil(std::size_t{kVoxels} * blocks)));
  const std::size_t windows = id_entries / kVoxels;
  const std::size_t hashed_bytes = id_entries * sizeof(std::uint64_t) +
                                   windows * sizeof(std::uint64_t) +
                                   (windows + 1) * sizeof(std::uint32_t);
  direct_ids_ = capacity_.numbers == NumberLayout::direct ||
                (capacity_.numbers == NumberLayout::smallest && direct_bytes <= hashed_bytes);
  if (direct_ids_) {
    active_id_ = std::make_unique<std::uint32_t[]>((blocks + 1) * kVoxels);
    std::fill_n(active_id_.get() + blocks * kVoxels, kVoxels, kNone);
  } else {
    id_mask_ = static_cast<std::uint32_t>(id_entries - 1);
    id_table_ = std::make_unique<std::uint64_t[]>(id_entries);
    std::fill_n(id_table_.get(), id_entries, ~std::uint64_t{0});
    id_live_ = std::make_unique<std::uint64_t[]>(windows);
    std::fill_n(id_live_.get(), windows, 0);
    id_dirty_ = std::make_unique<std::uint32_t[]>(windows + 1);  // + 1: touch_all writes ahead
  }
  // One spare entry, written by touch_all for voxels already numbered.
  active_slot_ = std::make_unique<std::uint32_t[]>(active + 1);
  // One spare entry: touch_all writes the next entry unconditionally, then counts it only for
  // a block touched for the first time.
  touched_ = std::make_unique<std::uint32_t[]>(blocks + 1);

  // Per block: its persistent fields, mask, coordinates, and places in the free, live and
  // touched lists.
  reserved_bytes_ = blocks * (block_bytes_ + sizeof(Mask) + 3 * sizeof(std::uint32_t) +
                              4 * sizeof(std::uint32_t)) +
                    sizeof(Mask) +  // the scratch block
                    index_bytes + frame_bytes + (active + 1) * sizeof(std::uint32_t) +
                    (direct_ids_ ? direct_bytes : hashed_bytes);
}

bool BlockStore::vector_paths() {
#if defined(__AVX512F__) && defined(__AVX512CD__) && defined(__AVX512VL__)
  return true;
#else
  return false;
#endif
}

void BlockStore::reclaim() {
  ++reclaims_;
  for (std::size_t i = live_count_; i-- > 0;) {
    if (active_mask_[live_[i]] == 0) release(live_[i]);
  }
}

void BlockStore::make_room(std::size_t blocks) {
  if (needs_room(blocks)) reclaim();
}

std::uint32_t BlockStore::allocate_block(std::uint32_t bx, std::uint32_t by, std::uint32_t bz) {
  std::uint32_t b = kNone;
  if (direct_index_) {
    std::uint32_t& slot = direct_entry(bx, by, bz);
    if (slot != kNone) return slot;
    if (free_count_ == 0) return kNone;
    b = free_[--free_count_];
    slot = b;
  } else {
    const std::uint32_t key = block_key(bx, by, bz);
    // The index holds at most the pool's blocks, a quarter of its entries: a free entry exists.
    std::uint32_t p = index().home(key);
    for (; static_cast<std::uint32_t>(block_entries_[p]) != kNone; p = (p + 1) & key_mask_) {
      if (static_cast<std::uint32_t>(block_entries_[p]) == key) {
        return static_cast<std::uint32_t>(block_entries_[p] >> 32);
      }
    }
    if (free_count_ == 0) return kNone;
    b = free_[--free_count_];
    block_entries_[p] = std::uint64_t{b} << 32 | key;
  }
  coords_[b] = {bx, by, bz};
  live_pos_[b] = static_cast<std::uint32_t>(live_count_);
  live_[live_count_++] = b;
  return b;
}

void BlockStore::release(std::uint32_t block) {
  const auto [bx, by, bz] = coords_[block];
  if (direct_index_) {
    direct_entry(bx, by, bz) = kNone;
  } else {
    unindex(block_key(bx, by, bz));
  }
  const std::uint32_t pos = live_pos_[block];
  const std::uint32_t last = live_[--live_count_];
  live_[pos] = last;
  live_pos_[last] = pos;
  live_pos_[block] = kNone;
  free_[free_count_++] = block;
}

void BlockStore::unindex(std::uint32_t key) {
  const Index ix = index();
  std::uint32_t gap = ix.home(key);
  const auto key_at = [&](std::uint32_t p) {
    return static_cast<std::uint32_t>(block_entries_[p]);
  };
  while (key_at(gap) != key) gap = (gap + 1) & key_mask_;
  // Backward-shift deletion: each later entry of the run whose home lies at or before the gap
  // moves into it, so no lookup meets an empty entry before its key.
  for (std::uint32_t j = (gap + 1) & key_mask_; key_at(j) != kNone; j = (j + 1) & key_mask_) {
    const std::uint32_t from_home = (j - ix.home(key_at(j))) & key_mask_;
    if (from_home >= ((j - gap) & key_mask_)) {
      block_entries_[gap] = block_entries_[j];
      gap = j;
    }
  }
  block_entries_[gap] = ~std::uint64_t{0};
}

std::size_t BlockStore::touch_word(std::uint32_t block, Mask bits, std::uint32_t* out) {
  if (direct_ids_) return touch_word_direct(block, bits, out);
#if defined(__AVX512F__) && defined(__AVX512VL__)
  const Mask before = active_mask_[block];
  const Mask fresh = bits & ~before;
  const auto entering = static_cast<std::size_t>(std::popcount(fresh));
  if (entering > capacity_.active_voxels - active_count_) return touch_bits(block, bits, out);
  // The block's window: voxel l's home is entry l of it (a window never wraps the table), its
  // live bits one word.
  const std::uint32_t first = slot_of(block, 0);
  const std::uint32_t base = id_home(first);
  std::uint64_t* const window = id_table_.get() + base;
  const std::uint64_t live = id_live_[base / kVoxels];
  const __m512i lane = _mm512_setr_epi64(0, 1, 2, 3, 4, 5, 6, 7);
  const __m512i low = _mm512_set1_epi64(0xffffffff);
  // Eight voxels at a time, if every home decides: a seen voxel's holds its slot, a new
  // voxel's is not live. Otherwise one voxel at a time, probing.
  if ((fresh & live) != 0) return touch_bits(block, bits, out);
  for (int g = 0; g < kVoxels / 8; ++g) {
    const auto seen8 = static_cast<__mmask8>((bits & before) >> (8 * g));
    if (seen8 == 0) continue;
    const __m512i key = _mm512_and_si512(_mm512_loadu_si512(window + 8 * g), low);
    const __m512i slot = _mm512_add_epi64(_mm512_set1_epi64(first + 8 * g), lane);
    if (_mm512_mask_cmpneq_epi64_mask(seen8, key, slot) != 0) return touch_bits(block, bits, out);
  }
  auto next = static_cast<std::uint32_t>(active_count_);
  for (int g = 0; g < kVoxels / 8; ++g) {
    const auto all8 = static_cast<__mmask8>(bits >> (8 * g));
    if (all8 == 0) continue;
    const auto new8 = static_cast<__mmask8>(fresh >> (8 * g));
    __m512i id = _mm512_srli_epi64(_mm512_loadu_si512(window + 8 * g), 32);
    if (new8 != 0) {
      // The voxels entering get the next numbers in local order (expand: lane order), their
      // entries written at their homes, and their slots go to the end of the active set's slot
      // list (compress: lane order).
      const auto k = static_cast<std::uint32_t>(std::popcount(static_cast<unsigned>(new8)));
      const __m512i slot = _mm512_add_epi64(_mm512_set1_epi64(first + 8 * g), lane);
      id = _mm512_mask_expand_epi64(id, new8, _mm512_add_epi64(_mm512_set1_epi64(next), lane));
      _mm512_mask_storeu_epi64(window + 8 * g, new8,
                               _mm512_or_si512(slot, _mm512_slli_epi64(id, 32)));
      _mm256_mask_storeu_epi32(active_slot_.get() + next, static_cast<__mmask8>((1u << k) - 1u),
                               _mm512_cvtepi64_epi32(_mm512_maskz_compress_epi64(new8, slot)));
      next += k;
    }
    // Every voxel of the group, in local order: its number.
    const auto k = static_cast<std::uint32_t>(std::popcount(static_cast<unsigned>(all8)));
    _mm256_mask_storeu_epi32(out, static_cast<__mmask8>((1u << k) - 1u),
                             _mm512_cvtepi64_epi32(_mm512_maskz_compress_epi64(all8, id)));
    out += k;
  }
  if (live == 0 && fresh != 0) id_dirty_[id_dirty_count_++] = base / kVoxels;
  id_live_[base / kVoxels] = live | fresh;
  active_count_ = next;
  if (before == 0 && bits != 0) touched_[touched_count_++] = block;
  active_mask_[block] = before | bits;
  return 0;
#else
  return touch_bits(block, bits, out);
#endif
}

std::size_t BlockStore::touch_word_direct(std::uint32_t block, Mask bits, std::uint32_t* out) {
#if defined(__AVX512F__)
  const Mask before = active_mask_[block];
  const Mask fresh = bits & ~before;
  const auto entering = static_cast<std::size_t>(std::popcount(fresh));
  if (entering > capacity_.active_voxels - active_count_) return touch_bits(block, bits, out);
  std::uint32_t* ids = active_id_.get() + std::size_t{block} * kVoxels;
  const __m512i lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  auto next = static_cast<std::uint32_t>(active_count_);
  for (int q = 0; q < kVoxels / 16; ++q) {
    const auto all16 = static_cast<__mmask16>(bits >> (16 * q));
    if (all16 == 0) continue;
    const auto new16 = static_cast<__mmask16>(fresh >> (16 * q));
    // The voxels entering get the next numbers in local order (expand: lane order), and their
    // slots go to the end of the active set's slot list (compress: lane order).
    __m512i id = _mm512_loadu_si512(ids + 16 * q);
    if (new16 != 0) {
      const auto k = static_cast<std::uint32_t>(std::popcount(static_cast<unsigned>(new16)));
      id = _mm512_mask_expand_epi32(id, new16, _mm512_add_epi32(_mm512_set1_epi32(next), lane));
      _mm512_storeu_si512(ids + 16 * q, id);
      const __m512i slot = _mm512_add_epi32(
          _mm512_set1_epi32(static_cast<int>(slot_of(block, 16 * static_cast<std::uint32_t>(q)))),
          lane);
      _mm512_mask_storeu_epi32(active_slot_.get() + next, static_cast<__mmask16>((1u << k) - 1u),
                               _mm512_maskz_compress_epi32(new16, slot));
      next += k;
    }
    // Every voxel of the word, in local order: its number.
    const auto k = static_cast<std::uint32_t>(std::popcount(static_cast<unsigned>(all16)));
    _mm512_mask_storeu_epi32(out, static_cast<__mmask16>((1u << k) - 1u),
                             _mm512_maskz_compress_epi32(all16, id));
    out += k;
  }
  active_count_ = next;
  if (before == 0 && bits != 0) touched_[touched_count_++] = block;
  active_mask_[block] = before | bits;
  return 0;
#else
  return touch_bits(block, bits, out);
#endif
}

std::size_t BlockStore::touch_pairs_direct(std::uint32_t* slots, std::size_t n, bool drops) {
#if defined(__AVX512F__) && defined(__AVX512CD__)
  // As touch_pairs() numbers them (see there), a seen voxel's number gathered from its block's
  // table, a new voxel's written there.
  const std::size_t h = (n + 1) / 2;
  const std::size_t k_end = (n - h) / 8 * 8;
  if (k_end == 0) return 0;
  std::uint32_t* const ids = active_id_.get();
  Mask* const masks = active_mask_.data();
  auto active = static_cast<std::uint32_t>(active_count_);
  std::size_t touched = touched_count_;
  std::uint32_t* const slot_of_id = active_slot_.get();
  std::uint32_t* const touched_blocks = touched_.get();
  const std::uint32_t scratch_first = scratch_slot();
  alignas(64) std::uint32_t slot_at[16], id_at[16];
  for (std::size_t k = 0; k < k_end; k += 8) {
    prefetch_pairs(slots, k, h, k_end,
                   [&](std::uint32_t slot) { return ids + std::min(slot, scratch_first); });
    const PairGroup g = load_pairs(slots, k, h, drops, scratch_first, masks);

    __m512i id = _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), g.seen, g.slot, ids, 4);
    id = number_new(g, id, active);

    list_pairs(g, touched_blocks, touched, slot_of_id, active);
    if (g.fresh != 0) {
      _mm512_store_si512(slot_at, g.slot);
      _mm512_store_si512(id_at, id);
      for (unsigned f = g.fresh; f != 0; f &= f - 1) {
        const std::uint32_t slot = slot_at[std::countr_zero(f)];
        masks[block_of(slot)] |= Mask{1} << local_of(slot);
        ids[slot] = id_at[std::countr_zero(f)];
      }
    }
    active += g.entering;
    store_pairs(id, slots, k, h);
  }
  active_count_ = active;
  touched_count_ = touched;
  return k_end;
#else
  (void)slots;
  (void)n;
  (void)drops;
  return 0;
#endif
}

std::size_t BlockStore::touch_pairs(std::uint32_t* slots, std::size_t n, bool drops) {
#if defined(__AVX512F__) && defined(__AVX512CD__)
  // Sixteen entries in touch_run's order (entry k, entry h + k, entry k + 1, ...), each step a
  // voxel's number as the entries one at a time would give it:
  //  - a voxel already active before the group (its block's mask, gathered) keeps its number;
  //  - the first entry of a voxel new to the active set takes the next number, in lane order;
  //  - a later entry of that voxel in the group takes the first one's number (conflict
  //    detection finds it);
  //  - a block is listed as touched at the first entry of the group that falls into it, if its
  //    mask was empty.
  // Only the new voxels change the tables: their blocks' masks and their numbers' entries are
  // written one by one (few per group, and several may share a block), their slots appended to
  // the slot list. A seen voxel's number is gathered from its home entry, and probed for where
  // the home holds another slot.
  const std::size_t h = (n + 1) / 2;
  const std::size_t k_end = (n - h) / 8 * 8;
  if (k_end == 0) return 0;
  Mask* const masks = active_mask_.data();
  std::uint64_t* const table = id_table_.get();
  // The live bits and their list in locals: stores through the tables (64-bit words, as the
  // counter is) would otherwise reload the counter after each.
  std::uint64_t* const live = id_live_.get();
  std::uint32_t* const dirty = id_dirty_.get();
  std::size_t dirty_count = id_dirty_count_;
  std::uint32_t* const slot_of_id = active_slot_.get();
  std::uint32_t* const touched_blocks = touched_.get();
  auto active = static_cast<std::uint32_t>(active_count_);
  std::size_t touched = touched_count_;
  const std::uint32_t scratch_first = scratch_slot();
  const __m512i scratch = _mm512_set1_epi32(static_cast<int>(scratch_first));
  const __m512i local_mask = _mm512_set1_epi32(kVoxels - 1);
  const __m512i one = _mm512_set1_epi64(1);
  const __m512i window_mix = _mm512_set1_epi32(static_cast<int>(kWindowMix));
  const __m512i id_mask = _mm512_set1_epi32(static_cast<int>(id_mask_));
  const __m512i none = _mm512_set1_epi32(-1);
  alignas(64) std::uint32_t slot_at[16], id_at[16];
  for (std::size_t k = 0; k < k_end; k += 8) {
    // Every home lies inside the table.
    prefetch_pairs(slots, k, h, k_end, [&](std::uint32_t slot) { return table + id_home(slot); });
    const PairGroup g = load_pairs(slots, k, h, drops, scratch_first, masks);

    const __m512i home = _mm512_and_si512(
        _mm512_or_si512(_mm512_mullo_epi32(_mm512_andnot_si512(local_mask, g.slot), window_mix), g.local),
        id_mask);
    // A g.seen voxel'g.slot number from its home entry (or probed for, where the home holds another).
    const __mmask16 dropped = drops ? _mm512_cmpeq_epi32_mask(g.slot, scratch) : __mmask16{0};
    const auto looked = static_cast<__mmask16>(g.seen & ~dropped);
    const __m512i e_lo =
        _mm512_mask_i32gather_epi64(_mm512_setzero_si512(), static_cast<__mmask8>(looked),
                                    _mm512_castsi512_si256(home), table, 8);
    const __m512i e_hi =
        _mm512_mask_i32gather_epi64(_mm512_setzero_si512(), static_cast<__mmask8>(looked >> 8),
                                    _mm512_extracti64x4_epi64(home, 1), table, 8);
    const __m512i key = _mm512_inserti64x4(_mm512_castsi256_si512(_mm512_cvtepi64_epi32(e_lo)),
                                           _mm512_cvtepi64_epi32(e_hi), 1);
    const __m512i held = _mm512_inserti64x4(
        _mm512_castsi256_si512(_mm512_cvtepi64_epi32(_mm512_srli_epi64(e_lo, 32))),
        _mm512_cvtepi64_epi32(_mm512_srli_epi64(e_hi, 32)), 1);
    const __mmask16 holds = _mm512_cmpeq_epi32_mask(key, g.slot);
    __m512i id = _mm512_mask_mov_epi32(none, looked, held);
    auto far = static_cast<__mmask16>(looked & ~holds);
    if (far != 0) {
      // Mostly the entry after the home holds it.
      const __m512i next = _mm512_and_si512(_mm512_add_epi32(home, _mm512_set1_epi32(1)), id_mask);
      const __m512i n_lo =
          _mm512_mask_i32gather_epi64(_mm512_setzero_si512(), static_cast<__mmask8>(far),
                                      _mm512_castsi512_si256(next), table, 8);
      const __m512i n_hi =
          _mm512_mask_i32gather_epi64(_mm512_setzero_si512(), static_cast<__mmask8>(far >> 8),
                                      _mm512_extracti64x4_epi64(next, 1), table, 8);
      const __m512i next_key = _mm512_inserti64x4(
          _mm512_castsi256_si512(_mm512_cvtepi64_epi32(n_lo)), _mm512_cvtepi64_epi32(n_hi), 1);
      const __m512i next_held = _mm512_inserti64x4(
          _mm512_castsi256_si512(_mm512_cvtepi64_epi32(_mm512_srli_epi64(n_lo, 32))),
          _mm512_cvtepi64_epi32(_mm512_srli_epi64(n_hi, 32)), 1);
      const __mmask16 next_holds = _mm512_mask_cmpeq_epi32_mask(far, next_key, g.slot);
      id = _mm512_mask_mov_epi32(id, next_holds, next_held);
      far = static_cast<__mmask16>(far & ~next_holds);
    }
    if (far != 0) {
      _mm512_store_si512(slot_at, g.slot);
      _mm512_store_si512(id_at, id);
      for (unsigned f = far; f != 0; f &= f - 1)
        id_at[std::countr_zero(f)] = number_of(slot_at[std::countr_zero(f)]);
      id = _mm512_load_si512(id_at);
    }
    id = number_new(g, id, active);

    list_pairs(g, touched_blocks, touched, slot_of_id, active);
    if (g.fresh != 0) {
      // A new voxel'g.slot home is free unless live, or an earlier new voxel of the group has the
      // same home.
      const __m512i word_at = _mm512_srli_epi32(home, 6);
      const __m512i w_lo =
          _mm512_mask_i32gather_epi64(_mm512_setzero_si512(), static_cast<__mmask8>(g.fresh),
                                      _mm512_castsi512_si256(word_at), live, 8);
      const __m512i w_hi =
          _mm512_mask_i32gather_epi64(_mm512_setzero_si512(), static_cast<__mmask8>(g.fresh >> 8),
                                      _mm512_extracti64x4_epi64(word_at, 1), live, 8);
      const __m512i bit_at = _mm512_and_si512(home, _mm512_set1_epi32(63));
      const auto taken = static_cast<__mmask16>(
          _mm512_test_epi64_mask(
              w_lo, _mm512_sllv_epi64(one, _mm512_cvtepu32_epi64(_mm512_castsi512_si256(bit_at)))) |
          static_cast<unsigned>(_mm512_test_epi64_mask(
              w_hi,
              _mm512_sllv_epi64(one, _mm512_cvtepu32_epi64(_mm512_extracti64x4_epi64(bit_at, 1)))))
              << 8);
      const __mmask16 shared = _mm512_mask_test_epi32_mask(
          g.fresh, _mm512_conflict_epi32(home), _mm512_set1_epi32(static_cast<int>(g.fresh)));
      auto at_home = static_cast<unsigned>(g.fresh & ~taken & ~shared);
      alignas(64) std::uint32_t home_at[16];
      _mm512_store_si512(slot_at, g.slot);
      _mm512_store_si512(id_at, id);
      _mm512_store_si512(home_at, home);
      // In lane order, which is number order, each new voxel'g.slot entry placed as the scalar
      // numbering would place it: at its home, or probed for. A probe may end at a later
      // voxel'g.slot home, which that voxel then probes past.
      for (unsigned f = g.fresh; f != 0; f &= f - 1) {
        const int l = std::countr_zero(f);
        const std::uint32_t slot = slot_at[l];
        const std::uint32_t number = id_at[l];
        masks[block_of(slot)] |= Mask{1} << local_of(slot);
        std::uint32_t p = home_at[l];
        if ((at_home >> l & 1u) == 0) [[unlikely]] {
          p = free_entry(slot);
          at_home &= ~static_cast<unsigned>(
              _mm512_cmpeq_epi32_mask(home, _mm512_set1_epi32(static_cast<int>(p))));
        }
        table[p] = id_entry(slot, number);
        const std::uint64_t word = live[p >> 6];
        dirty[dirty_count] = p >> 6;
        dirty_count += word == 0;
        live[p >> 6] = word | std::uint64_t{1} << (p & 63);
      }
    }
    active += g.entering;
    store_pairs(id, slots, k, h);
  }
  active_count_ = active;
  touched_count_ = touched;
  id_dirty_count_ = dirty_count;
  return k_end;
#else
  (void)slots;
  (void)n;
  (void)drops;
  return 0;
#endif
}

void BlockStore::reset_frame() {
  // Blocks stay allocated: the next cycle of a static cell hits the same blocks again, and
  // blocks without persistent fields are reclaimed when the pool runs dry (allocate_block).
  for (std::size_t i = 0; i < touched_count_; ++i) active_mask_[touched_[i]] = 0;
  touched_count_ = 0;
  for (std::size_t i = 0; i < id_dirty_count_; ++i) id_live_[id_dirty_[i]] = 0;
  id_dirty_count_ = 0;
  active_count_ = 0;
}

}  // namespace sc
