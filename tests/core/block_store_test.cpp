// BlockStore's batched numberings against its voxel-at-a-time numbering on the same sequence of
// touches: touch_word (a word of a block, 16 voxels at a time where the CPU allows) against
// touch_bits, and touch_all (a group of points, 16 at a time where the CPU allows) against
// touch() called entry by entry in touch_all's documented order. And all of them, and the block
// index, against plain maps.
#include "sensorclouds/core/block_store.hpp"

#include <gtest/gtest.h>

#include <array>
#include <bit>
#include <map>
#include <random>
#include <set>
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
void run(std::size_t active_capacity, std::uint64_t seed, sc::NumberLayout layout) {
  const sc::Grid grid(sc::GridConfig{64, 0.1, sc::Origin::corner()});
  sc::BlockStore by_word(grid, one_column(), {4096, active_capacity, layout});
  sc::BlockStore by_voxel(grid, one_column(), {4096, active_capacity, layout});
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

// Every test of the numbering runs on both layouts of the numbers.
class BlockStoreNumbers : public ::testing::TestWithParam<sc::NumberLayout> {};

// Which paths the comparisons below ran: this build's vector paths against the scalar
// touch()/touch_bits(), or the scalar paths of both (a build without AVX-512).
void record_paths() {
  ::testing::Test::RecordProperty(
      "compared", sc::BlockStore::vector_paths()
                      ? "touch_all and touch_word with AVX-512 against touch and touch_bits"
                      : "touch_all and touch_word (scalar: no AVX-512 in this build) against "
                        "touch and touch_bits");
}

TEST_P(BlockStoreNumbers, TouchWordNumbersVoxelsAsTouchBitsDoes) {
  record_paths();
  run(1 << 16, 1, GetParam());
}

TEST_P(BlockStoreNumbers, TouchWordNumbersVoxelsAsTouchBitsDoesWhenTheActiveSetRunsFull) {
  run(1000, 2, GetParam());
}

// Groups as an inserter's points make them: runs of points in one voxel, neighbours in one
// block, jumps, dropped points (kNone) in some groups, every length from 1 to a full group.
void run_groups(bool with_drops, std::uint64_t seed, sc::NumberLayout layout) {
  const sc::Grid grid(sc::GridConfig{64, 0.1, sc::Origin::corner()});
  sc::BlockStore batched(grid, one_column(), {4096, 1 << 16, layout});
  sc::BlockStore reference(grid, one_column(), {4096, 1 << 16, layout});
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

TEST_P(BlockStoreNumbers, TouchAllNumbersPointsAsTouchDoes) {
  record_paths();
  run_groups(false, 3, GetParam());
}

TEST_P(BlockStoreNumbers, TouchAllNumbersPointsAsTouchDoesWithDroppedPoints) {
  run_groups(true, 4, GetParam());
}

// The active numbers against a plain map, over cycles, until the active set is full and past
// it. Every way of numbering is mixed in one cycle: one voxel, a block's bits, a word, groups of
// points with and without drops. Hashed, the table has 2048 entries (32 windows): the 60
// blocks a cycle uses share windows, so homes collide, and the entries of earlier cycles stay
// in the table.
TEST_P(BlockStoreNumbers, NumbersMatchAPlainMapOverCyclesAndPastAFullActiveSet) {
  const sc::Grid grid(sc::GridConfig{64, 0.1, sc::Origin::corner()});
  constexpr std::size_t kActive = 300;
  sc::BlockStore store(grid, one_column(), {4096, kActive, GetParam()});
  EXPECT_EQ(store.direct_numbers(), GetParam() == sc::NumberLayout::direct);
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<std::uint32_t> coord(0, 15), local(0, 63), pick(0, 99);
  std::size_t turned_away = 0;
  for (int cycle = 0; cycle < 6; ++cycle) {
    std::map<std::uint32_t, std::uint32_t> expected;  // slot -> number
    std::vector<std::uint32_t> order;                 // slots in numbering order
    const auto number = [&](std::uint32_t slot) {
      if (slot == sc::BlockStore::kNone) return sc::BlockStore::kNone;
      const auto it = expected.find(slot);
      if (it != expected.end()) return it->second;
      if (order.size() == kActive) return sc::BlockStore::kNone;
      const auto id = static_cast<std::uint32_t>(order.size());
      expected.emplace(slot, id);
      order.push_back(slot);
      return id;
    };
    // A few blocks, reused, so that voxels are seen again within the cycle.
    std::vector<std::uint32_t> blocks;
    for (int i = 0; i < 60; ++i)
      blocks.push_back(store.find_or_allocate(coord(rng), coord(rng), coord(rng)));
    const auto any_block = [&] { return blocks[rng() % blocks.size()]; };
    // On past a full active set: new voxels then get no number.
    for (int past_full = 0; past_full < 40; past_full += order.size() == kActive ? 1 : 0) {
      const std::uint32_t r = pick(rng);
      if (r < 30) {
        const std::uint32_t b = any_block(), l = local(rng);
        const std::uint32_t want = number(sc::BlockStore::slot_of(b, l));
        turned_away += want == sc::BlockStore::kNone;
        ASSERT_EQ(store.touch(b, l), want);
      } else if (r < 60) {
        const std::uint32_t b = any_block();
        std::uint64_t bits = rng() & rng() & rng();
        if (r < 40) bits |= rng();
        std::uint32_t out[64];
        if (r % 2 == 0) {
          store.touch_word(b, bits, out);
        } else {
          store.touch_bits(b, bits, out);
        }
        int i = 0;
        for (std::uint64_t w = bits; w != 0; w &= w - 1, ++i) {
          const auto l = static_cast<std::uint32_t>(std::countr_zero(w));
          ASSERT_EQ(out[i], number(sc::BlockStore::slot_of(b, l)));
        }
      } else {
        const std::size_t n = 1 + rng() % 96;
        if (order.size() + n > kActive) continue;  // touch_all's caller checks the room
        std::vector<std::uint32_t> slots(n);
        for (auto& s : slots) {
          s = sc::BlockStore::slot_of(any_block(), local(rng));
          if (r > 90 && pick(rng) < 10) s = sc::BlockStore::kNone;
        }
        const std::size_t h = (n + 1) / 2;
        std::vector<std::uint32_t> want(n);
        for (std::size_t i = 0; i < h; ++i) {
          want[i] = number(slots[i]);
          if (h + i < n) want[h + i] = number(slots[h + i]);
        }
        store.touch_all(slots.data(), n);
        for (std::size_t k = 0; k < n; ++k) ASSERT_EQ(slots[k], want[k]) << "entry " << k;
      }
    }
    ASSERT_EQ(store.active_count(), kActive);
    const auto listed = store.active_slots();
    ASSERT_TRUE(std::equal(listed.begin(), listed.end(), order.begin(), order.end()));
    for (const auto& [slot, id] : expected) {
      const std::uint32_t b = sc::BlockStore::block_of(slot), l = sc::BlockStore::local_of(slot);
      ASSERT_TRUE(store.is_active(b, l));
      ASSERT_EQ(store.active_id(b, l), id);
    }
    store.reset_frame();
    EXPECT_EQ(store.active_count(), 0u);
  }
  EXPECT_GT(turned_away, 0u);
}

// The block index against a plain map: blocks found, allocated and handed back (make_room
// returns the blocks the cycle did not touch). Direct (n = 256): the keys span all 64
// superblocks, whose tables empty and are handed back too. Hashed (n = 4096): the table nearly
// as full as it gets (a quarter), so that some keys lie beyond the two entries find_near()
// reads.
void index_against_a_map(int n) {
  const sc::Grid grid(sc::GridConfig{n, 0.01, sc::Origin::corner()});
  constexpr std::size_t kPool = 512;
  sc::BlockStore store(grid, one_column(), {kPool, 1 << 16});
  const bool hashed = !store.has_direct_index();
  ASSERT_EQ(hashed, n > 256);
  std::mt19937_64 rng(6);
  std::uniform_int_distribution<std::uint32_t> coord(0, 63);
  std::vector<std::array<std::uint32_t, 3>> keys;
  for (int i = 0; i < 500; ++i) keys.push_back({coord(rng), coord(rng), coord(rng)});
  std::map<std::array<std::uint32_t, 3>, std::uint32_t> held;
  std::size_t released = 0, far = 0;
  for (int cycle = 0; cycle < 30; ++cycle) {
    // Allocate some, touch some of those (they survive make_room), then hand back the rest.
    std::set<std::uint32_t> touched;
    for (int i = 0; i < 1500; ++i) {
      const auto& k = keys[rng() % keys.size()];
      const std::uint32_t b = store.find_or_allocate(k[0], k[1], k[2]);
      ASSERT_NE(b, sc::BlockStore::kNone);
      const auto it = held.find(k);
      if (it != held.end()) {
        ASSERT_EQ(b, it->second);
      } else {
        held.emplace(k, b);
      }
      if (rng() % 3 == 0) {
        store.touch(b, 0);
        touched.insert(b);
      }
    }
    store.make_room(kPool);  // more than is free: every untouched block goes back
    for (auto it = held.begin(); it != held.end();) {
      if (touched.count(it->second) == 0) {
        it = held.erase(it);
        ++released;
      } else {
        ++it;
      }
    }
    ASSERT_EQ(store.live_blocks().size(), held.size());
    for (const auto& k : keys) {
      const auto it = held.find(k);
      const std::uint32_t want = it == held.end() ? sc::BlockStore::kNone : it->second;
      ASSERT_EQ(store.find(k[0], k[1], k[2]), want);
      const std::uint32_t near = hashed ? store.index().find_near(k[0], k[1], k[2])
                                        : store.direct_index().find_near(k[0], k[1], k[2]);
      ASSERT_TRUE(near == want || (hashed && near == sc::BlockStore::kFar));
      far += near == sc::BlockStore::kFar;
    }
    store.reset_frame();
  }
  EXPECT_GT(released, 1000u);
  EXPECT_EQ(far > 0, hashed);
}

TEST(BlockStore, TheDirectIndexFindsWhatItHoldsAfterBlocksAreHandedBack) {
  index_against_a_map(256);
}

// Every block position of the largest directly indexed grid (64^3 blocks) has an entry of its
// own inside the table (1 MiB), and the 16 entries of a cache line are neighbours in space.
TEST(BlockStore, TheDirectIndexGivesEveryBlockPositionItsOwnEntry) {
  constexpr std::uint32_t kBlocks = 64, kTiles = kBlocks / 16;
  std::vector<int> owner(std::size_t{kBlocks} * kBlocks * kBlocks, -1);
  for (std::uint32_t bz = 0; bz < kBlocks; ++bz) {
    for (std::uint32_t by = 0; by < kBlocks; ++by) {
      for (std::uint32_t bx = 0; bx < kBlocks; ++bx) {
        const std::uint32_t e = sc::BlockStore::DirectIndex::entry(kTiles, bx, by, bz);
        ASSERT_LT(e, owner.size()) << bx << " " << by << " " << bz;
        ASSERT_EQ(owner[e], -1) << "entry " << e << " taken twice, at " << bx << " " << by << " "
                                << bz;
        owner[e] = static_cast<int>((bz * kBlocks + by) * kBlocks + bx);
        // The line's first entry, visited first in this order, is the corner of a 4 x 2 x 2 box
        // that holds this position.
        const int first = owner[e & ~15u];
        ASSERT_GE(first, 0) << "entry " << e << " filled before its line's first";
        const int n = static_cast<int>(kBlocks);
        const int dx = static_cast<int>(bx) - first % n, dy = static_cast<int>(by) - first / n % n,
                  dz = static_cast<int>(bz) - first / (n * n);
        EXPECT_TRUE(dx >= 0 && dx <= 3 && dy >= 0 && dy <= 1 && dz >= 0 && dz <= 1)
            << bx << " " << by << " " << bz << " shares a line with " << first;
      }
    }
  }
}

TEST(BlockStore, TheHashedIndexFindsWhatItHoldsAfterBlocksAreHandedBack) {
  index_against_a_map(4096);
}

// A static scene: the same groups numbered cycle after cycle give the same numbers, the last
// groups of each cycle numbered one voxel at a time as the active set fills.
TEST_P(BlockStoreNumbers, AStaticSceneKeepsItsNumbersOverManyCycles) {
  const sc::Grid grid(sc::GridConfig{64, 0.1, sc::Origin::corner()});
  constexpr std::size_t kActive = 2047;  // hashed: a table of 8192 entries, a quarter live
  sc::BlockStore store(grid, one_column(), {4096, kActive, GetParam()});
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<std::uint32_t> coord(0, 15), local(0, 63);
  std::vector<std::uint32_t> scene;
  std::set<std::uint32_t> distinct;
  while (distinct.size() < kActive - 40) {
    const std::uint32_t b = store.find_or_allocate(coord(rng), coord(rng), coord(rng));
    for (int i = 0; i < 6; ++i) {
      const std::uint32_t slot = sc::BlockStore::slot_of(b, local(rng));
      scene.push_back(slot);
      scene.push_back(slot);  // each voxel twice in a row, as a camera's neighbouring pixels
      distinct.insert(slot);
    }
  }
  std::vector<std::uint32_t> first;
  for (int cycle = 0; cycle < 300; ++cycle) {
    std::vector<std::uint32_t> numbers;
    for (std::size_t g0 = 0; g0 < scene.size(); g0 += 512) {
      std::vector<std::uint32_t> group(
          scene.begin() + static_cast<std::ptrdiff_t>(g0),
          scene.begin() + static_cast<std::ptrdiff_t>(std::min(scene.size(), g0 + 512)));
      if (store.active_count() + group.size() > store.active_capacity()) {
        for (auto& s : group)
          s = store.touch(sc::BlockStore::block_of(s), sc::BlockStore::local_of(s));
      } else {
        store.touch_all(group.data(), group.size());
      }
      numbers.insert(numbers.end(), group.begin(), group.end());
    }
    if (cycle == 0) {
      first = numbers;
      EXPECT_EQ(store.active_count(), distinct.size());
    } else {
      ASSERT_EQ(numbers, first) << "cycle " << cycle;
    }
    for (std::size_t k = 0; k < scene.size(); ++k) {
      ASSERT_EQ(
          store.active_id(sc::BlockStore::block_of(scene[k]), sc::BlockStore::local_of(scene[k])),
          first[k]);
    }
    store.reset_frame();
  }
}

INSTANTIATE_TEST_SUITE_P(Layouts, BlockStoreNumbers,
                         ::testing::Values(sc::NumberLayout::direct, sc::NumberLayout::hashed),
                         [](const ::testing::TestParamInfo<sc::NumberLayout>& p) {
                           return p.param == sc::NumberLayout::direct ? "Direct" : "Hashed";
                         });

}  // namespace
