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
  if (capacity_.blocks >= (std::size_t{1} << 25) ||
      capacity_.active_voxels >= (std::size_t{1} << 31)) {
    throw std::invalid_argument("block store: capacity beyond 2^25 blocks or 2^31 active voxels");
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

  super_dim_ = (blocks_per_axis(grid.n()) + (1u << kSuperBits) - 1) >> kSuperBits;
  const std::size_t supers = std::size_t{super_dim_} * super_dim_ * super_dim_;
  // Superblock tables are 16 KiB each: bound them by the blocks they could hold at 1/64 fill.
  // With fewer than 2^25 blocks that is fewer than 2^19 tables, 2^31 entries: Index::find's
  // signed 32-bit offsets hold.
  const std::size_t super_capacity = std::min(supers, std::max<std::size_t>(64, blocks / 64));
  super_of_.assign(supers, kNone);
  super_blocks_.assign(super_capacity << (3 * kSuperBits), kNone);
  super_live_.assign(super_capacity, 0);
  super_free_.resize(super_capacity);
  for (std::size_t i = 0; i < super_capacity; ++i)
    super_free_[i] = static_cast<std::uint32_t>(super_capacity - 1 - i);
  super_free_count_ = super_capacity;

  free_.resize(blocks);
  for (std::size_t i = 0; i < blocks; ++i) free_[i] = static_cast<std::uint32_t>(blocks - 1 - i);
  free_count_ = blocks;
  coords_.assign(blocks, {0, 0, 0});
  super_slot_of_block_.assign(blocks, kNone);
  live_ = std::make_unique<std::uint32_t[]>(blocks);
  live_pos_.assign(blocks, kNone);
  // One block more than the pool: touch_all's scratch block for dropped points, all of its
  // voxels active and numbered kNone, never listed as touched.
  active_mask_.assign(blocks + 1, 0);
  active_mask_[blocks] = ~Mask{0};
  active_id_ = std::make_unique<std::uint32_t[]>((blocks + 1) * kVoxels);
  std::fill_n(active_id_.get() + blocks * kVoxels, kVoxels, kNone);
  // One spare entry, written by touch_all for voxels already numbered.
  active_slot_ = std::make_unique<std::uint32_t[]>(active + 1);
  // One spare entry: touch_all writes the next entry unconditionally, then counts it only for
  // a block touched for the first time.
  touched_ = std::make_unique<std::uint32_t[]>(blocks + 1);

  reserved_bytes_ = blocks * (block_bytes_ + kVoxels * sizeof(std::uint32_t) + sizeof(Mask) +
                              3 * sizeof(std::uint32_t) + 5 * sizeof(std::uint32_t)) +
                    kVoxels * sizeof(std::uint32_t) + sizeof(Mask) +  // the scratch block
                    frame_bytes + (active + 1) * sizeof(std::uint32_t) +
                    super_of_.size() * sizeof(std::uint32_t) +
                    super_blocks_.size() * sizeof(std::uint32_t) +
                    super_capacity * 2 * sizeof(std::uint32_t);
}

void BlockStore::reclaim() {
  for (std::size_t i = live_count_; i-- > 0;) {
    if (active_mask_[live_[i]] == 0) release(live_[i]);
  }
}

void BlockStore::make_room(std::size_t blocks) {
  if (needs_room(blocks)) reclaim();
}

std::uint32_t BlockStore::allocate_block(std::uint32_t bx, std::uint32_t by, std::uint32_t bz) {
  std::uint32_t& s = super_of_[super_index(bx, by, bz)];
  if (s == kNone) {
    if (super_free_count_ == 0 || free_count_ == 0) return kNone;
    s = super_free_[--super_free_count_];
  }
  std::uint32_t& slot = super_blocks_[(std::size_t{s} << (3 * kSuperBits)) + sub_index(bx, by, bz)];
  if (slot != kNone) return slot;
  if (free_count_ == 0) return kNone;
  const std::uint32_t b = free_[--free_count_];
  slot = b;
  ++super_live_[s];
  super_slot_of_block_[b] = s;
  coords_[b] = {bx, by, bz};
  live_pos_[b] = static_cast<std::uint32_t>(live_count_);
  live_[live_count_++] = b;
  return b;
}

