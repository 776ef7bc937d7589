// The framework's handle on a point-driven inserter: runs its kernel over a range of points into
// a staging area (voxel indices plus the values of the fields it writes).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "sensorclouds/core/binding.hpp"
#include "sensorclouds/core/module.hpp"

namespace sc {

/// Per-chunk scratch, allocated at build.
struct Staging {
  static constexpr std::size_t kChunk = 1024;
  std::vector<std::vector<std::byte>> values;  // per slot: kChunk values (model outputs only)
  std::vector<std::int32_t> ix, iy, iz;
  std::vector<std::uint32_t> ids;  // active-set number of each point's voxel, or kNone

  explicit Staging(std::size_t slot_count)
      : values(slot_count), ix(kChunk), iy(kChunk), iz(kChunk), ids(kChunk) {}
};

class InserterNode {
 public:
  InserterNode(std::string module, std::vector<BoundSlot> slots)
      : module_(std::move(module)), slots_(std::move(slots)) {}
  virtual ~InserterNode() = default;

  const std::string& module() const { return module_; }
  const std::vector<BoundSlot>& slots() const { return slots_; }

  /// Runs the kernel on points [begin, begin + count) of a frame whose data columns are given
  /// per slot (null for slots that are not data inputs).
  virtual void run(const void* const* data_columns, std::size_t begin, std::size_t count,
                   Staging& staging, const InsertContext& ctx,
                   const Grid::Mapping& mapping) const = 0;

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
           const InsertContext& context, const Grid::Mapping& grid_mapping) const override {
    // Local copies: the kernel's float stores could otherwise alias them, forcing a reload of
    // the pose and the grid mapping for every point.
    const InsertContext ctx = context;
    const Grid::Mapping mapping = grid_mapping;
    PointInput<C> in;
    PointOutput<C> out;
    for (std::size_t i = 0; i < C::size; ++i) {
      in.columns_[i] = data_columns[i];
      out.columns_[i] = staging.values[i].empty() ? nullptr : staging.values[i].data();
    }
    out.ix_ = staging.ix.data();
    out.iy_ = staging.iy.data();
    out.iz_ = staging.iz.data();
    out.mapping_ = &mapping;
#pragma GCC ivdep
    for (std::size_t k = 0; k < count; ++k) {
      in.index_ = begin + k;
      out.index_ = k;
      staging.ix[k] = kNotPlaced;
      inserter_(in, out, ctx);
    }
  }

 private:
  I inserter_;
};

}  // namespace sc
