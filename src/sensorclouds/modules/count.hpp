// Number of values inserted into a voxel this cycle, whatever their type.
#pragma once

#include <cstdint>
#include <string_view>

#include "sensorclouds/core/field_type.hpp"

namespace sc {

struct Count {
  static constexpr std::string_view name = "count";
  template <class T>
  static constexpr bool accepts = FieldValue<T>;
  template <class T>
  using Output = std::uint32_t;
  template <class T>
  struct State {
    std::uint32_t count = 0;
  };

  template <class T>
  void accumulate(State<T>& s, const T& /*v*/, float /*weight*/) const {
    ++s.count;
  }
  template <class T>
  void finalize(const State<T>& s, std::uint32_t& out) const {
    out = s.count;
  }
};

}  // namespace sc
