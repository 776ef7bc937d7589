// Module contracts: the fields a module reads from its input and the model, and those it writes.
//
// A contract is a list of slots. Each slot has a compile-time name, a value type and a role. A
// kernel reaches fields only through a view built from its contract (see view.hpp), so touching
// an undeclared field, or writing a field declared as input, fails to compile. At registration a
// slot can be bound to a model field of another name (e.g. RangeFilter's "value" slot to
// "temperature"); the pipeline build then checks the whole graph of bound names.
#pragma once

#include <array>
#include <cstddef>
#include <string_view>
#include <tuple>

#include "sensorclouds/core/field_type.hpp"
#include "sensorclouds/core/fixed_string.hpp"

namespace sc {

enum class Role : std::uint8_t {
  data_in,    // a column of the incoming frame (inserters only)
  model_in,   // a model field read
  model_out,  // a model field written (through its aggregator, for inserters)
};

template <FixedString Name, FieldValue T>
struct DataIn {
  static constexpr auto name = Name;
  static constexpr Role role = Role::data_in;
  using type = T;
};
template <FixedString Name, FieldValue T>
struct ModelIn {
  static constexpr auto name = Name;
  static constexpr Role role = Role::model_in;
  using type = T;
};
template <FixedString Name, FieldValue T>
struct ModelOut {
  static constexpr auto name = Name;
  static constexpr Role role = Role::model_out;
  using type = T;
};

/// Runtime description of one slot, for the pipeline build.
struct SlotInfo {
  std::string_view name;
  FieldType type;
  Role role;
};

template <class... Slots>
struct Contract {
  static constexpr std::size_t size = sizeof...(Slots);
  static constexpr std::array<SlotInfo, size> slots{
      SlotInfo{Slots::name.view(), field_type_of<typename Slots::type>(), Slots::role}...};

  /// Index of the slot with this role and name, or `size` when the contract lacks it.
  template <Role R, FixedString Name>
  static constexpr std::size_t index_of() {
    for (std::size_t i = 0; i < size; ++i) {
      if (slots[i].role == R && slots[i].name == Name.view()) return i;
    }
    return size;
  }
  template <FixedString Name>
  static constexpr bool declares_any() {
    for (std::size_t i = 0; i < size; ++i) {
      if (slots[i].name == Name.view()) return true;
    }
    return false;
  }

  template <std::size_t I>
  using slot_type = std::tuple_element_t<I, std::tuple<typename Slots::type...>>;
};

/// Checks made once per contract type: no slot declared twice with the same role.
template <class C>
constexpr bool contract_is_well_formed() {
  for (std::size_t i = 0; i < C::size; ++i) {
    for (std::size_t j = i + 1; j < C::size; ++j) {
      if (C::slots[i].role == C::slots[j].role && C::slots[i].name == C::slots[j].name)
        return false;
    }
  }
  return true;
}

}  // namespace sc
