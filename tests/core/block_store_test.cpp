// BlockStore's batched numberings against its voxel-at-a-time numbering on the same sequence of
// touches: touch_word (a word of a block, 16 voxels at a time where the CPU allows) against
// touch_bits, and touch_all (a group of points, 16 at a time where the CPU allows) against
// touch() called entry by entry in touch_all's documented order.
#include "sensorclouds/core/block_store.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace {

std::vector<sc::ColumnSpec> one_column() {
  sc::ColumnSpec c;
  c.name = "value";
  c.element_bytes = 4;
  c.element_align = 4;
  c.reset_value.assign(4, std::byte{0});
  return {c};
}

void expect_same_active_set(const sc::BlockStore& a, const sc::BlockStore& b) {
  ASSERT_EQ(a.active_count(), b.active_count());
  const auto sa = a.active_slots(), sb = b.active_slots();
  EXPECT_TRUE(std::equal(sa.begin(), sa.end(), sb.begin()));
  const auto ta = a.touched_blocks(), tb = b.touched_blocks();
  ASSERT_EQ(ta.size(), tb.size());
  EXPECT_TRUE(std::equal(ta.begin(), ta.end(), tb.begin()));
  for (const std::uint32_t block : ta) {
    EXPECT_EQ(a.active_mask(block), b.active_mask(block));
    for (std::uint32_t local = 0; local < 64; ++local) {
      if (a.is_active(block, local)) {
        EXPECT_EQ(a.active_id(block, local), b.active_id(block, local));
      }
    }
  }
}

// Words with every density: single voxels (as a hit), sparse and nearly full ones, some
// overlapping voxels already active.
void run(std::size_t active_capacity, std::uint64_t seed) {
  const sc::Grid grid(sc::GridConfig{64, 0.1, sc::Origin::corner()});
  sc::BlockStore by_word(grid, one_column(), {4096, active_capacity});
  sc::BlockStore by_voxel(grid, one_column(), {4096, active_capacity});
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::uint32_t> coord(0, 15), local(0, 63);
  for (int cycle = 0; cycle < 3; ++cycle) {
    std::size_t full_word = 0, full_voxel = 0, numbered = 0;
    for (int step = 0; step < 400; ++step) {
      const std::uint32_t bx = coord(rng), by = coord(rng), bz = coord(rng);
      const std::uint32_t b1 = by_word.find_or_allocate(bx, by, bz);
      const std::uint32_t b2 = by_voxel.find_or_allocate(bx, by, bz);
      ASSERT_EQ(b1, b2);
      if (step % 3 == 0) {
        const std::uint32_t l = local(rng);
        ASSERT_EQ(by_word.touch(b1, l), by_voxel.touch(b2, l));
        continue;
      }
      std::uint64_t bits = rng();
      if (step % 3 == 1) bits &= rng() & rng();  // sparse
      if (step % 7 == 0) bits |= rng() | rng();  // nearly full
      std::uint32_t out1[64], out2[64];
      full_word += by_word.touch_word(b1, bits, out1);
      full_voxel += by_voxel.touch_bits(b2, bits, out2);
      const int k = std::popcount(bits);
      for (int i = 0; i < k; ++i) ASSERT_EQ(out1[i], out2[i]) << "entry " << i << " of " << k;
      numbered += static_cast<std::size_t>(k);
    }
    EXPECT_EQ(full_word, full_voxel);
    expect_same_active_set(by_word, by_voxel);
    if (active_capacity < 4096) {
      EXPECT_GT(full_word, 0u);  // the active set ran full: numbers kNone from then on
    } else {
      EXPECT_GT(numbered, 5000u);
    }
    by_word.reset_frame();
    by_voxel.reset_frame();
  }
}

TEST(BlockStore, TouchWordNumbersVoxelsAsTouchBitsDoes) {
  run(1 << 16, 1);
}

TEST(BlockStore, TouchWordNumbersVoxelsAsTouchBitsDoesWhenTheActiveSetRunsFull) {
  run(1000, 2);
}

// Groups as an inserter's points make them: runs of points in one voxel, neighbours in one
// block, jumps, dropped points (kNone) in some groups, every length from 1 to a full group.
void run_groups(bool with_drops, std::uint64_t seed) {
  const sc::Grid grid(sc::GridConfig{64, 0.1, sc::Origin::corner()});
  sc::BlockStore batched(grid, one_column(), {4096, 1 << 16});
  sc::BlockStore reference(grid, one_column(), {4096, 1 << 16});
  std::mt19937_64 rng(seed);
  std::uniform_int_distribution<std::uint32_t> coord(0, 15), local(0, 63), pick(0, 99);
  std::size_t repeats = 0, drops = 0, numbered = 0;
  for (int cycle = 0; cycle < 4; ++cycle) {
    for (int group = 0; group < 40; ++group) {
      const std::size_t n = group == 0 ? sc::BlockStore::kTouchGroup : 1 + rng() % 1024;
      std::vector<std::uint32_t> slots(n);
      std::uint32_t block = 0, voxel = 0;
      for (std::size_t k = 0; k < n; ++k) {
        const std::uint32_t r = pick(rng);
        if (k == 0 || r < 10) {  // a jump: another block, maybe new this cycle
          const std::uint32_t bx = coord(rng), by = coord(rng), bz = coord(rng);
          block = batched.find_or_allocate(bx, by, bz);
          ASSERT_EQ(block, reference.find_or_allocate(bx, by, bz));
          voxel = local(rng);
        } else if (r < 45) {  // a neighbour in the block
          voxel = local(rng);
        }  // else the same voxel again
        slots[k] = sc::BlockStore::slot_of(block, voxel);
        if (with_drops && pick(rng) < 8) slots[k] = sc::BlockStore::kNone;
        repeats += k > 0 && slots[k] == slots[k - 1];
        drops += slots[k] == sc::BlockStore::kNone;
      }
      // The reference: entry 0, entry h, entry 1, entry h + 1, ...
      const std::size_t h = (n + 1) / 2;
      std::vector<std::uint32_t> expected(n);
      for (std::size_t i = 0; i < h; ++i) {
        for (const std::size_t k : {i, h + i}) {
          if (k >= n) continue;
          expected[k] = slots[k] == sc::BlockStore::kNone
                            ? sc::BlockStore::kNone
                            : reference.touch(sc::BlockStore::block_of(slots[k]),
                                              sc::BlockStore::local_of(slots[k]));
        }
      }
      batched.touch_all(slots.data(), n);
      for (std::size_t k = 0; k < n; ++k)
        ASSERT_EQ(slots[k], expected[k]) << "entry " << k << " of " << n;
      numbered += n;
    }
    expect_same_active_set(batched, reference);
    batched.reset_frame();
    reference.reset_frame();
  }
  EXPECT_GT(repeats, numbered / 3);  // most entries repeat the voxel before them
  EXPECT_EQ(drops > 0, with_drops);
}

TEST(BlockStore, TouchAllNumbersPointsAsTouchDoes) {
  run_groups(false, 3);
}

TEST(BlockStore, TouchAllNumbersPointsAsTouchDoesWithDroppedPoints) {
  run_groups(true, 4);
}

}  // namespace
