// Voxel storage that follows occupied space.
//
// Persistent fields live in fixed-size blocks (4^3 voxels, structure of arrays) taken from a pool
// sized at build and found through a two-level index, so memory grows with occupied space, not
// with n^3. Frame fields live in the *active set*: the voxels a cycle touched, numbered in the
// order they were first touched, each frame field one dense array over those numbers. A block
// keeps, per voxel, that number (valid while the voxel's bit in the block's active mask is set).
//
// Why frame fields are dense and not per block: a depth camera's surface fills a few voxels of
// each block (7.8 % of a 4^3 block on the benchmark cloud), so per-block frame columns put every
// voxel's value on its own cache line; dense arrays over the active set keep an aggregator's
// state in cache while points arrive, make finalize and processors linear passes, and make the
// frame reset O(touched blocks): clearing their masks.
#pragma once

#include <algorithm>
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "sensorclouds/core/field_type.hpp"
#include "sensorclouds/core/grid.hpp"

namespace sc {

enum class Lifetime : std::uint8_t {
  frame,       // defined on the voxels the cycle touched; elsewhere it reads as its reset value
  persistent,  // kept across cycles, per block
};

/// One column: a field or an aggregator's intermediate state.
struct ColumnSpec {
  std::string name;
  std::size_t element_bytes = 0;
  std::size_t element_align = 1;
  Lifetime lifetime = Lifetime::frame;
  std::vector<std::byte> reset_value;  // element_bytes bytes: a voxel's value when nothing set it
  // Frame columns only: set to the reset value when a voxel enters the active set (an
  // aggregator's state, which its updates read), rather than left to whoever writes it.
  bool reset_on_touch = false;
};

struct StoreCapacity {
  std::size_t blocks = 8192;           // blocks of 4^3 voxels in the pool
  std::size_t active_voxels = 131072;  // voxels one cycle may touch
};

class BlockStore {
 public:
  static constexpr int kEdgeBits = 2;
  static constexpr int kEdge = 1 << kEdgeBits;
  static constexpr int kVoxels = kEdge * kEdge * kEdge;  // 64: a block's active mask is one word
  static constexpr int kSuperBits = 4;                   // index upper level: 16^3 blocks per entry
  static constexpr std::uint32_t kNone = 0xffffffffu;

  using Mask = std::uint64_t;

  /// A voxel's slot: its block and its index inside the block, in one 32-bit word.
  static constexpr std::uint32_t slot_of(std::uint32_t block, std::uint32_t local) {
    return block * kVoxels + local;
  }
  static constexpr std::uint32_t block_of(std::uint32_t slot) { return slot / kVoxels; }
  /// Blocks along each axis of a grid of n voxels per axis.
  static constexpr std::uint32_t blocks_per_axis(int n) {
    return static_cast<std::uint32_t>(n + kEdge - 1) >> kEdgeBits;
  }
  static constexpr std::uint32_t local_of(std::uint32_t slot) { return slot % kVoxels; }

  BlockStore(const Grid& grid, std::vector<ColumnSpec> columns, const StoreCapacity& capacity);
  BlockStore(const BlockStore&) = delete;
  BlockStore& operator=(const BlockStore&) = delete;

  // --- columns ------------------------------------------------------------------------------
  std::size_t column_count() const { return columns_.size(); }
  const ColumnSpec& column_spec(std::size_t c) const { return columns_[c]; }
  bool is_frame(std::size_t c) const { return columns_[c].lifetime == Lifetime::frame; }
  bool has_persistent_columns() const { return has_persistent_; }
  std::size_t block_capacity() const { return capacity_.blocks; }
  std::size_t active_capacity() const { return capacity_.active_voxels; }
  std::size_t block_bytes() const { return block_bytes_; }

  /// A frame column: one element per active voxel, indexed by its number, and a spare one at
  /// active_capacity() (where loops without a branch per point put what dropped points write).
  std::byte* frame_column(std::size_t c) { return frame_base_[c]; }
  const std::byte* frame_column(std::size_t c) const { return frame_base_[c]; }
  /// A persistent column of one block: kVoxels elements, indexed by the local voxel index.
  std::byte* block_column(std::uint32_t block, std::size_t c) {
    return pool_.get() + block * block_bytes_ + block_offset_[c];
  }
  const std::byte* block_column(std::uint32_t block, std::size_t c) const {
    return pool_.get() + block * block_bytes_ + block_offset_[c];
  }
  /// Address of column c's element for active voxel `id`, whatever the column's lifetime.
  std::byte* element(std::size_t c, std::uint32_t id) {
    if (is_frame(c)) return frame_base_[c] + id * columns_[c].element_bytes;
    const std::uint32_t s = active_slot_[id];
    return block_column(block_of(s), c) + local_of(s) * columns_[c].element_bytes;
  }

