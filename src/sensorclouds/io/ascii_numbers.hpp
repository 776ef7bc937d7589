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
#include <vector>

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

// Whether a line holds only spaces, tabs, carriage returns, vertical tabs and form feeds.
inline bool is_blank(std::string_view text) {
  for (const char c : text) {
    if (c != ' ' && c != '\t' && c != '\r' && c != '\v' && c != '\f') return false;
  }
  return true;
}

// The next non-blank line of `data` from `pos` (advanced past it), counting every line read in
// `line_number`; false at the end of the data.
inline bool next_nonblank_line(std::string_view data, std::size_t& pos, std::size_t& line_number,
                               std::string_view& line) {
  while (pos < data.size()) {
    ++line_number;
    const std::size_t newline = data.find('\n', pos);
    const std::size_t end = newline == std::string_view::npos ? data.size() : newline;
    line = data.substr(pos, end - pos);
    pos = newline == std::string_view::npos ? data.size() : newline + 1;
    if (!is_blank(line)) return true;
  }
  return false;
}

// The whitespace of header lines: space, tab, CR, vertical tab, form feed.
inline bool is_header_space(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}

// A header line's whitespace-separated words.
inline std::vector<std::string_view> split_tokens(std::string_view text) {
  std::vector<std::string_view> tokens;
  Tokens<is_header_space> words(text);
  for (std::string_view t = words.next(); !t.empty(); t = words.next()) tokens.push_back(t);
  return tokens;
}

}  // namespace sc::io::detail
