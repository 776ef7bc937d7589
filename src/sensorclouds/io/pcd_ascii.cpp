// DATA ascii: one point per line, COUNT values per field in FIELDS order, whitespace-separated.
#include <array>
#include <charconv>
#include <cmath>
#include <cstring>
#include <string>
#include <type_traits>

#include "sensorclouds/io/ascii_numbers.hpp"
#include "sensorclouds/io/pcd_detail.hpp"

namespace sc::io::detail {
namespace {

bool is_separator(char c) {
  return c == ' ' || c == '\t' || c == '\r';
}


// Parses one token into `out` (SIZE bytes).
ParseStatus parse_value(std::string_view token, const PcdField& field, std::byte* out) {
  return visit_value_type(field.type, field.size, [&](auto zero) {
    auto value = zero;
    const ParseStatus status = parse_number(token, value);
    if (status == ParseStatus::kOk) {
      std::memcpy(out, &value, sizeof(value));
    }
    return status;
  });
}

using Tokens = detail::Tokens<is_separator>;

class AsciiDecoder {
 public:
  AsciiDecoder(std::string_view data, PcdHeader& header) : data_(data), header_(header) {}

  void run() {
    check_size();
    for (PcdField& field : header_.fields) {
      field.data.resize(static_cast<std::size_t>(header_.points * field.bytes_per_point()));
    }
    for (std::uint64_t point = 0; point < header_.points; ++point) {
      std::string_view line;
      if (!next_data_line(line)) {
        throw FormatError(cat("data truncated: header declares ", header_.points,
                              " points but the ascii data ends after ", point));
      }
      decode_point(line, point);
    }
    check_nothing_follows();
  }

 private:
  // Every value takes at least one character and one separator, so a file shorter than that
  // cannot hold the declared points; checking first keeps a lying header from costing memory.
  void check_size() {
    declared_data_bytes(header_);
    std::optional<std::uint64_t> values = 0;
    for (const PcdField& field : header_.fields) {
      values = values ? checked_add(*values, field.count) : std::nullopt;
    }
    const auto total = values ? checked_mul(header_.points, *values) : std::nullopt;
    const auto needed = total ? checked_mul(*total, 2) : std::nullopt;
    if (!needed || (*needed > 0 && *needed - 1 > data_.size())) {
      throw FormatError(cat("data truncated: header declares ", header_.points, " points of ",
                            values.value_or(0), " values but only ", data_.size(),
                            " bytes of ascii data follow"));
    }
    values_per_point_ = static_cast<std::size_t>(*values);
  }

  // The next non-blank line, or false at the end of the data.
  bool next_data_line(std::string_view& line) {
    return next_nonblank_line(data_, pos_, line_number_, line);
  }

  void decode_point(std::string_view line, std::uint64_t point) {
    Tokens tokens(line);
    std::size_t column = 0;
    for (PcdField& field : header_.fields) {
      std::byte* values = field.data.data() + point * field.bytes_per_point();
      for (std::size_t element = 0; element < field.count; ++element) {
        const std::string_view token = tokens.next();
        if (token.empty()) {
          throw value_count_error(line);
        }
        ++column;
        decode_value(token, field, values + element * field.size, column);
      }
    }
    if (!tokens.next().empty()) {
      throw value_count_error(line);
    }
  }

  void decode_value(std::string_view token, const PcdField& field, std::byte* out,
                    std::size_t column) const {
    const ParseStatus status = parse_value(token, field, out);
    if (status == ParseStatus::kOk) {
      return;
    }
    // Padding carries no information, and some writers put placeholders there: keep zeros.
    if (field.name == "_") {
      return;
    }
    const std::string where = cat(" at data line ", line_number_, ", column ", column);
    if (status == ParseStatus::kOutOfRange) {
      throw FormatError(cat("value ", in_quotes(token), " is out of range for ",
                            type_name(field.type, field.size), " field ", in_quotes(field.name),
                            where));
    }
    throw FormatError(cat("non-numeric value ", in_quotes(token), where));
  }

  FormatError value_count_error(std::string_view line) const {
    return FormatError(cat("data line ", line_number_, " has ", Tokens::count(line),
                           " values but the fields need ", values_per_point_));
  }

  void check_nothing_follows() {
    std::string_view line;
    if (next_data_line(line)) {
      throw FormatError(cat("more data than the ", header_.points,
                            " points the header declares, at data line ", line_number_));
    }
  }

  std::string_view data_;
  PcdHeader& header_;
  std::size_t values_per_point_ = 0;
  std::size_t pos_ = 0;
  std::size_t line_number_ = 0;
};

// Appends one value; floats use the shortest text that reads back to the same bits.
void append_value(std::string& out, const PcdField& field, const std::byte* bytes) {
  visit_value_type(field.type, field.size, [&](auto zero) {
    auto value = zero;
    std::memcpy(&value, bytes, sizeof(value));
    std::array<char, 64> buffer{};
    const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
    out.append(buffer.data(), result.ptr);
  });
}

}  // namespace

void decode_ascii(std::string_view data, PcdHeader& header) {
  AsciiDecoder(data, header).run();
}

void encode_ascii(const PcdCloud& cloud, std::string& out) {
  for (std::size_t point = 0; point < cloud.size(); ++point) {
    bool first = true;
    for (const PcdField& field : cloud.fields()) {
      const std::byte* values = field.data.data() + point * field.bytes_per_point();
      for (std::size_t element = 0; element < field.count; ++element) {
        if (!first) {
          out += ' ';
        }
        first = false;
        append_value(out, field, values + element * field.size);
      }
    }
    out += '\n';
  }
}

}  // namespace sc::io::detail
