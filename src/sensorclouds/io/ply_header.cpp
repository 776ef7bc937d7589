// The PLY header: "ply", a format line, comment/obj_info lines, and elements with their
// properties, up to "end_header". Parsing checks each line as it comes, then the whole.
#include <algorithm>
#include <charconv>
#include <string>

#include "sensorclouds/io/ascii_numbers.hpp"
#include "sensorclouds/io/ply_detail.hpp"

namespace sc::io::detail {
namespace {

std::string_view strip_cr(std::string_view line) {
  if (!line.empty() && line.back() == '\r') {
    line.remove_suffix(1);
  }
  return line;
}

// The text after the keyword and one separator, as "comment" and "obj_info" lines carry it.
std::string rest_after_keyword(std::string_view line, std::string_view keyword) {
  const std::size_t start = line.find(keyword) + keyword.size();
  std::string_view rest = line.substr(start);
  if (!rest.empty() && (rest.front() == ' ' || rest.front() == '\t')) {
    rest.remove_prefix(1);
  }
  return std::string(rest);
}

std::optional<PlyType> parse_type(std::string_view name) {
  struct Spelling {
    std::string_view classic, sized;
    PlyType type;
  };
  static constexpr Spelling kSpellings[] = {
      {"char", "int8", PlyType::kInt8},        {"uchar", "uint8", PlyType::kUint8},
      {"short", "int16", PlyType::kInt16},     {"ushort", "uint16", PlyType::kUint16},
      {"int", "int32", PlyType::kInt32},       {"uint", "uint32", PlyType::kUint32},
      {"float", "float32", PlyType::kFloat32}, {"double", "float64", PlyType::kFloat64},
  };
  for (const Spelling& spelling : kSpellings) {
    if (name == spelling.classic || name == spelling.sized) {
      return spelling.type;
    }
  }
  return std::nullopt;
}

bool has_control_characters(std::string_view name) {
  return std::any_of(name.begin(), name.end(), [](char c) {
    const auto byte = static_cast<unsigned char>(c);
    return byte < 0x20 || byte == 0x7f;
  });
}

class HeaderParser {
 public:
  explicit HeaderParser(std::string_view file) : file_(file) {}

  PlyHeader run() {
    std::string_view line;
    if (!next_line(line) || strip_cr(line) != "ply") {
      throw FormatError("not a PLY file: the first line is not 'ply'", 1);
    }
    while (next_line(line)) {
      const std::vector<std::string_view> tokens = split_tokens(line);
      if (tokens.empty()) {
        continue;
      }
      const std::string_view keyword = tokens.front();
      const std::span<const std::string_view> values = std::span(tokens).subspan(1);
      if (keyword == "end_header") {
        finish();
        return std::move(header_);
      }
      if (keyword == "format") {
        parse_format(values);
      } else if (keyword == "comment") {
        header_.comments.push_back(rest_after_keyword(strip_cr(line), keyword));
      } else if (keyword == "obj_info") {
        header_.obj_info.push_back(rest_after_keyword(strip_cr(line), keyword));
      } else if (keyword == "element") {
        parse_element(values);
      } else if (keyword == "property") {
        parse_property(values);
      } else {
        fail(cat("unknown header keyword ", in_quotes(keyword)));
      }
    }
    throw FormatError(cat("missing end_header line: the header ends after line ", line_));
  }

 private:
  // The next line without its '\n'; false at the end of the file.
  bool next_line(std::string_view& line) {
    if (pos_ >= file_.size()) {
      return false;
    }
    ++line_;
    const std::size_t newline = file_.find('\n', pos_);
    const std::size_t end = newline == std::string_view::npos ? file_.size() : newline;
    line = file_.substr(pos_, end - pos_);
    pos_ = newline == std::string_view::npos ? file_.size() : newline + 1;
    return true;
  }

  [[noreturn]] void fail(const std::string& problem) const { throw FormatError(problem, line_); }

  void parse_format(std::span<const std::string_view> values) {
    if (format_line_ != 0) {
      fail(cat("duplicate format line (first on line ", format_line_, ")"));
    }
    if (values.size() != 2) {
      fail(cat("format needs an encoding and a version, not ", values.size(), " values"));
    }
    if (values[0] == "ascii") {
      header_.format = PlyFormat::kAscii;
    } else if (values[0] == "binary_little_endian") {
      header_.format = PlyFormat::kBinaryLittleEndian;
    } else if (values[0] == "binary_big_endian") {
      header_.format = PlyFormat::kBinaryBigEndian;
    } else {
      fail(cat("unknown format ", in_quotes(values[0])));
    }
    if (values[1] != "1.0") {
      fail(cat("unsupported PLY version ", in_quotes(values[1]), " (only 1.0)"));
    }
    format_line_ = line_;
  }

  void parse_element(std::span<const std::string_view> values) {
    if (values.size() != 2) {
      fail(cat("element needs a name and a count, not ", values.size(), " values"));
    }
    PlyElement element{std::string(values[0]), 0, {}, line_};
    const std::string_view count = values[1];
    if (!count.empty() && count.front() == '-') {
      fail(cat("negative count ", in_quotes(count), " for element ", in_quotes(values[0])));
    }
    const auto [end, ec] =
        std::from_chars(count.data(), count.data() + count.size(), element.count);
    if (ec == std::errc::result_out_of_range) {
      fail(cat("count ", in_quotes(count), " of element ", in_quotes(values[0]), " is too large"));
    }
    if (ec != std::errc{} || end != count.data() + count.size()) {
      fail(cat("count ", in_quotes(count), " of element ", in_quotes(values[0]),
               " is not a whole number"));
    }
    if (element.name == "vertex") {
      if (header_.vertex) {
        fail(cat("duplicate vertex element (first on line ", header_.elements[*header_.vertex].line,
                 ")"));
      }
      header_.vertex = header_.elements.size();
    }
    header_.elements.push_back(std::move(element));
  }

