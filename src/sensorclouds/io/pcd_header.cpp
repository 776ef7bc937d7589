// The PCD header: parsing (two passes: collect the keyword lines, then validate them against each
// other) and formatting.
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <string>
#include <unordered_set>

#include "sensorclouds/io/ascii_numbers.hpp"
#include "sensorclouds/io/pcd_detail.hpp"

namespace sc::io::detail {
namespace {

// PCD stores WIDTH, HEIGHT and POINTS as 32-bit unsigned values.
constexpr std::uint64_t kMaxDimension = std::numeric_limits<std::uint32_t>::max();

// One keyword line of the header; line == 0 means the keyword did not appear.
struct Entry {
  std::vector<std::string_view> values;
  std::size_t line = 0;
  bool present() const { return line != 0; }
};

// The header lines by keyword, before any cross-checking.
struct RawHeader {
  Entry version, fields, size, type, count, width, height, viewpoint, points, data;
  std::size_t data_offset = 0;
};

Entry* entry_for(RawHeader& raw, std::string_view keyword) {
  if (keyword == "VERSION") {
    return &raw.version;
  }
  // COLUMNS is the pre-0.6 name of FIELDS.
  if (keyword == "FIELDS" || keyword == "COLUMNS") {
    return &raw.fields;
  }
  if (keyword == "SIZE") {
    return &raw.size;
  }
  if (keyword == "TYPE") {
    return &raw.type;
  }
  if (keyword == "COUNT") {
    return &raw.count;
  }
  if (keyword == "WIDTH") {
    return &raw.width;
  }
  if (keyword == "HEIGHT") {
    return &raw.height;
  }
  if (keyword == "VIEWPOINT") {
    return &raw.viewpoint;
  }
  if (keyword == "POINTS") {
    return &raw.points;
  }
  if (keyword == "DATA") {
    return &raw.data;
  }
  return nullptr;
}

// Reads lines up to and including DATA; a header without DATA is an error because there is no
// way to tell where its data would start.
RawHeader collect_lines(std::string_view file) {
  RawHeader raw;
  std::size_t pos = 0;
  std::size_t line = 0;
  while (pos < file.size()) {
    ++line;
    const std::size_t newline = file.find('\n', pos);
    const std::size_t end = newline == std::string_view::npos ? file.size() : newline;
    std::string_view text = file.substr(pos, end - pos);
    pos = newline == std::string_view::npos ? file.size() : newline + 1;
    text = text.substr(0, text.find('#'));
    std::vector<std::string_view> tokens = split_tokens(text);
    if (tokens.empty()) {
      continue;
    }
    Entry* entry = entry_for(raw, tokens.front());
    if (entry == nullptr) {
      throw FormatError(cat("unknown header keyword ", in_quotes(tokens.front())), line);
    }
    if (entry->present()) {
      throw FormatError(
          cat("duplicate ", tokens.front(), " line (first on line ", entry->line, ")"), line);
    }
    entry->values.assign(tokens.begin() + 1, tokens.end());
    entry->line = line;
    if (entry == &raw.data) {
      raw.data_offset = pos;
      return raw;
    }
  }
  throw FormatError(cat("missing DATA line: the header ends after line ", line, " without one"));
}

std::string_view single_value(const Entry& entry, const char* keyword) {
  if (entry.values.size() != 1) {
    throw FormatError(cat(keyword, " needs one value, not ", entry.values.size()), entry.line);
  }
  return entry.values.front();
}

std::uint64_t parse_unsigned(std::string_view token, const std::string& what, std::uint64_t max,
                             std::size_t line) {
  if (!token.empty() && token.front() == '-') {
    throw FormatError(cat("negative ", what, " ", in_quotes(token)), line);
  }
  std::uint64_t value = 0;
  const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), value);
  if (ec == std::errc::invalid_argument || end != token.data() + token.size()) {
    throw FormatError(cat(what, " ", in_quotes(token), " is not a whole number"), line);
  }
  if (ec == std::errc::result_out_of_range || value > max) {
    throw FormatError(cat(what, " ", in_quotes(token), " is too large (at most ", max, ")"), line);
  }
  return value;
}

