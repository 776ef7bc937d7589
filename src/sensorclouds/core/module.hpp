// What a module must provide. A module is a small value type: parameters as plain members, a
// static `contract`, and a kernel operator(). Optional members refine how the framework runs it.
//
//  - Point-driven inserter: `void operator()(const PointInput<C>&, PointOutput<C>&,
//    const InsertContext&) const`; must call out.place() once per point.
//  - Processor: `void operator()(VoxelView<C>&) const` (or non-const with `parallel = false`).
//    Optional: `static constexpr ProcessorScope scope` (default: active voxels),
//    `std::vector<std::string> extra_reads() const` (fields named at registration).
//  - Any module: `static constexpr std::string_view name`, and
//    `std::vector<std::pair<std::string, std::string>> bindings() const` mapping a contract slot
//    name to the model field it stands for (default: the slot's own name).
//
// Kernels are plain functions of their view: no virtual calls, no exceptions, no allocation and
// no I/O inside, so the framework can run them on many threads (and later other backends).
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "sensorclouds/core/contract.hpp"
#include "sensorclouds/core/view.hpp"

namespace sc {

enum class ProcessorScope {
  active,  // the voxels touched this cycle
  all,     // every voxel of every allocated block
};

template <class M>
concept HasContract = requires {
  typename M::contract;
}
&&contract_is_well_formed<typename M::contract>();

template <class I>
concept PointInserterModule = HasContract<I> &&
    requires(const I& i, const PointInput<typename I::contract>& in,
             PointOutput<typename I::contract>& out, const InsertContext& ctx) {
  i(in, out, ctx);
};

template <class P>
concept ProcessorModule = HasContract<P> &&
    requires(P& p, VoxelView<typename P::contract, false>& v,
             VoxelView<typename P::contract, true>& d) {
  p(v);
  p(d);
};

using Bindings = std::vector<std::pair<std::string, std::string>>;

template <class M>
std::string_view module_name() {
  if constexpr (requires { M::name; }) {
    return M::name;
  } else {
    return "module";
  }
}

template <class M>
Bindings bindings_of(const M& m) {
  if constexpr (requires { m.bindings(); }) {
    return m.bindings();
  } else {
    return {};
  }
}

}  // namespace sc