  // --- blocks -------------------------------------------------------------------------------
  /// The block at block coordinates (bx, by, bz), allocated on first use; kNone when full.
  std::uint32_t find_or_allocate(std::uint32_t bx, std::uint32_t by, std::uint32_t bz) {
    const std::uint32_t b = find(bx, by, bz);
    return b != kNone ? b : allocate_block(bx, by, bz);
  }
  /// Before allocating up to `blocks` blocks: without persistent fields, a block not active this
  /// cycle holds nothing, so when the pool runs short such blocks go back to it. O(live blocks),
  /// and only when the pool is short. Call it where no allocated block awaits its first touch.
  void make_room(std::size_t blocks);
  /// Whether make_room(blocks) would hand blocks back to the pool (invalidating the numbers of
  /// blocks found but not yet touched this cycle).
  bool needs_room(std::size_t blocks) const {
    const bool short_of_blocks = free_count_ < blocks;
    const bool short_of_supers =
        super_free_count_ < blocks && super_free_.size() < super_of_.size();
    return (short_of_blocks || short_of_supers) && !has_persistent_;
  }
  /// The block at those coordinates, or kNone (never allocates; safe to call from several
  /// threads while nothing allocates).
  std::uint32_t find(std::uint32_t bx, std::uint32_t by, std::uint32_t bz) const {
    return index().find(bx, by, bz);
  }
  /// The index as plain pointers, for loops that look up many blocks: the compiler cannot tell
  /// the tables from the uint32 arrays such a loop writes, and would reload them per voxel.
  struct Index {
    const std::uint32_t* super_of;
    const std::uint32_t* super_blocks;
    std::uint32_t super_dim;
    std::uint32_t find(std::uint32_t bx, std::uint32_t by, std::uint32_t bz) const {
      // Both levels at signed 32-bit offsets, so that a loop of lookups vectorises into gathers
      // of 16: the upper level has at most (4096 / 64)^3 entries, the lower fewer than 2^31 (see
      // the constructor). The lower level is loaded whether or not the superblock exists
      // (table 0 always does).
      const auto upper = static_cast<std::int32_t>(
          ((bz >> kSuperBits) * super_dim + (by >> kSuperBits)) * super_dim + (bx >> kSuperBits));
      const std::uint32_t s = super_of[upper];
      const std::uint32_t table = s == kNone ? 0 : s;
      const auto at =
          static_cast<std::int32_t>((table << (3 * kSuperBits)) | sub_index(bx, by, bz));
      const std::uint32_t b = super_blocks[at];
      return s == kNone ? kNone : b;
    }
  };
  Index index() const { return {super_of_.data(), super_blocks_.data(), super_dim_}; }
  std::array<std::uint32_t, 3> block_coords(std::uint32_t block) const { return coords_[block]; }
  std::span<const std::uint32_t> live_blocks() const { return {live_.get(), live_count_}; }

