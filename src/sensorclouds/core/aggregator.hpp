// Aggregators: every write of an inserter into the model passes through one. An aggregator
// keeps per-voxel intermediate state, folds each inserted value into it, and finalizes the model
// field from it once all inserters ran.
//
// A module developer writes a value type with:
//   template <class T> static constexpr bool accepts;  // which value types it aggregates
//   template <class T> struct State;                   // per voxel; value-initialised = empty
//   template <class T> using Output;                   // the model field's type
//   void accumulate(State<T>&, const T& value, float weight) const;
//   void finalize(const State<T>&, Output<T>& field) const;  // field holds its previous value
// and optionally:
//   static constexpr bool persistent = true;       // the field outlives the frame
//   template <class T> static Output<T> initial(); // its value before any update
//   struct Shared; void share(Shared&, float weight) const;  // per-voxel state common to all
//       fields the aggregator governs (e.g. one count for x, y, z), updated once per point;
//       finalize then takes it: void finalize(const State<T>&, const Shared&, Output<T>&) const.
// The state is reset as a voxel enters the cycle's active set, so a voxel starts every cycle empty.
#pragma once

#include <algorithm>
#include <array>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "sensorclouds/core/block_store.hpp"
#include "sensorclouds/core/executor.hpp"
#include "sensorclouds/core/field_type.hpp"

namespace sc {

struct NoShared {};

template <class A>
struct shared_of {
  using type = NoShared;
};
template <class A>
requires requires {
  typename A::Shared;
}
struct shared_of<A> {
  using type = typename A::Shared;
};
template <class A>
using shared_t = typename shared_of<A>::type;

template <class A, class T>
concept AggregatorFor = FieldValue<T> &&
    A::template accepts<T>&& FieldValue<typename A::template Output<T>>&& requires(
        const A& a, typename A::template State<T>& s, const T& v,
        typename A::template Output<T>& out, float w, shared_t<A>& sh) {
  a.accumulate(s, v, w);
  requires requires {
    a.finalize(s, out);
  } || requires {
    a.finalize(s, sh, out);
  };
};

template <class A>
constexpr bool aggregator_is_persistent() {
  if constexpr (requires { A::persistent; }) {
    return A::persistent;
  } else {
    return false;
  }
}

template <class A, class T>
typename A::template Output<T> aggregator_initial() {
  if constexpr (requires { A::template initial<T>(); }) {
    return A::template initial<T>();
  } else {
    return no_value<typename A::template Output<T>>();
  }
}

template <class V>
std::vector<std::byte> bytes_of(const V& v) {
  std::vector<std::byte> b(sizeof(V));
  std::memcpy(b.data(), &v, sizeof(V));
  return b;
}

/// The framework's handle on one aggregator governing up to three fields of one value type.
class AggregatorNode {
 public:
  virtual ~AggregatorNode() = default;

  virtual std::size_t width() const = 0;
  virtual FieldType output_type() const = 0;
  virtual bool persistent_output() const = 0;
  virtual ColumnSpec state_column(std::string name) const = 0;
  virtual ColumnSpec output_column(std::string name) const = 0;

  void bind(std::size_t state_column, std::vector<std::size_t> output_columns) {
    state_column_ = state_column;
    output_columns_ = std::move(output_columns);
  }

  /// Folds values[j][k] of the fields this node governs into active voxel ids[k]
  /// (BlockStore::kNone: dropped).
  virtual void accumulate(BlockStore& store, const std::uint32_t* ids, std::size_t count,
                          const void* const* values, float weight) const = 0;
  /// Writes the model fields of every active voxel (the state is emptied as voxels enter the
  /// active set: BlockStore::reset_entered).
  virtual void finalize(BlockStore& store, Executor& executor) const = 0;

 protected:
  std::size_t state_column_ = 0;
  std::vector<std::size_t> output_columns_;
};

template <class A, class T, std::size_t K>
requires AggregatorFor<A, T>
class AggregatorGroup final : public AggregatorNode {
  using State = typename A::template State<T>;
  using Shared = shared_t<A>;
  using Out = typename A::template Output<T>;
  struct Cell {
    [[no_unique_address]] Shared shared{};
    std::array<State, K> s{};
  };
  static constexpr bool kFrameOutput = !aggregator_is_persistent<A>();

 public:
  explicit AggregatorGroup(const A& a) : a_(a), initial_(aggregator_initial<A, T>()) {}

  std::size_t width() const override { return K; }
  FieldType output_type() const override { return field_type_of<Out>(); }
  bool persistent_output() const override { return !kFrameOutput; }
  ColumnSpec state_column(std::string name) const override {
    // Emptied as a voxel enters the active set, so finalize leaves it as it is.
    return {std::move(name), sizeof(Cell), alignof(Cell), Lifetime::frame, bytes_of(Cell{}), true};
  }
  ColumnSpec output_column(std::string name) const override {
    return {std::move(name), sizeof(Out), alignof(Out),
            kFrameOutput ? Lifetime::frame : Lifetime::persistent, bytes_of(initial_)};
  }