  PlyType type_or_fail(std::string_view name, std::string_view property) const {
    const std::optional<PlyType> type = parse_type(name);
    if (!type) {
      fail(cat("unknown property type ", in_quotes(name), " for property ", in_quotes(property)));
    }
    return *type;
  }

  void parse_property(std::span<const std::string_view> values) {
    if (header_.elements.empty()) {
      fail("property before any element");
    }
    PlyElement& element = header_.elements.back();
    PlyProperty property;
    if (!values.empty() && values[0] == "list") {
      if (values.size() != 4) {
        fail(cat("list property needs a count type, an item type and a name, not ",
                 values.size() - 1, " values"));
      }
      property.name = std::string(values[3]);
      property.is_list = true;
      property.count_type = type_or_fail(values[1], values[3]);
      property.type = type_or_fail(values[2], values[3]);
      if (property.count_type == PlyType::kFloat32 || property.count_type == PlyType::kFloat64) {
        fail(cat("list count type of property ", in_quotes(values[3]), " is ",
                 ply_type_name(property.count_type), ", not an integer type"));
      }
    } else {
      if (values.size() != 2) {
        fail(cat("property needs a type and a name, not ", values.size(), " values"));
      }
      property.name = std::string(values[1]);
      property.type = type_or_fail(values[0], values[1]);
    }
    if (has_control_characters(property.name)) {
      fail(cat("property name ", in_quotes(property.name), " contains control characters"));
    }
    const bool duplicate =
        std::any_of(element.properties.begin(), element.properties.end(),
                    [&](const PlyProperty& other) { return other.name == property.name; });
    if (duplicate) {
      fail(cat("duplicate property ", in_quotes(property.name), " in element ",
               in_quotes(element.name)));
    }
    element.properties.push_back(std::move(property));
  }

  void finish() {
    if (format_line_ == 0) {
      fail("missing format line");
    }
    for (const PlyElement& element : header_.elements) {
      if (element.count > 0 && element.properties.empty()) {
        throw FormatError(cat("element ", in_quotes(element.name), " declares ", element.count,
                              " items but no properties"),
                          element.line);
      }
    }
    header_.data_offset = pos_;
    header_.data_line = line_ + 1;
  }

  std::string_view file_;
  std::size_t pos_ = 0;
  std::size_t line_ = 0;
  std::size_t format_line_ = 0;
  PlyHeader header_;
};

std::string_view format_name(PlyFormat format) {
  switch (format) {
    case PlyFormat::kAscii:
      return "ascii";
    case PlyFormat::kBinaryLittleEndian:
      return "binary_little_endian";
    case PlyFormat::kBinaryBigEndian:
      break;
  }
  return "binary_big_endian";
}

void append_lines(std::string& out, std::string_view keyword,
                  const std::vector<std::string>& lines) {
  for (std::size_t i = 0; i < lines.size(); ++i) {
    if (lines[i].find_first_of("\r\n") != std::string::npos) {
      throw FormatError(cat(keyword, " ", i + 1, " contains a line break"));
    }
    out.append(keyword).append(lines[i].empty() ? "" : " ").append(lines[i]).push_back('\n');
  }
}

}  // namespace

bool PlyElement::has_lists() const noexcept {
  return std::any_of(properties.begin(), properties.end(),
                     [](const PlyProperty& property) { return property.is_list; });
}

std::uint64_t PlyElement::min_item_bytes() const noexcept {
  std::uint64_t bytes = 0;
  for (const PlyProperty& property : properties) {
    bytes += ply_type_size(property.is_list ? property.count_type : property.type);
  }
  return bytes;
}

PlyHeader parse_ply_header(std::string_view file) {
  return HeaderParser(file).run();
}

PlyCloud make_vertex_cloud(const PlyHeader& header) {
  if (!header.vertex) {
    return PlyCloud();
  }
  const PlyElement& vertex = header.elements[*header.vertex];
  PlyCloud cloud(static_cast<std::size_t>(vertex.count));
  for (const PlyProperty& property : vertex.properties) {
    if (!property.is_list) {
      cloud.add_zero_column(property.name, property.type);
    }
  }
  return cloud;
}

std::byte* column_bytes(PlyCloud& cloud, const PlyColumn& column) {
  return visit_ply_type(column.type, [&](auto zero) {
    return reinterpret_cast<std::byte*>(cloud.mutable_column<decltype(zero)>(column.name).data());
  });
}

std::vector<std::byte*> element_targets(const PlyHeader& header, std::size_t e, PlyCloud& cloud) {
  const PlyElement& element = header.elements[e];
  std::vector<std::byte*> targets(element.properties.size(), nullptr);
  if (header.vertex != e) {
    return targets;
  }
  for (std::size_t p = 0; p < element.properties.size(); ++p) {
    if (const PlyColumn* column = cloud.find(element.properties[p].name);
        column != nullptr && !element.properties[p].is_list) {
      targets[p] = column_bytes(cloud, *column);
    }
  }
  return targets;
}

std::string format_ply_header(const PlyCloud& cloud, PlyFormat format) {
  std::string out = "ply\nformat ";
  out.append(format_name(format)).append(" 1.0\n");
  append_lines(out, "comment", cloud.comments());
  append_lines(out, "obj_info", cloud.obj_info());
  out.append(cat("element vertex ", cloud.size(), '\n'));
  for (const PlyColumn& column : cloud.columns()) {
    out.append("property ").append(ply_type_name(column.type)).append(" ");
    out.append(column.name).push_back('\n');
  }
  out.append("end_header\n");
  return out;
}

}  // namespace sc::io::detail
