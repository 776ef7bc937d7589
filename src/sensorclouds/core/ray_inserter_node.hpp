// The framework's handle on a ray-casting inserter (OccupancyRays): per point, the end voxel as a
// hit and every voxel the ray crosses between the sensor and it as a miss.
//
// Rays are walked from the measured point back towards the sensor, with the voxel traversal of
// Amanatides & Woo (the one OctoMap's computeRayKeys uses), after clipping the segment to the
// grid, so the occupied and free sets are OctoMap's. Rays of one sensor share most voxels near
// it: a bit set of the voxels already cleared this cycle stages each miss once (grid-wide on
// grids of up to 512^3, where the rays walk eight at a time, ray_lanes.hpp; per block on larger
// ones). With the module's stop_after_cleared, a ray ends after that many such voxels in a row.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <bit>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <limits>

#include "sensorclouds/core/executor.hpp"
#include "sensorclouds/core/inserter_node.hpp"
#include "sensorclouds/core/ray_lanes.hpp"

namespace sc {

template <class I>
concept RayInserterModule = HasContract<I> && requires(const I& i) {
  requires I::casts_rays;
  { i.hit } -> std::convertible_to<std::uint8_t>;
  { i.miss } -> std::convertible_to<std::uint8_t>;
  { i.max_range_m } -> std::convertible_to<double>;
  { i.stop_after_cleared } -> std::convertible_to<int>;
};

template <RayInserterModule I>
class RayInserterNode final : public InserterNode {
  using C = typename I::contract;

 public:
  explicit RayInserterNode(const I& inserter)
      : InserterNode(std::string(module_name<I>()),
                     bind_slots<C>(module_name<I>(), bindings_of(inserter))),
        inserter_(inserter) {}

  void run(const void* const*, std::size_t, std::size_t, Staging&, const InsertContext&,
           const Grid::Mapping&, std::size_t) const override {}

  bool expanding() const override { return true; }
  // Room for many rays per pass; one traversal crosses at most 3n voxel borders.
  std::size_t staging_capacity(int n) const override {
    return kEntries + 3 * static_cast<std::size_t>(n) + 4;
  }