// Every per-field line must have exactly one value per FIELDS name.
void check_value_count(const Entry& entry, const char* keyword, std::size_t names) {
  if (entry.values.size() != names) {
    throw FormatError(
        cat("FIELDS has ", names, " names but ", keyword, " has ", entry.values.size(), " values"),
        entry.line);
  }
}

void parse_field_names(const Entry& fields, std::vector<PcdField>& out) {
  if (fields.values.empty()) {
    throw FormatError("FIELDS has no names", fields.line);
  }
  std::unordered_set<std::string_view> seen;
  for (const std::string_view name : fields.values) {
    for (const char c : name) {
      const auto byte = static_cast<unsigned char>(c);
      if (byte < 0x20 || byte == 0x7f) {
        throw FormatError(cat("field name ", in_quotes(name), " contains control characters"),
                          fields.line);
      }
    }
    // "_" marks padding and may repeat; real names must be unique to be found by name.
    if (name != "_" && !seen.insert(name).second) {
      throw FormatError(cat("duplicate field name ", in_quotes(name)), fields.line);
    }
    PcdField field;
    field.name = std::string(name);
    out.push_back(std::move(field));
  }
}

void parse_sizes(const Entry& size, std::vector<PcdField>& fields) {
  check_value_count(size, "SIZE", fields.size());
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const std::string what = cat("SIZE of field ", in_quotes(fields[i].name));
    fields[i].size = parse_unsigned(size.values[i], what, kMaxDimension, size.line);
    if (fields[i].size != 1 && fields[i].size != 2 && fields[i].size != 4 && fields[i].size != 8) {
      throw FormatError(cat(what, " is ", fields[i].size, ", not 1, 2, 4 or 8"), size.line);
    }
  }
}

void parse_types(const Entry& type, std::vector<PcdField>& fields) {
  check_value_count(type, "TYPE", fields.size());
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const std::string_view letter = type.values[i];
    if (letter != "I" && letter != "U" && letter != "F") {
      throw FormatError(
          cat("unknown TYPE ", in_quotes(letter), " for field ", in_quotes(fields[i].name)),
          type.line);
    }
    fields[i].type = static_cast<PcdType>(letter.front());
    if (!is_supported_value_type(fields[i].type, fields[i].size)) {
      throw FormatError(cat("field ", in_quotes(fields[i].name), " is TYPE F with SIZE ",
                            fields[i].size, "; floats have SIZE 4 or 8"),
                        type.line);
    }
  }
}

void parse_counts(const Entry& count, std::vector<PcdField>& fields) {
  // COUNT is optional in old files and then 1 for every field.
  if (!count.present()) {
    return;
  }
  check_value_count(count, "COUNT", fields.size());
  for (std::size_t i = 0; i < fields.size(); ++i) {
    const std::string what = cat("COUNT of field ", in_quotes(fields[i].name));
    fields[i].count = parse_unsigned(count.values[i], what, kMaxDimension, count.line);
    if (fields[i].count == 0) {
      throw FormatError(cat(what, " is 0"), count.line);
    }
  }
}

PcdCloud::Viewpoint parse_viewpoint(const Entry& viewpoint) {
  PcdCloud::Viewpoint values = PcdCloud::kIdentityViewpoint;
  if (!viewpoint.present()) {
    return values;
  }
  if (viewpoint.values.size() != values.size()) {
    throw FormatError(cat("VIEWPOINT has ", viewpoint.values.size(), " values instead of 7"),
                      viewpoint.line);
  }
  for (std::size_t i = 0; i < values.size(); ++i) {
    const std::string_view token = viewpoint.values[i];
    const auto [end, ec] = std::from_chars(token.data(), token.data() + token.size(), values[i]);
    if (ec != std::errc{} || end != token.data() + token.size() || !std::isfinite(values[i])) {
      throw FormatError(cat("VIEWPOINT value ", in_quotes(token), " is not a finite number"),
                        viewpoint.line);
    }
  }
  return values;
}

PcdEncoding parse_encoding(const Entry& data) {
  const std::string_view name = single_value(data, "DATA");
  if (name == "ascii") {
    return PcdEncoding::kAscii;
  }
  if (name == "binary") {
    return PcdEncoding::kBinary;
  }
  if (name == "binary_compressed") {
    return PcdEncoding::kBinaryCompressed;
  }
  throw FormatError(cat("unknown DATA encoding ", in_quotes(name),
                        " (expected ascii, binary or binary_compressed)"),
                    data.line);
}

