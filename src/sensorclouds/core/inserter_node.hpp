// The framework's handle on a point-driven inserter: runs its kernel over a range of points into
// a staging area (voxel indices plus the values of the fields it writes).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <type_traits>
#include <vector>

#include "sensorclouds/core/binding.hpp"
#include "sensorclouds/core/block_store.hpp"
#include "sensorclouds/core/executor.hpp"
#include "sensorclouds/core/insert_counts.hpp"
#include "sensorclouds/core/module.hpp"
#include "sensorclouds/core/ray_lanes.hpp"

namespace sc {

/// Per-chunk scratch, allocated at build.
struct Staging {
  static constexpr std::size_t kChunk = 1024;
  std::size_t capacity;                        // entries per chunk
  std::vector<std::vector<std::byte>> values;  // per slot: `capacity` values (model outputs only)
  std::vector<std::int32_t> ix, iy, iz;
  std::vector<std::uint32_t> ids;  // active-set number of each entry's voxel, or kNone
  // Expanding inserters: per pool block, voxels already staged this cycle (valid where the
  // block's stamp equals `cycle`).
  std::vector<std::uint64_t> block_bits;
  std::vector<std::uint32_t> block_stamp;
  std::uint32_t cycle = 0;
  // A direct-mapped cache of block lookups, valid where an entry's pass equals `pass` (blocks may
  // be reclaimed between passes).
  struct CachedBlock {
    std::int32_t bx = 0, by = 0, bz = 0;
    std::uint32_t block = 0;
    std::uint32_t pass = 0;
  };
  static constexpr std::size_t kBlockCache = 4096;
  // Small grids: one bit per voxel of the whole grid (n^3 / 8 bytes), cleared every cycle,
  // instead of the per-block bits.
  std::vector<std::uint64_t> dense_bits;  // dense_sets bit sets, one per thread
  std::size_t dense_sets = 1;
  std::vector<RayLanesScratch> ray_lanes;  // per bit set: rays walked eight at a time
  // Where a multi-pass expanding inserter stands: 0 walking points, 1 draining collected voxels,
  // 2 done for this frame.
  int expand_phase = 0;
  std::size_t expand_word = 0;
  std::vector<CachedBlock> block_cache;
  std::uint32_t pass = 0;

  explicit Staging(std::size_t slot_count, std::size_t entries = kChunk)
      : capacity(entries),
        values(slot_count),
        ix(entries),
        iy(entries),
        iz(entries),
        ids(entries) {}
};

class InserterNode {
 public:
  InserterNode(std::string module, std::vector<BoundSlot> slots)
      : module_(std::move(module)), slots_(std::move(slots)) {}
  virtual ~InserterNode() = default;

  const std::string& module() const { return module_; }
  const std::vector<BoundSlot>& slots() const { return slots_; }

  /// Runs the kernel on points [begin, begin + count) of a frame whose data columns are given
  /// per slot (null for slots that are not data inputs), into staging entries [offset,
  /// offset + count).
  virtual void run(const void* const* data_columns, std::size_t begin, std::size_t count,
                   Staging& staging, const InsertContext& ctx, const Grid::Mapping& mapping,
                   std::size_t offset = 0) const = 0;

  /// An expanding inserter touches a variable number of voxels per point (a ray traversal
  /// touches every voxel it crosses): it runs through run_expanding() instead of run(), and
  /// finds the voxels' active-set numbers itself.
  virtual bool expanding() const { return false; }
  /// Staging entries this inserter needs per chunk on a grid of n voxels per axis.
  virtual std::size_t staging_capacity(int /*n*/) const { return Staging::kChunk; }
  /// Stages whole points from `cursor` on while they surely fit: st.ids[k] (an active-set number,
  /// or kNone when the model is full) and the output values; advances `cursor`, counts dropped
  /// points, returns the number of entries staged. Called until it sets staging.expand_phase to
  /// 2 (the pipeline sets it to 0 before the first call of a frame).
  virtual std::size_t run_expanding(const void* const* /*data_columns*/, std::size_t& cursor,
                                    std::size_t end, Staging& staging, const InsertContext& /*ctx*/,
                                    const Grid& /*grid*/, BlockStore& /*store*/,
                                    InsertCounts& /*counts*/, Executor& /*executor*/) const {
    cursor = end;
    staging.expand_phase = 2;
    return 0;
  }

 private:
  std::string module_;
  std::vector<BoundSlot> slots_;
};

template <PointInserterModule I>
class PointInserterNode final : public InserterNode {
  using C = typename I::contract;

 public:
  explicit PointInserterNode(const I& inserter)
      : InserterNode(std::string(module_name<I>()),
                     bind_slots<C>(module_name<I>(), bindings_of(inserter))),
        inserter_(inserter) {}

  void run(const void* const* data_columns, std::size_t begin, std::size_t count, Staging& staging,
           const InsertContext& context, const Grid::Mapping& grid_mapping,
           std::size_t offset) const override {
    // Local copies: the kernel's stores (a byte store may alias anything) could otherwise alias
    // them, forcing a reload of the module, the pose, the grid mapping and the staging
    // pointers for every point, and keeping the loop from vectorising.
    // (A module that is not trivially copyable, e.g. one holding a field name, is used in place.)
    using Local = std::conditional_t<std::is_trivially_copyable_v<I>, const I, const I&>;
    Local inserter = inserter_;
    const InsertContext ctx = context;
    const Grid::Mapping mapping = grid_mapping;
    std::int32_t* const ix = staging.ix.data();
    PointInput<C> in;
    PointOutput<C> out;
    for (std::size_t i = 0; i < C::size; ++i) {
      in.columns_[i] = data_columns[i];
      out.columns_[i] = staging.values[i].empty() ? nullptr : staging.values[i].data();
    }
    out.ix_ = ix;
    out.iy_ = staging.iy.data();
    out.iz_ = staging.iz.data();
    out.mapping_ = &mapping;
#pragma GCC ivdep
    for (std::size_t k = 0; k < count; ++k) {
      in.index_ = begin + k;
      out.index_ = offset + k;
      ix[offset + k] = kNotPlaced;
      inserter(in, out, ctx);
    }
  }

 private:
  I inserter_;
};

}  // namespace sc
