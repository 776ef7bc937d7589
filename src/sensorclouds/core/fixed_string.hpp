// A string usable as a template argument, so contracts can name fields at compile time.
#pragma once

#include <algorithm>
#include <cstddef>
#include <string_view>

namespace sc {

template <std::size_t N>
struct FixedString {
  char chars[N]{};
  constexpr FixedString(const char (&s)[N]) {
    std::copy_n(s, N, chars);
  }  // NOLINT: implicit by design
  constexpr std::string_view view() const { return {chars, N - 1}; }
  template <std::size_t M>
  constexpr bool operator==(const FixedString<M>& other) const {
    return view() == other.view();
  }
};

}  // namespace sc
