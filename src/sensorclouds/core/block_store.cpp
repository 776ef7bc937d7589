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

void BlockStore::reset_frame() {
  // Blocks stay allocated: the next cycle of a static cell hits the same blocks again, and
  // blocks without persistent fields are reclaimed when the pool runs dry (allocate_block).
  for (std::size_t i = 0; i < touched_count_; ++i) active_mask_[touched_[i]] = 0;
  touched_count_ = 0;
  active_count_ = 0;
}

}  // namespace sc