  // --- the active set ----------------------------------------------------------------------
  /// Marks a voxel of a block active and returns its number in the active set; kNone when the
  /// active set is full.
  std::uint32_t touch(std::uint32_t block, std::uint32_t local) {
    std::uint32_t id;
    touch_bits(block, Mask{1} << local, &id);
    return id;
  }
  /// touch() for the voxels of one block whose bits are set, in increasing local order: their
  /// numbers go to out[0, popcount(bits)) (kNone once the active set is full). Returns how
  /// many got none.
  std::size_t touch_bits(std::uint32_t block, Mask bits, std::uint32_t* out) {
    const Mask before = active_mask_[block];
    Mask mask = before;  // in a register while the block's voxels are numbered
    std::uint32_t* ids = active_id_.get() + std::size_t{block} * kVoxels;
    std::size_t full = 0;
    for (; bits != 0; bits &= bits - 1) {
      const auto local = static_cast<std::uint32_t>(std::countr_zero(bits));
      const Mask bit = Mask{1} << local;
      std::uint32_t id;
      if ((mask & bit) != 0) {
        id = ids[local];
      } else if (active_count_ == capacity_.active_voxels) {
        id = kNone;
        ++full;
      } else {
        id = static_cast<std::uint32_t>(active_count_++);
        ids[local] = id;
        active_slot_[id] = slot_of(block, local);
        mask |= bit;
      }
      *out++ = id;
    }
    // Listed once, when its first voxel entered (not when a full active set turned all away).
    if (before == 0 && mask != 0) touched_[touched_count_++] = block;
    active_mask_[block] = mask;
    return full;
  }
  /// touch_bits() for a word that may hold most of a block's voxels (a ray traversal's): the
  /// numbers are the same; where the CPU has AVX-512 and the active set has room, 16 voxels at
  /// a time.
  std::size_t touch_word(std::uint32_t block, Mask bits, std::uint32_t* out);
  /// touch() for one group of at most kTouchGroup voxels: slots[k] (or kNone) becomes the
  /// voxel's active number. The caller checked the active set has room for all of them.
  ///
  /// The group's two halves are numbered in turns (entry 0, entry h, entry 1, entry h + 1, ...):
  /// consecutive points mostly fall into one block, and numbering them in a row chains each on
  /// the block's mask stored by the one before; two interleaved runs make two chains the core
  /// overlaps. The numbers are first-touch order in that interleaved order, the same for any
  /// caller that cuts a frame into groups at the same places.
  static constexpr std::size_t kTouchGroup = 1024;
  static constexpr std::size_t kTouchAhead = 16;
  void touch_all(std::uint32_t* slots, std::size_t n) {
    if (any_none(slots, n)) {
      touch_run<true>(slots, n);
    } else {
      touch_run<false>(slots, n);
    }
  }
  /// Whether any of v[0, n) is kNone (the largest value: a maximum that vectorises).
  static bool any_none(const std::uint32_t* v, std::size_t n) {
    std::uint32_t top = 0;
    for (std::size_t k = 0; k < n; ++k) top = std::max(top, v[k]);
    return top == kNone;
  }
  bool is_active(std::uint32_t block, std::uint32_t local) const {
    return (active_mask_[block] >> local & 1u) != 0;
  }
  /// The number of an active voxel (only meaningful when is_active()).
  std::uint32_t active_id(std::uint32_t block, std::uint32_t local) const {
    return active_id_[std::size_t{block} * kVoxels + local];
  }
  std::size_t active_count() const { return active_count_; }
  /// Slot (block, local) of each active voxel, in the order they were first touched.
  std::span<const std::uint32_t> active_slots() const {
    return {active_slot_.get(), active_count_};
  }
  std::span<const std::uint32_t> touched_blocks() const { return {touched_.get(), touched_count_}; }
  Mask active_mask(std::uint32_t block) const { return active_mask_[block]; }
  VoxelIndex voxel_of_slot(std::uint32_t slot) const {
    const auto c = coords_[block_of(slot)];
    const std::uint32_t l = local_of(slot), m = kEdge - 1;
    return {static_cast<std::int32_t>((c[0] << kEdgeBits) + (l & m)),
            static_cast<std::int32_t>((c[1] << kEdgeBits) + ((l >> kEdgeBits) & m)),
            static_cast<std::int32_t>((c[2] << kEdgeBits) + (l >> (2 * kEdgeBits)))};
  }

  /// Sets the reset-on-touch columns of the voxels numbered from `first` on (those that entered
  /// the active set since the count was `first`) to their reset values: contiguous ranges,
  /// written while the voxels' values are about to be updated anyway.
  void reset_entered(std::size_t first) {
    if (first >= active_count_) return;
    for (const std::size_t c : touch_reset_) {
      const ColumnSpec& spec = columns_[c];
      std::byte* const begin = frame_base_[c] + first * spec.element_bytes;
      const std::size_t bytes = (active_count_ - first) * spec.element_bytes;
      if (zero_reset_[c]) {
        std::memset(begin, 0, bytes);
      } else {
        for (std::size_t o = 0; o < bytes; o += spec.element_bytes)
          std::memcpy(begin + o, spec.reset_value.data(), spec.element_bytes);
      }
    }
  }

  /// Empties the active set, so every frame field reads as reset. O(touched blocks).
  void reset_frame();

  /// Bytes this store holds (pool, active set, index), all reserved at construction.
  std::size_t reserved_bytes() const { return reserved_bytes_; }

 private:
  std::uint32_t super_index(std::uint32_t bx, std::uint32_t by, std::uint32_t bz) const {
    return ((bz >> kSuperBits) * super_dim_ + (by >> kSuperBits)) * super_dim_ + (bx >> kSuperBits);
  }
  static std::uint32_t sub_index(std::uint32_t bx, std::uint32_t by, std::uint32_t bz) {
    constexpr std::uint32_t m = (1u << kSuperBits) - 1;
    return (((bz & m) << kSuperBits | (by & m)) << kSuperBits) | (bx & m);
  }
  std::uint32_t allocate_block(std::uint32_t bx, std::uint32_t by, std::uint32_t bz);
  // The first slot of touch_all's scratch block (the one after the pool), where dropped points
  // (kNone, above every slot) are numbered.
  std::uint32_t scratch_slot() const {
    return slot_of(static_cast<std::uint32_t>(capacity_.blocks), 0);
  }

