// Voxel storage that follows occupied space.
//
// Persistent fields live in fixed-size blocks (4^3 voxels, structure of arrays) taken from a pool
// sized at build and found through an index over block coordinates, so memory grows with
// occupied space, not with n^3. Frame fields live in the *active set*: the voxels a cycle
// touched, numbered in the order they were first touched, each frame field one dense array over
// those numbers. A voxel's number is kept while the voxel's bit in its block's active mask is
// set.
//
// Two layouts for each, chosen at build. The index: grids of up to 256^3 voxels directly (an
// entry per block position: at most 1 MiB), larger ones by hash. The numbers: a table of 64 per
// block, or a hash table over slots, whichever reserves less for the capacities asked. The
// direct layouts never probe; the hashed ones cost a few bytes per block or per active voxel
// whatever the blocks' fill. That matters for a sparse surface at fine resolution, which fills
// 1-2 voxels of a block: there, a table of 64 numbers per block, or a table entry per block
// position of a 41 m hall, costs hundreds of bytes per occupied voxel.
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
#include <utility>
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

/// How the active set keeps each voxel's number: a table of 64 per block (direct: no probing,
/// 256 bytes per block), or a hash table of slots (a few bytes per active voxel, whatever the
/// blocks' fill). By default the one that reserves less memory for the capacities asked: a
/// dense region (a ray traversal's free space, a coarse grid) gets the direct table, a sparse
/// surface at fine resolution the hashed one.
enum class NumberLayout : std::uint8_t { smallest, direct, hashed };

struct StoreCapacity {
  std::size_t blocks = 8192;           // blocks of 4^3 voxels in the pool
  std::size_t active_voxels = 131072;  // voxels one cycle may touch
  NumberLayout numbers = NumberLayout::smallest;
};

