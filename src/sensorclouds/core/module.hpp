// What a module must provide. A module is a small value type: parameters as plain (non-static)
// data members, a static `contract` (aggregators: their state types instead), and a kernel.
// Optional members refine how the framework runs it; they are found by name, so every public
// member function, static member and member type of a module must be one listed here:
// scripts/check_modules.py (run by the tests over every module of the repository) reports any
// other, e.g. a misspelled hook, which the framework would otherwise silently ignore.
//
//  - Any module: `static constexpr std::string_view name`, and
//    `std::vector<std::pair<std::string, std::string>> bindings() const` mapping a contract
//    slot name to the model field it stands for (default: the slot's own name).
//  - Point-driven inserter (Device::register_inserter): `using contract` with DataIn slots and
//    ModelOut slots; `void operator()(const PointInput<C>&, PointOutput<C>&,
//    const InsertContext&) const`, calling out.place() once per point.
//  - Ray inserter (register_inserter; the framework walks the rays, OccupancyRays):
//    `static constexpr bool casts_rays = true`, data members `hit`, `miss` (u8),
//    `max_range_m` (double) and `stop_after_cleared` (int), DataIn x, y, z.
//  - Voxel-driven (projection) inserter (register_inserter; ThermalProjection): data members
//    `intrinsics` (PinholeIntrinsics) and `occlusion_margin_m` (float), ModelIn x, y, z;
//    `void operator()(VoxelView<C>&, const PixelInput<C>&) const`.
//  - Processor (SensorCloud::register_processor): `void operator()(VoxelView<C>&) const` (or
//    non-const with `parallel = false`). Optional: `static constexpr ProcessorScope scope`
//    (default: active voxels), `static constexpr bool parallel` (default true),
//    `std::vector<std::string> extra_reads() const` (fields named at registration),
//    `void prepare(const std::vector<FieldType>& extra_types)` (once, after the build, with the
//    extra fields' types), `void begin_cycle()` (before each cycle's pass).
//  - Aggregator (SensorCloud::register_aggregator, aggregator.hpp): `template <class T> static
//    constexpr bool accepts`, `template <class T> using Output`, `template <class T> struct
//    State`, `void accumulate(State<T>&, const T&, float weight) const`, and
//    `void finalize(const State<T>&, Output<T>&) const` or, with a `struct Shared` (one state
//    for all the fields of a registration) and `void share(Shared&, float weight) const`,
//    `void finalize(const State<T>&, const Shared&, Output<T>&) const`. Optional:
//    `static constexpr bool persistent` (the field outlives the cycle), `template <class T>
//    static Output<T> initial()` (a new voxel's value), `void prepare()` (at registration).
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
