// Minimum, maximum and latest of the values inserted into a voxel this cycle.
#pragma once

#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string_view>
#include <type_traits>

#include "sensorclouds/core/field_type.hpp"

namespace sc {
namespace detail {

template <class T>
concept Ordered = FieldValue<T> && std::is_arithmetic_v<T>;

/// Keeps the value that `better` prefers. NaN values are ignored (they carry no reading).
template <class Better>
struct Extremum {
  template <class U>
  static constexpr bool accepts = Ordered<U>;
  template <class U>
  using Output = U;
  template <class U>
  struct State {
    U value{};
    bool set = false;
  };
  template <class U>
  void accumulate(State<U>& s, const U& v, float /*weight*/) const {
    if constexpr (std::is_floating_point_v<U>) {
      if (std::isnan(v)) return;
    }
    if (!s.set || Better{}(v, s.value)) s.value = v;
    s.set = true;
  }
  template <class U>
  void finalize(const State<U>& s, U& out) const {
    if (s.set) out = s.value;
  }
};

}  // namespace detail

struct Min : detail::Extremum<std::less<>> {
  static constexpr std::string_view name = "min";
};
struct Max : detail::Extremum<std::greater<>> {
  static constexpr std::string_view name = "max";
};

/// The value of the last point inserted (in the order the inserters run and points arrive).
struct Latest {
  static constexpr std::string_view name = "latest";
  template <class T>
  static constexpr bool accepts = FieldValue<T>;
  template <class T>
  using Output = T;
  template <class T>
  struct State {
    T value{};
    bool set = false;
  };
  template <class T>
  void accumulate(State<T>& s, const T& v, float /*weight*/) const {
    s.value = v;
    s.set = true;
  }
  template <class T>
  void finalize(const State<T>& s, T& out) const {
    if (s.set) out = s.value;
  }
};

}  // namespace sc