  // touch_all(); kDrops: some slots are kNone.
  template <bool kDrops>
  void touch_run(std::uint32_t* slots, std::size_t n) {
    const std::size_t h = (n + 1) / 2;
    // The first pairs (entry k, entry h + k) 16 entries at a time where the CPU allows, the rest
    // one entry at a time: the same numbers either way.
    const std::size_t k0 = touch_pairs(slots, n, kDrops);
    // Counters in locals: stored through the tables' pointers they would be reloaded per voxel.
    std::size_t active = active_count_, touched = touched_count_;
    Mask* masks = active_mask_.data();
    std::uint32_t* ids = active_id_.get();
    std::uint32_t* slot_of_id = active_slot_.get();
    std::uint32_t* touched_blocks = touched_.get();
    const std::uint32_t scratch = scratch_slot();
    const std::size_t spare_id = capacity_.active_voxels;
    const auto step = [&](std::size_t k, std::size_t end) {
      // The id table is large and visited out of order: fetch a few voxels ahead (a prefetch
      // never faults, so the look-ahead needs no bounds check beyond the array's).
      if (k + kTouchAhead < end) __builtin_prefetch(ids + slots[k + kTouchAhead], 1);
      // A dropped point (kNone) goes to the scratch block: every voxel of it seen, each
      // numbered kNone, so it changes nothing and comes out kNone, without a branch (a camera's
      // invalid pixels follow no pattern).
      const std::uint32_t slot = kDrops ? std::min(slots[k], scratch) : slots[k];
      const std::uint32_t block = block_of(slot);
      const Mask bit = Mask{1} << local_of(slot);
      const Mask mask = masks[block];
      const bool seen = (mask & bit) != 0;
      // Selected by a mask, not a branch: whether a voxel was seen follows no pattern.
      const std::uint32_t keep = 0u - static_cast<std::uint32_t>(seen);
      const std::uint32_t id = (ids[slot] & keep) | (static_cast<std::uint32_t>(active) & ~keep);
      touched_blocks[touched] = block;
      touched += mask == 0;
      masks[block] = mask | bit;
      ids[slot] = id;
      // A seen voxel's entry holds its slot already (a dropped point's would be out of range):
      // with drops, it writes the spare entry instead.
      slot_of_id[kDrops && seen ? spare_id : id] = slot;
      active += !seen;
      slots[k] = id;
    };
    for (std::size_t k = k0; k < h; ++k) {
      step(k, h);
      if (h + k < n) step(h + k, n);
    }
    active_count_ = active;
    touched_count_ = touched;
  }
  /// touch_run()'s pairs k < k0 (the returned k0, a multiple of 8 with h + k0 <= n), numbered
  /// in the same order, 16 entries at a time with AVX-512 (0 without it).
  std::size_t touch_pairs(std::uint32_t* slots, std::size_t n, bool drops);
  void release(std::uint32_t block);
  void reclaim();

  struct AlignedDelete {
    void operator()(std::byte* p) const;
  };
  using Buffer = std::unique_ptr<std::byte[], AlignedDelete>;
  static Buffer allocate(std::size_t bytes);

  std::vector<ColumnSpec> columns_;
  StoreCapacity capacity_;
  bool has_persistent_ = false;
  std::size_t reserved_bytes_ = 0;

  // Persistent columns, per block.
  std::vector<std::size_t> block_offset_;
  std::size_t block_bytes_ = 0;
  Buffer pool_;
  // Frame columns, over the active set.
  Buffer frame_arena_;
  std::vector<std::byte*> frame_base_;
  std::vector<std::size_t> touch_reset_;  // the reset-on-touch columns
  std::vector<bool> zero_reset_;          // per column: its reset value is all zero bytes

  // Two-level index: per superblock, a table of 16^3 block ids.
  std::uint32_t super_dim_ = 0;
  std::vector<std::uint32_t> super_of_;
  std::vector<std::uint32_t> super_blocks_;
  std::vector<std::uint32_t> super_live_;
  std::vector<std::uint32_t> super_free_;
  std::size_t super_free_count_ = 0;

  std::vector<std::uint32_t> free_;  // a stack: lowest ids first
  std::size_t free_count_ = 0;
  std::vector<std::array<std::uint32_t, 3>> coords_;
  std::vector<std::uint32_t> super_slot_of_block_;
  std::unique_ptr<std::uint32_t[]> live_;
  std::vector<std::uint32_t> live_pos_;
  std::size_t live_count_ = 0;

  // The active set.
  std::vector<Mask> active_mask_;
  std::unique_ptr<std::uint32_t[]> active_id_;  // per block voxel: its number while active
  std::unique_ptr<std::uint32_t[]> active_slot_;
  std::size_t active_count_ = 0;
  std::unique_ptr<std::uint32_t[]> touched_;
  std::size_t touched_count_ = 0;
};

/// Calls f(local) for every set bit of a block mask, in increasing order.
template <class F>
inline void for_each_voxel(BlockStore::Mask mask, F&& f) {
  while (mask != 0) {
    f(static_cast<std::uint32_t>(std::countr_zero(mask)));
    mask &= mask - 1;
  }
}

}  // namespace sc