void BlockStore::release(std::uint32_t block) {
  const auto [bx, by, bz] = coords_[block];
  const std::uint32_t s = super_slot_of_block_[block];
  super_blocks_[(std::size_t{s} << (3 * kSuperBits)) + sub_index(bx, by, bz)] = kNone;
  if (--super_live_[s] == 0) {
    super_of_[super_index(bx, by, bz)] = kNone;
    super_free_[super_free_count_++] = s;
  }
  const std::uint32_t pos = live_pos_[block];
  const std::uint32_t last = live_[--live_count_];
  live_[pos] = last;
  live_pos_[last] = pos;
  live_pos_[block] = kNone;
  super_slot_of_block_[block] = kNone;
  free_[free_count_++] = block;
}

std::size_t BlockStore::touch_word(std::uint32_t block, Mask bits, std::uint32_t* out) {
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
  // Only the new voxels change the tables: their blocks' masks and their id-table entries are
  // written one by one (few per group, and several may share a block), their slots appended to
  // the slot list.
  const std::size_t h = (n + 1) / 2;
  const std::size_t k_end = (n - h) / 8 * 8;
  if (k_end == 0) return 0;
  Mask* const masks = active_mask_.data();
  std::uint32_t* const ids = active_id_.get();
  std::uint32_t* const slot_of_id = active_slot_.get();
  std::uint32_t* const touched_blocks = touched_.get();
  auto active = static_cast<std::uint32_t>(active_count_);
  std::size_t touched = touched_count_;
  const std::uint32_t scratch_first = scratch_slot();
  const __m512i scratch = _mm512_set1_epi32(static_cast<int>(scratch_first));
  const __m512i weave = _mm512_setr_epi32(0, 16, 1, 17, 2, 18, 3, 19, 4, 20, 5, 21, 6, 22, 7, 23);
  const __m512i unweave = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 1, 3, 5, 7, 9, 11, 13, 15);
  const __m512i lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
  const __m512i local_mask = _mm512_set1_epi32(kVoxels - 1);
  const __m512i one = _mm512_set1_epi64(1);
  alignas(64) std::uint32_t slot_at[16], id_at[16];
  constexpr std::size_t kPairsAhead = 32;
  for (std::size_t k = 0; k < k_end; k += 8) {
    // The id table is large and visited out of order: the entries a few groups ahead fetched
    // (a prefetch never faults; entries past the group are other slots or out of range).
    if (k + kPairsAhead + 8 <= k_end) {
      for (const std::size_t e :
           {k + kPairsAhead, k + kPairsAhead + 7, h + k + kPairsAhead, h + k + kPairsAhead + 7}) {
        __builtin_prefetch(ids + std::min(slots[e], scratch_first), 1);
      }
    }
    const __m512i a =
        _mm512_castsi256_si512(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(slots + k)));
    const __m512i b =
        _mm512_castsi256_si512(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(slots + h + k)));
    __m512i s = _mm512_permutex2var_epi32(a, weave, b);
    // A dropped point (kNone) counts as a voxel of the scratch block: seen, numbered kNone.
    if (drops) s = _mm512_min_epu32(s, scratch);
    const __m512i block = _mm512_srli_epi32(s, 3 * kEdgeBits);  // slot / kVoxels
    const __m512i local = _mm512_and_si512(s, local_mask);
    const __m256i block_lo = _mm512_castsi512_si256(block);
    const __m256i block_hi = _mm512_extracti64x4_epi64(block, 1);
    const __m512i mask_lo = _mm512_i32gather_epi64(block_lo, masks, 8);
    const __m512i mask_hi = _mm512_i32gather_epi64(block_hi, masks, 8);
    const __m512i bit_lo =
        _mm512_sllv_epi64(one, _mm512_cvtepu32_epi64(_mm512_castsi512_si256(local)));
    const __m512i bit_hi =
        _mm512_sllv_epi64(one, _mm512_cvtepu32_epi64(_mm512_extracti64x4_epi64(local, 1)));
    const auto seen =
        static_cast<__mmask16>(_mm512_test_epi64_mask(mask_lo, bit_lo) |
                               static_cast<unsigned>(_mm512_test_epi64_mask(mask_hi, bit_hi)) << 8);
    const auto empty = static_cast<__mmask16>(
        _mm512_testn_epi64_mask(mask_lo, mask_lo) |
        static_cast<unsigned>(_mm512_testn_epi64_mask(mask_hi, mask_hi)) << 8);
    const __m512i same_slot = _mm512_conflict_epi32(s);
    const __mmask16 repeat = _mm512_test_epi32_mask(same_slot, same_slot);
    const __m512i same_block = _mm512_conflict_epi32(block);
    const __mmask16 first_in_block = _mm512_testn_epi32_mask(same_block, same_block);
    const auto fresh = static_cast<__mmask16>(~seen & ~repeat);
    const auto entering = static_cast<std::uint32_t>(std::popcount(static_cast<unsigned>(fresh)));

    __m512i id = _mm512_mask_i32gather_epi32(_mm512_setzero_si512(), seen, s, ids, 4);
    id = _mm512_mask_expand_epi32(
        id, fresh, _mm512_add_epi32(_mm512_set1_epi32(static_cast<int>(active)), lane));
    const auto repeat_of_fresh = static_cast<__mmask16>(repeat & ~seen);
    if (repeat_of_fresh != 0) {
      // The lowest earlier lane with the same slot: 31 - lzcnt(c & -c).
      const __m512i lowest =
          _mm512_and_si512(same_slot, _mm512_sub_epi32(_mm512_setzero_si512(), same_slot));
      const __m512i first = _mm512_sub_epi32(_mm512_set1_epi32(31), _mm512_lzcnt_epi32(lowest));
      id = _mm512_mask_permutexvar_epi32(id, repeat_of_fresh, first, id);
    }

    const auto listed = static_cast<__mmask16>(empty & first_in_block);
    const auto entered = static_cast<std::uint32_t>(std::popcount(static_cast<unsigned>(listed)));
    _mm512_mask_storeu_epi32(touched_blocks + touched, static_cast<__mmask16>((1u << entered) - 1u),
                             _mm512_maskz_compress_epi32(listed, block));
    touched += entered;
    _mm512_mask_storeu_epi32(slot_of_id + active, static_cast<__mmask16>((1u << entering) - 1u),
                             _mm512_maskz_compress_epi32(fresh, s));
    if (fresh != 0) {
      _mm512_store_si512(slot_at, s);
      _mm512_store_si512(id_at, id);
      for (unsigned f = fresh; f != 0; f &= f - 1) {
        const std::uint32_t slot = slot_at[std::countr_zero(f)];
        masks[block_of(slot)] |= Mask{1} << local_of(slot);
        ids[slot] = id_at[std::countr_zero(f)];
      }
    }
    active += entering;
    const __m512i out = _mm512_permutexvar_epi32(unweave, id);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(slots + k), _mm512_castsi512_si256(out));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(slots + h + k),
                        _mm512_extracti64x4_epi64(out, 1));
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

void BlockStore::reset_frame() {
  // Blocks stay allocated: the next cycle of a static cell hits the same blocks again, and
  // blocks without persistent fields are reclaimed when the pool runs dry (allocate_block).
  for (std::size_t i = 0; i < touched_count_; ++i) active_mask_[touched_[i]] = 0;
  touched_count_ = 0;
  active_count_ = 0;
}

}  // namespace sc