  // Every inserter feeding this node writes all K fields (the build groups fields so).
  void accumulate(BlockStore& store, const std::uint32_t* ids, std::size_t count,
                  const void* const* values, float weight) const override {
    std::array<const T*, K> v{};
    for (std::size_t j = 0; j < K; ++j) v[j] = static_cast<const T*>(values[j]);
    Cell* cells = reinterpret_cast<Cell*>(store.frame_column(state_column_));
    const auto fold = [&](std::size_t k, Cell& cell) {
      if constexpr (requires { a_.share(cell.shared, weight); }) a_.share(cell.shared, weight);
      for (std::size_t j = 0; j < K; ++j) a_.accumulate(cell.s[j], v[j][k], weight);
    };
    if (!BlockStore::any_none(ids, count)) {
      for (std::size_t k = 0; k < count; ++k) fold(k, cells[ids[k]]);
      return;
    }
    // A dropped point (kNone, above every number) folds into the column's spare element instead
    // of being skipped: a camera's invalid pixels follow no pattern, and a branch on them
    // mispredicts.
    const auto spare = static_cast<std::uint32_t>(store.active_capacity());
    for (std::size_t k = 0; k < count; ++k) fold(k, cells[std::min(ids[k], spare)]);
  }

  void finalize(BlockStore& store, Executor& executor) const override {
    const Cell* const cells = reinterpret_cast<const Cell*>(store.frame_column(state_column_));
    // Output addresses from locals: read through the store for every voxel they would be
    // reloaded after each store to an output. A frame output is indexed by the voxel's number;
    // a persistent one lives in the voxel's block, at the column's place in block 0 plus the
    // block's offset.
    std::array<std::byte*, K> base{};
    for (std::size_t j = 0; j < K; ++j) {
      base[j] = kFrameOutput ? store.frame_column(output_columns_[j])
                             : store.block_column(0, output_columns_[j]);
    }
    const std::size_t block_bytes = store.block_bytes();
    const std::uint32_t* const slots = store.active_slots().data();
    const A a = a_;
    const Out initial = initial_;
    const auto finalize_one = [&a](const Cell& c, std::size_t j, Out& out) {
      if constexpr (requires { a.finalize(c.s[j], c.shared, out); }) {
        a.finalize(c.s[j], c.shared, out);
      } else {
        a.finalize(c.s[j], out);
      }
    };
    executor.parallel_for(store.active_count(), 4096, [&](std::size_t begin, std::size_t end) {
      if constexpr (kFrameOutput) {
        // Each value built in a register from the field's initial value (a frame field is set
        // on every active voxel) and stored once. The outputs are columns of their own, apart
        // from the state: no iteration's stores reach another's state, so the loop vectorises.
        std::array<Out*, K> out{};
        for (std::size_t j = 0; j < K; ++j) out[j] = reinterpret_cast<Out*>(base[j]);
        const Out init = initial;  // in a register, not read through the capture per voxel
        const Cell* const state = cells;
#pragma GCC ivdep
        for (std::size_t id = begin; id < end; ++id) {
          for (std::size_t j = 0; j < K; ++j) {
            Out v = init;
            finalize_one(state[id], j, v);
            out[j][id] = v;
          }
        }
      } else {
        for (std::size_t id = begin; id < end; ++id) {
          const std::uint32_t s = slots[id];
          for (std::size_t j = 0; j < K; ++j) {
            finalize_one(
                cells[id], j,
                reinterpret_cast<Out*>(base[j] + BlockStore::block_of(s) *
                                                     block_bytes)[BlockStore::local_of(s)]);
          }
        }
      }
    });
  }

 private:
  A a_;
  Out initial_;
};

/// Instantiates the node for a runtime value type and width; null when A does not take T.
template <class A>
std::unique_ptr<AggregatorNode> make_aggregator_node(const A& a, FieldType type,
                                                     std::size_t width) {
  return visit_field_type(type, [&](auto tag) -> std::unique_ptr<AggregatorNode> {
    using T = decltype(tag);
    if constexpr (AggregatorFor<A, T>) {
      switch (width) {
        case 1:
          return std::make_unique<AggregatorGroup<A, T, 1>>(a);
        case 2:
          return std::make_unique<AggregatorGroup<A, T, 2>>(a);
        case 3:
          return std::make_unique<AggregatorGroup<A, T, 3>>(a);
        default:
          return nullptr;
      }
    } else {
      return nullptr;
    }
  });
}

}  // namespace sc