  std::size_t run_expanding(const void* const* data_columns, std::size_t& cursor, std::size_t end,
                            Staging& st, const InsertContext& ctx, const Grid& grid,
                            BlockStore& store, InsertCounts& counts,
                            Executor& executor) const override {
    const auto* xs =
        static_cast<const float*>(data_columns[C::template index_of<Role::data_in, "x">()]);
    const auto* ys =
        static_cast<const float*>(data_columns[C::template index_of<Role::data_in, "y">()]);
    const auto* zs =
        static_cast<const float*>(data_columns[C::template index_of<Role::data_in, "z">()]);
    auto* value = reinterpret_cast<std::uint8_t*>(
        st.values[C::template index_of<Role::model_out, "occupancy">()].data());
    const int n = grid.n();
    const std::size_t longest = 3 * static_cast<std::size_t>(n) + 2;
    const double inv_r = 1.0 / grid.resolution_m();
    const Eigen::Vector3d corner = grid.min_corner_m();
    const Eigen::Vector3d o = (ctx.t_world_sensor.cast<double>() - corner) * inv_r;
    const double max_range = inserter_.max_range_m * inv_r;
    if (++st.pass == 0) {  // wrapped around: forget every cached block
      for (auto& c : st.block_cache) c.pass = 0;
      st.pass = 1;
    }
    Walk w{st, store, value, counts, n};
    w.stop = stop_run();
    const bool dense = !st.dense_bits.empty();
    if (st.expand_phase == 0) {
      // Hits staged, misses collected in the grid-wide bit set (or staged per ray).
      for (; cursor < end && w.m + longest <= st.capacity; ++cursor) {
        const Eigen::Vector3f pw =
            ctx.R_world_sensor * Eigen::Vector3f(xs[cursor], ys[cursor], zs[cursor]) +
            ctx.t_world_sensor;
        if (!pw.allFinite()) {
          ++counts.non_finite;
          continue;
        }
        const Eigen::Vector3d e = (pw.cast<double>() - corner) * inv_r;
        if (max_range >= 0.0 && (e - o).norm() > max_range) {
          ++counts.not_placed;
          continue;
        }
        const std::int32_t key[3] = {voxel_key(e.x()), voxel_key(e.y()), voxel_key(e.z())};
        const bool end_inside = inside(key, n);
        if (end_inside) {
          w.stage(key[0], key[1], key[2], inserter_.hit, false);
        } else {
          ++counts.out_of_grid;
        }
        if (!dense) w.ray(e, o, key, end_inside, inserter_.miss);
      }
      if (cursor < end) return w.m;
      if (!dense) {
        st.expand_phase = 2;
        return w.m;
      }
      // The traversals, in parallel, each marking the voxels it crosses in a bit set of its own.
      const std::size_t words = st.dense_bits.size() / st.dense_sets;
      // The rays of points [k, b1) that reach the grid, in world voxel units.
      const auto next_ray = [&](std::size_t& k, std::size_t b1, RaySetup& r) {
        for (; k < b1; ++k) {
          const Eigen::Vector3f pw =
              ctx.R_world_sensor * Eigen::Vector3f(xs[k], ys[k], zs[k]) + ctx.t_world_sensor;
          if (!pw.allFinite()) continue;
          const Eigen::Vector3d e = (pw.cast<double>() - corner) * inv_r;
          if (max_range >= 0.0 && (e - o).norm() > max_range) continue;
          const std::int32_t key[3] = {voxel_key(e.x()), voxel_key(e.y()), voxel_key(e.z())};
          if (setup_ray(e, o, key, inside(key, n), n, r)) {
            ++k;
            return true;
          }
        }
        return false;
      };
      if (inserter_.stop_after_cleared > 0) {
        // Rays that end in cleared space see the rays before them: in fixed parts, one per bit
        // set, whichever thread runs a part, so that a frame always gives the same voxels.
        const std::size_t parts = st.dense_sets;
        executor.parallel_for(parts, 1, [&](std::size_t p0, std::size_t p1) {
          for (std::size_t q = p0; q < p1; ++q) {
            Walk tw{st, store, value, counts, n};
            tw.stop = stop_run();
            tw.dense = st.dense_bits.data() + q * words;
            std::size_t k = end * q / parts;
            RaySetup r;
            while (next_ray(k, end * (q + 1) / parts, r)) tw.walk_dense(r);
          }
        });
      } else {
        // Every voxel of every ray: eight rays at a time (ray_lanes.hpp).
        executor.parallel_for(end, 2048, [&](std::size_t b0, std::size_t b1) {
          const auto set = static_cast<std::size_t>(executor.thread_index());
          std::size_t k = b0;
          auto fill = [&](RayBatch& batch) {
            RaySetup r;
            while (!batch.full() && next_ray(k, b1, r)) batch.add(r, n);
            return batch.count;
          };
          walk_rays(st.ray_lanes[set], st.dense_bits.data() + set * words, n, fill);
        });
      }
      st.expand_phase = 1;
      st.expand_word = 0;
    }
    // The collected misses, a block (word) at a time in memory order, clearing the bits for the
    // next cycle: one block lookup per word, then its voxels' active numbers.
    const std::size_t words = st.dense_bits.size() / st.dense_sets;
    std::size_t i = st.expand_word;
    const auto nb = std::uint64_t{BlockStore::blocks_per_axis(n)};
    std::uint32_t* const ids = st.ids.data();
    std::uint64_t* const sets = st.dense_bits.data();
    std::size_t m = w.m;
    for (; i < words && m + 64 <= st.capacity; ++i) {
      std::uint64_t bits = 0;
      for (std::size_t t = 0; t < st.dense_sets; ++t) {
        std::uint64_t& word = sets[t * words + i];
        if (word == 0) continue;  // most words are empty: leave their lines clean
        bits |= word;
        word = 0;
      }
      if (bits == 0) continue;
      const std::uint32_t block = store.find_or_allocate(static_cast<std::uint32_t>(i % nb),
                                                         static_cast<std::uint32_t>(i / nb % nb),
                                                         static_cast<std::uint32_t>(i / (nb * nb)));
      if (block == BlockStore::kNone) {
        counts.overflow += static_cast<std::size_t>(std::popcount(bits));
        continue;
      }
      const auto k = static_cast<std::size_t>(std::popcount(bits));
      counts.overflow += store.touch_word(block, bits, ids + m);
      std::fill(value + m, value + m + k, inserter_.miss);
      m += k;
    }
    w.m = m;
    st.expand_word = i;
    if (i == words) st.expand_phase = 2;
    return w.m;
  }

 private:
  static constexpr std::size_t kEntries = std::size_t{1} << 16;
  static constexpr std::int32_t kNoStop = std::numeric_limits<std::int32_t>::max();

  // Voxels in a row already cleared after which a ray ends (kNoStop: never).
  std::int32_t stop_run() const {
    return inserter_.stop_after_cleared > 0 ? inserter_.stop_after_cleared : kNoStop;
  }

  static bool inside(const std::int32_t* k, int n) {
    return k[0] >= 0 && k[1] >= 0 && k[2] >= 0 && k[0] < n && k[1] < n && k[2] < n;
  }

  struct Walk {
    Staging& st;
    BlockStore& store;
    std::uint8_t* value;
    InsertCounts& counts;
    int n;
    std::size_t m = 0;
    // The block the walk is in, and this cycle's free bits of it.
    std::int32_t bkx = -1, bky = -1, bkz = -1;
    std::uint32_t block = BlockStore::kNone;
    std::uint64_t* bits = nullptr;   // per-block bits of this block (large grids only)
    std::uint64_t* dense = nullptr;  // the grid-wide bit set, when the grid is small
    std::int32_t stop = kNoStop;     // a ray ends after this many voxels in a row already cleared