class BlockStore {
 public:
  static constexpr int kEdgeBits = 2;
  static constexpr int kEdge = 1 << kEdgeBits;
  static constexpr int kVoxels = kEdge * kEdge * kEdge;  // 64: a block's active mask is one word
  static constexpr std::uint32_t kNone = 0xffffffffu;
  static constexpr int kTileBits = 4;  // the direct index's tiles: 16^3 block positions
  // The index's key: block coordinates, 10 bits each (at most 4096 / 4 blocks per axis).
  static constexpr int kKeyBits = 10;
  static constexpr std::uint32_t block_key(std::uint32_t bx, std::uint32_t by, std::uint32_t bz) {
    return bx | by << kKeyBits | bz << (2 * kKeyBits);
  }
  // Fibonacci hashing: the key times 2^32 / golden ratio, its top bits the home entry.
  static constexpr std::uint32_t kKeyMix = 0x9e3779b1u;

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
  /// Frame column c as values of T (T must be the column's element type).
  template <class T>
  const T* frame_values(std::size_t c) const {
    return reinterpret_cast<const T*>(frame_base_[c]);
  }
  /// A persistent column of one block: kVoxels elements, indexed by the local voxel index.
  std::byte* block_column(std::uint32_t block, std::size_t c) {
    return pool_.get() + block * block_bytes_ + block_offset_[c];
  }
  const std::byte* block_column(std::uint32_t block, std::size_t c) const {
    return pool_.get() + block * block_bytes_ + block_offset_[c];
  }
  /// Address of column c's element for active voxel `id`, whatever the column's lifetime.
  std::byte* element(std::size_t c, std::uint32_t id) {
    return const_cast<std::byte*>(std::as_const(*this).element(c, id));
  }
  const std::byte* element(std::size_t c, std::uint32_t id) const {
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
  bool needs_room(std::size_t blocks) const { return free_count_ < blocks && !has_persistent_; }
  /// Which of the numbering's vector paths this build compiled: touch_all's pairs and
  /// touch_word with AVX-512 (F, CD, VL), else their scalar paths only (for tests to say which
  /// paths they compared).
  static bool vector_paths();
  /// How often make_room() handed blocks back to the pool, since the build.
  std::uint64_t reclaims() const { return reclaims_; }
  /// The block at those coordinates, or kNone (never allocates; safe to call from several
  /// threads while nothing allocates).
  std::uint32_t find(std::uint32_t bx, std::uint32_t by, std::uint32_t bz) const {
    return direct_index_ ? direct_index().find(bx, by, bz) : index().find(bx, by, bz);
  }
  /// find_near()'s answer for a block whose entry lies further from its home position.
  static constexpr std::uint32_t kFar = kNone - 1;
  /// The index as plain pointers, for loops that look up many blocks: the compiler cannot tell
  /// the tables from the uint32 arrays such a loop writes, and would reload them per voxel.
  ///
  /// Open addressing with linear probing over packed block coordinates (10 bits each: n <= 4096),
  /// at most a quarter full.
  struct Index {
    static constexpr bool kMayBeFar = true;  // find_near() may answer kFar
    const std::uint64_t* entries;  // a key in the low word, its block in the high word
    std::uint32_t mask;            // entries - 1
    int shift;                     // 32 - log2(entries)
    std::uint32_t home(std::uint32_t key) const { return (key * kKeyMix) >> shift; }
    /// The block, kNone when absent, or kFar when neither the home entry nor the one after it
    /// decides: without a branch, so that a loop of lookups vectorises into gathers (the table
    /// has fewer than 2^31 entries: signed 32-bit offsets).
    std::uint32_t find_near(std::uint32_t bx, std::uint32_t by, std::uint32_t bz) const {
      const std::uint32_t key = block_key(bx, by, bz);
      const auto h0 = static_cast<std::int32_t>(home(key));
      const auto h1 = static_cast<std::int32_t>((static_cast<std::uint32_t>(h0) + 1) & mask);
      const std::uint64_t e0 = entries[h0], e1 = entries[h1];
      const auto k0 = static_cast<std::uint32_t>(e0), k1 = static_cast<std::uint32_t>(e1);
      const auto b0 = static_cast<std::uint32_t>(e0 >> 32),
                 b1 = static_cast<std::uint32_t>(e1 >> 32);
      // Linear probing leaves no empty entry between a key's home and the key.
      const std::uint32_t other = k0 == kNone || k1 == kNone ? kNone : kFar;
      return k0 == key ? b0 : k1 == key ? b1 : other;
    }
    std::uint32_t find(std::uint32_t bx, std::uint32_t by, std::uint32_t bz) const {
      const std::uint32_t key = block_key(bx, by, bz);
      for (std::uint32_t p = home(key);; p = (p + 1) & mask) {
        const auto k = static_cast<std::uint32_t>(entries[p]);
        if (k == key) return static_cast<std::uint32_t>(entries[p] >> 32);
        if (k == kNone) return kNone;
      }
    }
  };
  /// The hashed index (grids of more than 256^3 voxels).
  Index index() const { return {block_entries_.get(), key_mask_, key_shift_}; }
  /// Grids of up to 256^3 voxels are indexed directly instead: one table entry per block
  /// position (at most 64^3, 1 MiB), found without probing. The table is laid out in tiles of
  /// 16^3 block positions, so that blocks near each other in space share its pages and lines.
  bool has_direct_index() const { return direct_index_; }
  struct DirectIndex {
    static constexpr bool kMayBeFar = false;
    const std::uint32_t* blocks;
    std::uint32_t tiles_per_axis;
    std::uint32_t find_near(std::uint32_t bx, std::uint32_t by, std::uint32_t bz) const {
      return find(bx, by, bz);
    }
    /// The block, or kNone. A signed 32-bit offset (at most 2^18 entries), so that a loop of
    /// lookups vectorises into gathers of 16.
    std::uint32_t find(std::uint32_t bx, std::uint32_t by, std::uint32_t bz) const {
      return blocks[static_cast<std::int32_t>(entry(tiles_per_axis, bx, by, bz))];
    }
    static std::uint32_t entry(std::uint32_t tiles_per_axis, std::uint32_t bx, std::uint32_t by,
                               std::uint32_t bz) {
      constexpr std::uint32_t m = (1u << kTileBits) - 1;
      const std::uint32_t tile =
          ((bz >> kTileBits) * tiles_per_axis + (by >> kTileBits)) * tiles_per_axis +
          (bx >> kTileBits);
      // Inside a tile, a cache line of 16 entries holds 4 x 2 x 2 block positions.
      const std::uint32_t sub = (bx & 3) | (by & 1) << 2 | (bz & 1) << 3 | (bx & m & ~3u) << 2 |
                                (by & m & ~1u) << 5 | (bz & m & ~1u) << 8;
      return tile << (3 * kTileBits) | sub;
    }
  };
  DirectIndex direct_index() const { return {direct_blocks_.data(), tiles_per_axis_}; }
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
    std::size_t full = 0;
    for (; bits != 0; bits &= bits - 1) {
      const auto local = static_cast<std::uint32_t>(std::countr_zero(bits));
      const Mask bit = Mask{1} << local;
      const std::uint32_t slot = slot_of(block, local);
      std::uint32_t id;
      if ((mask & bit) != 0) {
        id = number_of(slot);
      } else if (active_count_ == capacity_.active_voxels) {
        id = kNone;
        ++full;
      } else {
        id = static_cast<std::uint32_t>(active_count_);
        if (direct_ids_) {
          active_id_[slot] = id;
        } else {
          enter(slot, id);
        }
        active_slot_[id] = slot;
        ++active_count_;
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
    const bool drops = any_none(slots, n);
    if (direct_ids_) {
      drops ? touch_run<true, true>(slots, n) : touch_run<false, true>(slots, n);
    } else {
      drops ? touch_run<true, false>(slots, n) : touch_run<false, false>(slots, n);
    }
  }
  /// Whether the numbers are kept in a table per block (NumberLayout::direct).
  bool direct_numbers() const { return direct_ids_; }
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
    return number_of(slot_of(block, local));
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
  std::uint32_t& direct_entry(std::uint32_t bx, std::uint32_t by, std::uint32_t bz) {
    return direct_blocks_[DirectIndex::entry(tiles_per_axis_, bx, by, bz)];
  }
  std::uint32_t allocate_block(std::uint32_t bx, std::uint32_t by, std::uint32_t bz);
  // The hashed index's entry of a key removed.
  void unindex(std::uint32_t key);
  // The first slot of touch_all's scratch block (the one after the pool), where dropped points
  // (kNone, above every slot) are numbered.
  std::uint32_t scratch_slot() const {
    return slot_of(static_cast<std::uint32_t>(capacity_.blocks), 0);
  }

  // --- the numbers' table: slot -> number, open addressing with linear probing ------------
  // An entry holds a slot in its low word and a number in its high word. A bit per entry says
  // it was written this cycle (live); reset_frame() clears the words of those bits that were
  // set, so the entries themselves need no clearing. A voxel entering takes the first entry
  // from its home on that is not live or holds its slot (an entry of an earlier cycle). An
  // active voxel's entry is then the first holding its slot from its home on: the entries
  // before it were live, of other slots, when it was written, and stay so for the cycle.
  //
  // A slot's home is its local index inside its block's window of 64 entries (one word of live
  // bits); a block's window is the block times an odd number, modulo the windows, so the blocks
  // numbered below the window count (a dense region's, or all of a small pool's) never share.
  static constexpr std::uint32_t kWindowMix = 0x9e3779b1u;
  std::uint32_t id_home(std::uint32_t slot) const {
    constexpr std::uint32_t local = kVoxels - 1;
    return ((slot & ~local) * kWindowMix | (slot & local)) & id_mask_;
  }
  static std::uint64_t id_entry(std::uint32_t slot, std::uint32_t id) {
    return std::uint64_t{id} << 32 | slot;
  }
  bool is_live(std::uint32_t p) const { return (id_live_[p >> 6] >> (p & 63) & 1u) != 0; }
  // Marks entry p written this cycle.
  void set_live(std::uint32_t p) {
    const std::uint64_t word = id_live_[p >> 6];
    if (word == 0) id_dirty_[id_dirty_count_++] = p >> 6;
    id_live_[p >> 6] = word | std::uint64_t{1} << (p & 63);
  }
  // The entry of an active voxel (for another slot: its home, after a whole turn of the table).
  std::uint32_t entry_of(std::uint32_t slot) const {
    std::uint32_t p = id_home(slot);
    for (std::uint32_t turn = 0; turn <= id_mask_; ++turn, p = (p + 1) & id_mask_) {
      if (static_cast<std::uint32_t>(id_table_[p]) == slot) return p;
    }
    return p;
  }
  // The number of an active voxel; kNone for a slot the table does not hold.
  std::uint32_t number_of(std::uint32_t slot) const {
    if (direct_ids_) return active_id_[slot];
    const std::uint64_t e = id_table_[entry_of(slot)];
    return static_cast<std::uint32_t>(e) == slot ? static_cast<std::uint32_t>(e >> 32) : kNone;
  }
  // The entry a voxel entering the active set takes (fewer than half the entries are live).
  std::uint32_t free_entry(std::uint32_t slot) const {
    std::uint32_t p = id_home(slot);
    for (std::uint32_t turn = 0; turn < id_mask_; ++turn, p = (p + 1) & id_mask_) {
      if (!is_live(p) || static_cast<std::uint32_t>(id_table_[p]) == slot) break;
    }
    return p;
  }
  // Numbers a voxel entering the active set: its entry written and marked live, its slot listed.
  void enter(std::uint32_t slot, std::uint32_t id) {
    const std::uint32_t p = free_entry(slot);
    id_table_[p] = id_entry(slot, id);
    set_live(p);
  }

  // touch_all(); kDrops: some slots are kNone; kDirect: the numbers in a table per block.
  template <bool kDrops, bool kDirect>
  void touch_run(std::uint32_t* slots, std::size_t n) {
    const std::size_t h = (n + 1) / 2;
    // The first pairs (entry k, entry h + k) 16 entries at a time where the CPU allows, the rest
    // one entry at a time: the same numbers either way.
    const std::size_t k0 =
        kDirect ? touch_pairs_direct(slots, n, kDrops) : touch_pairs(slots, n, kDrops);
    // Counters in locals: stored through the tables' pointers they would be reloaded per voxel.
    std::size_t active = active_count_, touched = touched_count_;
    Mask* masks = active_mask_.data();
    std::uint64_t* table = id_table_.get();
    std::uint32_t* slot_of_id = active_slot_.get();
    std::uint32_t* touched_blocks = touched_.get();
    const std::uint32_t scratch = scratch_slot();
    const std::size_t spare_id = capacity_.active_voxels;
    std::uint64_t* live = id_live_.get();
    std::uint32_t* dirty = id_dirty_.get();
    std::size_t dirty_count = id_dirty_count_;
    std::uint32_t* ids = active_id_.get();
    // The direct table: a voxel's number at its slot.
    const auto step_direct = [&](std::size_t k, std::size_t end) {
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
    // The hashed table.
    const auto step_hashed = [&](std::size_t k, std::size_t end) {
      // The table is large and visited out of order: fetch a few voxels ahead (a prefetch never
      // faults, and every home lies inside the table).
      if (k + kTouchAhead < end) __builtin_prefetch(table + id_home(slots[k + kTouchAhead]), 1);
      // A dropped point (kNone) goes to the scratch block: every voxel of it seen, so it changes
      // nothing and comes out kNone, without a branch (a camera's invalid pixels follow no
      // pattern).
      const std::uint32_t slot = kDrops ? std::min(slots[k], scratch) : slots[k];
      const bool drop = kDrops && slot == scratch;
      const std::uint32_t block = block_of(slot);
      const Mask bit = Mask{1} << local_of(slot);
      const Mask mask = masks[block];
      const bool seen = (mask & bit) != 0;
      // Mostly the home entry decides: it holds a seen voxel's number, or is free for a new
      // one. Selected by masks, not branches: whether a voxel was seen follows no pattern.
      std::uint32_t p = id_home(slot);
      std::uint64_t e = table[p];
      const auto key = static_cast<std::uint32_t>(e);
      if (seen ? key != slot && !drop : is_live(p) && key != slot) [[unlikely]] {
        p = seen ? entry_of(slot) : free_entry(slot);
        e = table[p];
      }
      const std::uint32_t id = drop   ? kNone
                               : seen ? static_cast<std::uint32_t>(e >> 32)
                                      : static_cast<std::uint32_t>(active);
      touched_blocks[touched] = block;
      touched += mask == 0;
      masks[block] = mask | bit;
      table[p] = seen ? e : id_entry(slot, id);
      const std::uint64_t word = live[p >> 6];
      dirty[dirty_count] = p >> 6;
      dirty_count += !seen && word == 0;
      live[p >> 6] = word | (seen ? 0 : std::uint64_t{1} << (p & 63));
      // A seen voxel's entry holds its slot already (a dropped point's would be out of range):
      // with drops, it writes the spare entry instead.
      slot_of_id[kDrops && seen ? spare_id : id] = slot;
      active += !seen;
      slots[k] = id;
    };
    const auto step = [&](std::size_t k, std::size_t end) {
      if constexpr (kDirect) {
        step_direct(k, end);
      } else {
        step_hashed(k, end);
      }
    };
    for (std::size_t k = k0; k < h; ++k) {
      step(k, h);
      if (h + k < n) step(h + k, n);
    }
    active_count_ = active;
    touched_count_ = touched;
    id_dirty_count_ = dirty_count;
  }
  /// touch_run()'s pairs k < k0 (the returned k0, a multiple of 8 with h + k0 <= n), numbered
  /// in the same order, 16 entries at a time with AVX-512 (0 without it).
  std::size_t touch_pairs(std::uint32_t* slots, std::size_t n, bool drops);
  std::size_t touch_pairs_direct(std::uint32_t* slots, std::size_t n, bool drops);
  std::size_t touch_word_direct(std::uint32_t block, Mask bits, std::uint32_t* out);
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
  std::uint64_t reclaims_ = 0;

  // Persistent columns, per block.
  std::vector<std::size_t> block_offset_;
  std::size_t block_bytes_ = 0;
  Buffer pool_;
  // Frame columns, over the active set.
  Buffer frame_arena_;
  std::vector<std::byte*> frame_base_;
  std::vector<std::size_t> touch_reset_;  // the reset-on-touch columns
  std::vector<bool> zero_reset_;          // per column: its reset value is all zero bytes

  // The hashed block index (see Index).
  std::unique_ptr<std::uint64_t[]> block_entries_;
  // The direct index: a block id (or kNone) per block position, in tiles of 16^3.
  bool direct_index_ = false;
  std::uint32_t tiles_per_axis_ = 0;
  std::vector<std::uint32_t> direct_blocks_;
  std::uint32_t key_mask_ = 0;
  int key_shift_ = 0;

  std::vector<std::uint32_t> free_;  // a stack: lowest ids first
  std::size_t free_count_ = 0;
  std::vector<std::array<std::uint32_t, 3>> coords_;
  std::unique_ptr<std::uint32_t[]> live_;
  std::vector<std::uint32_t> live_pos_;
  std::size_t live_count_ = 0;

  // The active set.
  std::vector<Mask> active_mask_;
  bool direct_ids_ = false;
  std::unique_ptr<std::uint32_t[]> active_id_;  // direct: per block voxel, its number while active
  std::unique_ptr<std::uint64_t[]> id_table_;   // hashed: the numbers' table (see id_home)
  std::uint32_t id_mask_ = 0;                   // its entries - 1
  std::unique_ptr<std::uint64_t[]> id_live_;    // a bit per entry: written this cycle
  std::unique_ptr<std::uint32_t[]> id_dirty_;   // the words of id_live_ not zero
  std::size_t id_dirty_count_ = 0;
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
