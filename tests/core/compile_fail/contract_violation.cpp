// Compiled by CTest once per SC_VIOLATION: 0 must compile, every other value must fail to
// compile with the contract's static_assert message (see tests/core/CMakeLists.txt).
#include <cstdint>
#include <string_view>

#include "sensorclouds/core/inserter_node.hpp"
#include "sensorclouds/core/module.hpp"
#include "sensorclouds/core/processor_node.hpp"

namespace {

struct Filter {
  static constexpr std::string_view name = "filter";
  using contract =
      sc::Contract<sc::ModelIn<"temperature", float>, sc::ModelOut<"human", std::uint8_t>>;
  template <class V>
  void operator()(V& v) const {
#if SC_VIOLATION == 1
    const float x = v.template read<"x">();  // reads a field the contract does not declare
#elif SC_VIOLATION == 2
    v.template write<"temperature">(1.0f);  // writes a field declared only as input
    const float x = 0.0f;
#elif SC_VIOLATION == 3
    const float x = static_cast<float>(v.template read<"human">());  // reads its output
#else
    const float x = v.template read<"temperature">();
#endif
#if SC_VIOLATION == 6
    v.template write<"human">(x * 0.01);  // a double into a u8 field
#elif SC_VIOLATION == 7
    v.template write<"human">(x > 36.0f);  // a bool into a u8 field
#else
    v.template write<"human">(sc::field_cast<std::uint8_t>(x > 36.0f));
#endif
  }
};

struct Inserter {
  static constexpr std::string_view name = "inserter";
  using contract = sc::Contract<sc::DataIn<"x", float>, sc::ModelOut<"x", float>>;
  template <class In, class Out>
  void operator()(const In& in, Out& out, const sc::InsertContext&) const {
#if SC_VIOLATION == 4
    const float y = in.template read<"y">();  // a frame field the contract does not declare
#else
    const float y = 0.0f;
#endif
    out.place({in.template read<"x">(), y, 0.0f});
#if SC_VIOLATION == 5
    out.template write<"z">(y);  // a model output the contract does not declare
#elif SC_VIOLATION == 8
    out.template write<"x">(1);  // an int into an f32 field
#else
    out.template write<"x">(in.template read<"x">());
#endif
  }
};

}  // namespace

// Instantiating the framework's nodes compiles the kernels against their views.
template class sc::ProcessorNodeImpl<Filter>;
template class sc::PointInserterNode<Inserter>;