    void enter_block(std::int32_t x, std::int32_t y, std::int32_t z) {
      constexpr int e = BlockStore::kEdgeBits;
      bkx = x >> e;
      bky = y >> e;
      bkz = z >> e;
      const std::uint32_t h = (static_cast<std::uint32_t>(bkx) * 73856093u ^
                               static_cast<std::uint32_t>(bky) * 19349663u ^
                               static_cast<std::uint32_t>(bkz) * 83492791u) &
                              (Staging::kBlockCache - 1);
      Staging::CachedBlock& c = st.block_cache[h];
      if (c.pass == st.pass && c.bx == bkx && c.by == bky && c.bz == bkz) {
        block = c.block;
      } else {
        block =
            store.find_or_allocate(static_cast<std::uint32_t>(bkx), static_cast<std::uint32_t>(bky),
                                   static_cast<std::uint32_t>(bkz));
        if (block != BlockStore::kNone) c = {bkx, bky, bkz, block, st.pass};
      }
      bits = nullptr;
      if (block == BlockStore::kNone || st.block_bits.empty()) return;  // full, or grid-wide bits
      if (st.block_stamp[block] != st.cycle) {
        st.block_stamp[block] = st.cycle;
        st.block_bits[block] = 0;
      }
      bits = &st.block_bits[block];
    }

    // Stages voxel (x, y, z): a hit always, a miss once per cycle. Whether the miss was cleared
    // by an earlier ray of this cycle.
    [[gnu::always_inline]] inline bool stage(std::int32_t x, std::int32_t y, std::int32_t z,
                                             std::uint8_t v, bool is_free) {
      constexpr int e = BlockStore::kEdgeBits;
      constexpr std::int32_t mask = BlockStore::kEdge - 1;
      if ((x >> e) != bkx || (y >> e) != bky || (z >> e) != bkz || block == BlockStore::kNone) {
        enter_block(x, y, z);
        if (block == BlockStore::kNone) {
          ++counts.overflow;
          return false;
        }
      }
      const auto local =
          static_cast<std::uint32_t>((x & mask) | (y & mask) << e | (z & mask) << (2 * e));
      if (is_free) {
        const std::uint64_t bit = std::uint64_t{1} << local;
        if ((*bits & bit) != 0) return true;  // cleared by an earlier ray of this cycle
        *bits |= bit;
      }
      const std::uint32_t id = store.touch(block, local);
      if (id == BlockStore::kNone) ++counts.overflow;
      st.ids[m] = id;
      value[m++] = v;
      return false;
    }

    // Walks ray r, calling cleared(x, y, z) on every voxel it crosses: whether an earlier ray
    // of this cycle cleared that voxel. The ray ends after `stop` such voxels in a row.
    template <class Cleared>
    [[gnu::always_inline]] inline void walk(const RaySetup& r, Cleared&& cleared) const {
      std::int32_t x = r.k[0], y = r.k[1], z = r.k[2];
      double tx = r.t[0], ty = r.t[1], tz = r.t[2];
      const double dx = r.d[0], dy = r.d[1], dz = r.d[2];
      const std::int32_t sx = r.s[0], sy = r.s[1], sz = r.s[2];
      std::int32_t run = 0;  // voxels in a row that earlier rays cleared
      if (!r.skip_first) run = cleared(x, y, z) ? 1 : 0;
      for (std::int64_t budget = r.budget; budget > 0 && run < stop; --budget) {
        step_ray(x, y, z, tx, ty, tz, sx, sy, sz, dx, dy, dz);
        if (outside_grid(x, y, z, n)) return;
        run = cleared(x, y, z) ? run + 1 : 0;
      }
    }

    // A ray over the grid-wide bit set, laid out by block: one 64-bit word per 4^3 block (bit =
    // the voxel's local index), so a ray stays in one word for a few steps whatever its
    // direction, and the drain finds each word's block once. (Rays that walk to the sensor go
    // through walk_rays(), eight at a time; this is for rays that end in cleared space.)
    void walk_dense(const RaySetup& r) {
      static_assert(kRayBitsEdge == BlockStore::kEdgeBits);
      const auto nb = std::int64_t{BlockStore::blocks_per_axis(n)};
      std::uint64_t* const bitset = dense;
      walk(r, [&](std::int32_t x, std::int32_t y, std::int32_t z) {
        const std::int64_t word = ray_bits_word(x, y, z, nb);
        const std::uint64_t bit = ray_bits_bit(x, y, z);
        const std::uint64_t before = bitset[word];
        bitset[word] = before | bit;
        return (before & bit) != 0;
      });
    }

    // Walks from the measured point a back to the sensor at b (voxel units), staging a miss
    // per voxel (per-block bits); the voxel of a is skipped when it holds the point (a hit).
    void ray(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const std::int32_t* a_key,
             bool skip_first, std::uint8_t miss) {
      RaySetup r;
      if (!setup_ray(a, b, a_key, skip_first, n, r)) return;
      walk(r, [&](std::int32_t x, std::int32_t y, std::int32_t z) {
        return stage(x, y, z, miss, true);
      });
    }
  };

  I inserter_;
};

}  // namespace sc
