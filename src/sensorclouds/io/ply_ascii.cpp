// format ascii: one element item per line, its properties in header order, whitespace-separated;
// a list is its count followed by that many values.
#include <array>
#include <charconv>
#include <cmath>
#include <cstring>
#include <string>
#include <type_traits>

#include "sensorclouds/io/ascii_numbers.hpp"
#include "sensorclouds/io/ply_detail.hpp"

namespace sc::io::detail {
namespace {

bool is_separator(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f';
}


using Tokens = detail::Tokens<is_separator>;

class AsciiDecoder {
 public:
  AsciiDecoder(std::string_view data, const PlyHeader& header)
      : data_(data), header_(header), line_number_(header.data_line - 1) {}

  PlyCloud run() {
    check_size();
    PlyCloud cloud = make_vertex_cloud(header_);
    for (std::size_t e = 0; e < header_.elements.size(); ++e) {
      const PlyElement& element = header_.elements[e];
      const std::vector<std::byte*> targets = element_targets(header_, e, cloud);
      for (std::uint64_t item = 0; item < element.count; ++item) {
        std::string_view line;
        if (!next_data_line(line)) {
          throw FormatError(cat("data truncated: element ", in_quotes(element.name), " declares ",
                                element.count, " items but the ascii data ends after ", item));
        }
        decode_item(line, element, targets, static_cast<std::size_t>(item));
      }
    }
    std::string_view line;
    if (next_data_line(line)) {
      throw FormatError("more data than the header's elements declare", line_number_);
    }
    return cloud;
  }

 private:
  // Every property takes at least one value of one character plus a separator, so a file shorter
  // than that cannot hold the declared items; checking first keeps a lying header from costing
  // memory.
  void check_size() const {
    std::optional<std::uint64_t> values = 0;
    for (const PlyElement& element : header_.elements) {
      const auto item_values = checked_mul(element.count, element.properties.size());
      values = values && item_values ? checked_add(*values, *item_values) : std::nullopt;
    }
    const auto needed = values ? checked_mul(*values, 2) : std::nullopt;
    if (!needed || (*needed > 0 && *needed - 1 > data_.size())) {
      throw FormatError(cat("data truncated: the header declares at least ",
                            values ? cat(*values) : std::string("2^64"), " ascii values but only ",
                            data_.size(), " bytes follow it"));
    }
  }

  // The next non-blank line, or false at the end of the data.
  bool next_data_line(std::string_view& line) {
    return next_nonblank_line(data_, pos_, line_number_, line);
  }

  void decode_item(std::string_view line, const PlyElement& element,
                   const std::vector<std::byte*>& targets, std::size_t item) const {
    Tokens tokens(line);
    std::size_t column = 0;
    const auto next = [&](const PlyProperty& property) {
      const std::string_view token = tokens.next();
      if (token.empty()) {
        fail(cat("line has ", Tokens::count(line), " values but element ", in_quotes(element.name),
                 " needs more (property ", in_quotes(property.name), " is missing)"));
      }
      ++column;
      return token;
    };
    for (std::size_t p = 0; p < element.properties.size(); ++p) {
      const PlyProperty& property = element.properties[p];
      if (!property.is_list) {
        std::byte* out =
            targets[p] == nullptr ? nullptr : targets[p] + item * ply_type_size(property.type);
        const std::string_view token = next(property);
        parse_into(token, property.type, property, column, out);
        continue;
      }
      std::byte count_bytes[8] = {};
      const std::string_view count_token = next(property);
      parse_into(count_token, property.count_type, property, column, count_bytes);
      const std::int64_t count = visit_ply_type(property.count_type, [&](auto zero) {
        std::memcpy(&zero, count_bytes, sizeof(zero));
        return static_cast<std::int64_t>(zero);
      });
      if (count < 0) {
        fail(cat("negative list count ", in_quotes(count_token), " for property ",
                 in_quotes(property.name)));
      }
      for (std::int64_t k = 0; k < count; ++k) {
        const std::string_view token = next(property);
        parse_into(token, property.type, property, column, nullptr);
      }
    }
    if (!tokens.next().empty()) {
      fail(cat("line has ", Tokens::count(line), " values but element ", in_quotes(element.name),
               " needs ", column));
    }
  }

  // Parses one token as `type`; stores it at `out` unless out is nullptr.
  void parse_into(std::string_view token, PlyType type, const PlyProperty& property,
                  std::size_t column, std::byte* out) const {
    const ParseStatus status = visit_ply_type(type, [&](auto zero) {
      auto value = zero;
      const ParseStatus parsed = parse_number(token, value);
      if (parsed == ParseStatus::kOk && out != nullptr) {
        std::memcpy(out, &value, sizeof(value));
      }
      return parsed;
    });
    if (status == ParseStatus::kOutOfRange) {
      fail(cat("value ", in_quotes(token), " is out of range for ", ply_type_name(type),
               " property ", in_quotes(property.name), " (column ", column, ")"));
    }
    if (status == ParseStatus::kNotNumeric) {
      fail(cat("non-numeric value ", in_quotes(token), " for property ", in_quotes(property.name),
               " (column ", column, ")"));
    }
  }

  [[noreturn]] void fail(const std::string& problem) const {
    throw FormatError(problem, line_number_);
  }

  std::string_view data_;
  const PlyHeader& header_;
  std::size_t pos_ = 0;
  std::size_t line_number_;
};

// Appends one value; floats use the shortest text that reads back to the same bits.
void append_value(std::string& out, PlyType type, const std::byte* bytes) {
  visit_ply_type(type, [&](auto zero) {
    auto value = zero;
    std::memcpy(&value, bytes, sizeof(value));
    std::array<char, 64> buffer{};
    // to_chars writes char-sized integers as numbers, not characters.
    const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
    out.append(buffer.data(), result.ptr);
  });
}

}  // namespace

PlyCloud decode_ply_ascii(std::string_view data, const PlyHeader& header) {
  return AsciiDecoder(data, header).run();
}

void encode_ply_ascii(const PlyCloud& cloud, std::string& out) {
  const auto columns = cloud.columns();
  for (std::size_t vertex = 0; vertex < cloud.size(); ++vertex) {
    for (std::size_t c = 0; c < columns.size(); ++c) {
      if (c > 0) {
        out += ' ';
      }
      const std::size_t size = ply_type_size(columns[c].type);
      append_value(out, columns[c].type, columns[c].data.data() + vertex * size);
    }
    out += '\n';
  }
}

}  // namespace sc::io::detail
