// The framework's handle on a processor: runs its kernel over the active voxels, or over every
// voxel of every allocated block, in parallel when the kernel allows it.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "sensorclouds/core/binding.hpp"
#include "sensorclouds/core/block_store.hpp"
#include "sensorclouds/core/executor.hpp"
#include "sensorclouds/core/module.hpp"

namespace sc {

class ProcessorNode {
 public:
  static constexpr std::size_t kMaxExtraReads = 16;

  ProcessorNode(std::string module, std::vector<BoundSlot> slots, std::vector<std::string> extra,
                ProcessorScope scope, bool parallel)
      : module_(std::move(module)),
        slots_(std::move(slots)),
        extra_(std::move(extra)),
        scope_(scope),
        parallel_(parallel) {}
  virtual ~ProcessorNode() = default;

  const std::string& module() const { return module_; }
  const std::vector<BoundSlot>& slots() const { return slots_; }
  const std::vector<std::string>& extra_reads() const { return extra_; }
  ProcessorScope scope() const { return scope_; }
  bool parallel() const { return parallel_; }

  /// Called once at build with the columns of its slots and of its extra reads.
  virtual void bind(std::vector<std::size_t> slot_columns, std::vector<std::size_t> extra_columns,
                    std::vector<FieldType> extra_types) = 0;
  virtual void run(BlockStore& store, const Grid& grid, Executor& executor) = 0;
  /// Called once at build, after bind(), with the active set's capacity and the number of
  /// threads the pipeline's executor runs.
  virtual void reserve(std::size_t /*active_capacity*/, int /*threads*/) {}

 protected:
  void rename(std::string name) { module_ = std::move(name); }

 private:
  std::string module_;
  std::vector<BoundSlot> slots_;
  std::vector<std::string> extra_;
  ProcessorScope scope_;
  bool parallel_;
};

template <class P>
constexpr ProcessorScope processor_scope() {
  if constexpr (requires { P::scope; }) {
    return P::scope;
  } else {
    return ProcessorScope::active;
  }
}
template <class P>
constexpr bool processor_parallel() {
  if constexpr (requires { P::parallel; }) {
    return P::parallel;
  } else {
    return true;
  }
}
template <class P>
std::vector<std::string> extra_reads_of(const P& p) {
  if constexpr (requires { p.extra_reads(); }) {
    return p.extra_reads();
  } else {
    return {};
  }
}

template <ProcessorModule P>
class ProcessorNodeImpl final : public ProcessorNode {
  using C = typename P::contract;

 public:
  explicit ProcessorNodeImpl(P processor)
      : ProcessorNode(std::string(module_name<P>()),
                      bind_slots<C>(module_name<P>(), bindings_of(processor)),
                      extra_reads_of(processor), processor_scope<P>(), processor_parallel<P>()),
        processor_(std::move(processor)) {}

  void bind(std::vector<std::size_t> slot_columns, std::vector<std::size_t> extra_columns,
            std::vector<FieldType> extra_types) override {
    slot_columns_ = std::move(slot_columns);
    extra_columns_ = std::move(extra_columns);
    if constexpr (requires { processor_.prepare(extra_types); }) processor_.prepare(extra_types);
  }

  void run(BlockStore& store, const Grid& grid, Executor& executor) override {
    if constexpr (requires { processor_.begin_cycle(); }) processor_.begin_cycle();
    constexpr bool kAll = processor_scope<P>() == ProcessorScope::all;
    const std::span<const std::uint32_t> blocks = store.live_blocks();
    const std::size_t n = kAll ? blocks.size() : store.active_count();
    const auto body = [&](auto& kernel, std::size_t begin, std::size_t end) {
      if constexpr (kAll) {
        run_all(kernel, store, grid, blocks, begin, end);
      } else {
        run_active(kernel, store, grid, begin, end);
      }
    };
    if constexpr (processor_parallel<P>()) {
      const P& kernel = processor_;
      executor.parallel_for(n, kAll ? 64 : 4096,
                            [&](std::size_t b0, std::size_t b1) { body(kernel, b0, b1); });
    } else {
      body(processor_, 0, n);
    }
  }

