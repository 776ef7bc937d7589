// Numbers and tokens of the ascii formats (PCD DATA ascii, PLY format ascii), shared by their
// decoders.
#pragma once

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <system_error>
#include <type_traits>

namespace sc::io::detail {

enum class ParseStatus { kOk, kNotNumeric, kOutOfRange };

// from_chars reports both overflow and underflow as out of range. Underflow is rounded to a
// signed zero (the nearest value), overflow stays an error; a wider type tells them apart.
template <class T>
inline bool is_underflow(std::string_view token) {
  const char* last = token.data() + token.size();
  if constexpr (std::is_same_v<T, float>) {
    double wide = 0;
    const auto result = std::from_chars(token.data(), last, wide);
    if (result.ec == std::errc{}) {
      return std::fabs(wide) < 1;
    }
  }
  long double wider = 0;
  const auto result = std::from_chars(token.data(), last, wider);
  return result.ec == std::errc{} && std::fabs(wider) < 1;
}

template <class T>
inline ParseStatus parse_number(std::string_view token, T& value) {
  // from_chars does not accept the leading '+' that some writers emit.
  if (token.size() > 1 && token[0] == '+' && token[1] != '+' && token[1] != '-') {
    token.remove_prefix(1);
  }
  const char* last = token.data() + token.size();
  const auto [end, ec] = std::from_chars(token.data(), last, value);
  if (ec == std::errc::invalid_argument || end != last) {
    if constexpr (std::is_unsigned_v<T>) {
      // "-3" for an unsigned field is a number, just not one that fits.
      std::int64_t negative = 0;
      const auto [neg_end, neg_ec] = std::from_chars(token.data(), last, negative);
      if (neg_end == last && (neg_ec == std::errc::result_out_of_range || negative < 0)) {
        return ParseStatus::kOutOfRange;
      }
    }
    return ParseStatus::kNotNumeric;
  }
  if (ec == std::errc::result_out_of_range) {
    if constexpr (std::is_floating_point_v<T>) {
      if (is_underflow<T>(token)) {
        value = token.front() == '-' ? -T{0} : T{0};
        return ParseStatus::kOk;
      }
    }
    return ParseStatus::kOutOfRange;
  }
  return ParseStatus::kOk;
}

// Splits one data line into tokens separated by characters for which IsSeparator holds.
template <bool (*IsSeparator)(char)>
class Tokens {
 public:
  explicit Tokens(std::string_view line) : line_(line) {}

  // The next token, or an empty view at the end of the line.
  std::string_view next() {
    while (pos_ < line_.size() && IsSeparator(line_[pos_])) {
      ++pos_;
    }
    const std::size_t start = pos_;
    while (pos_ < line_.size() && !IsSeparator(line_[pos_])) {
      ++pos_;
    }
    return line_.substr(start, pos_ - start);
  }

  static std::size_t count(std::string_view line) {
    Tokens tokens(line);
    std::size_t n = 0;
    while (!tokens.next().empty()) {
      ++n;
    }
    return n;
  }

 private:
  std::string_view line_;
  std::size_t pos_ = 0;
};

}  // namespace sc::io::detail