void parse_dimensions(const RawHeader& raw, PcdHeader& header) {
  if (!raw.width.present()) {
    throw FormatError("missing WIDTH line", raw.data.line);
  }
  header.width =
      parse_unsigned(single_value(raw.width, "WIDTH"), "WIDTH", kMaxDimension, raw.width.line);
  // Unorganized clouds from old writers may omit HEIGHT.
  if (raw.height.present()) {
    header.height = parse_unsigned(single_value(raw.height, "HEIGHT"), "HEIGHT", kMaxDimension,
                                   raw.height.line);
  }
  // Both are at most 2^32 - 1, so the product cannot overflow 64 bits.
  const std::uint64_t product = header.width * header.height;
  if (!raw.points.present()) {
    header.points = product;
    if (product > kMaxDimension) {
      throw FormatError(cat("WIDTH * HEIGHT = ", product, " points is too large"),
                        raw.height.present() ? raw.height.line : raw.width.line);
    }
    return;
  }
  header.points =
      parse_unsigned(single_value(raw.points, "POINTS"), "POINTS", kMaxDimension, raw.points.line);
  if (header.points != product) {
    throw FormatError(cat("POINTS ", header.points, " does not match WIDTH * HEIGHT = ",
                          header.width, " * ", header.height, " = ", product),
                      raw.points.line);
  }
}

void parse_fields(const RawHeader& raw, PcdHeader& header) {
  if (!raw.fields.present()) {
    throw FormatError("missing FIELDS line", raw.data.line);
  }
  if (!raw.size.present()) {
    throw FormatError("missing SIZE line", raw.data.line);
  }
  if (!raw.type.present()) {
    throw FormatError("missing TYPE line", raw.data.line);
  }
  parse_field_names(raw.fields, header.fields);
  parse_sizes(raw.size, header.fields);
  parse_types(raw.type, header.fields);
  parse_counts(raw.count, header.fields);
}

void append_number(std::string& out, double value) {
  std::array<char, 32> buffer{};
  const auto result = std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  out.append(buffer.data(), result.ptr);
}

const char* encoding_name(PcdEncoding encoding) {
  switch (encoding) {
    case PcdEncoding::kAscii:
      return "ascii";
    case PcdEncoding::kBinary:
      return "binary";
    case PcdEncoding::kBinaryCompressed:
      return "binary_compressed";
  }
  throw std::logic_error("unknown PcdEncoding");
}

}  // namespace

PcdHeader parse_header(std::string_view file) {
  const RawHeader raw = collect_lines(file);
  PcdHeader header;
  if (raw.version.present()) {
    header.version = std::string(single_value(raw.version, "VERSION"));
  }
  parse_fields(raw, header);
  parse_dimensions(raw, header);
  header.viewpoint = parse_viewpoint(raw.viewpoint);
  header.viewpoint_stated = raw.viewpoint.present();
  header.encoding = parse_encoding(raw.data);
  header.data_offset = raw.data_offset;
  return header;
}

std::string format_header(const PcdCloud& cloud, PcdEncoding encoding) {
  std::string out = "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\nFIELDS";
  for (const PcdField& field : cloud.fields()) {
    out += cat(' ', field.name);
  }
  out += "\nSIZE";
  for (const PcdField& field : cloud.fields()) {
    out += cat(' ', field.size);
  }
  out += "\nTYPE";
  for (const PcdField& field : cloud.fields()) {
    out += cat(' ', static_cast<char>(field.type));
  }
  out += "\nCOUNT";
  for (const PcdField& field : cloud.fields()) {
    out += cat(' ', field.count);
  }
  out += cat("\nWIDTH ", cloud.width(), "\nHEIGHT ", cloud.height(), "\nVIEWPOINT");
  for (const double value : cloud.viewpoint()) {
    out += ' ';
    append_number(out, value);
  }
  out += cat("\nPOINTS ", cloud.size());
  out += "\nDATA ";
  out += encoding_name(encoding);
  out += '\n';
  return out;
}

}  // namespace sc::io::detail