 private:
  // Binds the view's columns; frame columns once, persistent ones per block (set_block).
  template <bool kDense>
  void bind_view(VoxelView<C, kDense>& v, BlockStore& store, const Grid& grid,
                 std::array<const std::byte*, kMaxExtraReads>& extra) const {
    v.grid_ = &grid;
    v.store_ = &store;
    for (std::size_t s = 0; s < C::size; ++s) {
      if (store.is_frame(slot_columns_[s])) {
        v.frame_slots_ |= std::uint64_t{1} << s;
        v.columns_[s] = store.frame_column(slot_columns_[s]);
      }
    }
    for (std::size_t e = 0; e < extra_columns_.size(); ++e) {
      if (store.is_frame(extra_columns_[e])) {
        v.extra_frame_ |= std::uint64_t{1} << e;
        extra[e] = store.frame_column(extra_columns_[e]);
      }
    }
    v.extra_ = {extra.data(), extra_columns_.size()};
  }
  void set_block(VoxelView<C, false>& v, BlockStore& store, std::uint32_t block,
                 std::array<const std::byte*, kMaxExtraReads>& extra) const {
    for (std::size_t s = 0; s < C::size; ++s) {
      if ((v.frame_slots_ >> s & 1u) == 0)
        v.columns_[s] = store.block_column(block, slot_columns_[s]);
    }
    for (std::size_t e = 0; e < extra_columns_.size(); ++e) {
      if ((v.extra_frame_ >> e & 1u) == 0) extra[e] = store.block_column(block, extra_columns_[e]);
    }
  }

  template <class K>
  void run_active(K& kernel, BlockStore& store, const Grid& grid, std::size_t begin,
                  std::size_t end) const {
    VoxelView<C> v;
    std::array<const std::byte*, kMaxExtraReads> extra{};
    bind_view(v, store, grid, extra);
    const bool all_frame = has_only_frame_columns(v);
    const auto slots = store.active_slots();
    if (all_frame) {
      // Only dense frame arrays: a plain loop over the active numbers.
      VoxelView<C, true> d;
      bind_view(d, store, grid, extra);
      for (std::size_t id = begin; id < end; ++id) {
        d.id_ = static_cast<std::uint32_t>(id);
        d.slot_ = slots[id];
        d.clear_frame_outputs();
        kernel(d);
      }
      return;
    }
    std::uint32_t block = BlockStore::kNone;
    for (std::size_t id = begin; id < end; ++id) {
      const std::uint32_t slot = slots[id];
      if (BlockStore::block_of(slot) != block) {
        block = BlockStore::block_of(slot);
        set_block(v, store, block, extra);
      }
      v.id_ = static_cast<std::uint32_t>(id);
      v.local_ = BlockStore::local_of(slot);
      v.slot_ = slot;
      v.clear_frame_outputs();
      kernel(v);
    }
  }

  template <class K>
  void run_all(K& kernel, BlockStore& store, const Grid& grid,
               std::span<const std::uint32_t> blocks, std::size_t begin, std::size_t end) const {
    VoxelView<C> v;
    std::array<const std::byte*, kMaxExtraReads> extra{};
    bind_view(v, store, grid, extra);
    for (std::size_t i = begin; i < end; ++i) {
      const std::uint32_t b = blocks[i];
      set_block(v, store, b, extra);
      for (std::uint32_t l = 0; l < BlockStore::kVoxels; ++l) {
        v.active_ = store.is_active(b, l);
        v.id_ = v.active_ ? store.active_id(b, l) : 0;
        v.local_ = l;
        v.slot_ = BlockStore::slot_of(b, l);
        if (v.active_) v.clear_frame_outputs();
        kernel(v);
      }
    }
  }

  bool has_only_frame_columns(const VoxelView<C, false>& v) const {
    const std::uint64_t all = C::size == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << C::size) - 1;
    const std::uint64_t extra_all = extra_columns_.size() == 64
                                        ? ~std::uint64_t{0}
                                        : (std::uint64_t{1} << extra_columns_.size()) - 1;
    return v.frame_slots_ == all && v.extra_frame_ == extra_all;
  }

  P processor_;
  std::vector<std::size_t> slot_columns_;
  std::vector<std::size_t> extra_columns_;
};

}  // namespace sc
