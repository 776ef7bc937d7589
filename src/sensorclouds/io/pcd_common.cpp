// FileError and the small helpers every part of the PCD code shares.
#include <cstdio>
#include <string>

#include "sensorclouds/io/pcd.hpp"
#include "sensorclouds/io/pcd_detail.hpp"

namespace sc::io {
namespace {

// Keeps what() on one line even when a path contains control characters.
std::string one_line(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x20 || byte == 0x7f) {
      char escaped[8];
      std::snprintf(escaped, sizeof(escaped), "\\x%02x", static_cast<unsigned>(byte));
      out += escaped;
    } else {
      out += c;
    }
  }
  return out;
}

std::string located(const std::filesystem::path& path, std::size_t line, std::string_view problem) {
  std::string text = path.string();
  if (line != 0) {
    text += detail::cat(":", line);
  }
  text += ": ";
  text += problem;
  return one_line(text);
}

}  // namespace

FileError::FileError(const std::filesystem::path& path, std::string_view problem)
    : FileError(path, 0, problem) {}

FileError::FileError(const std::filesystem::path& path, std::size_t line, std::string_view problem)
    : std::runtime_error(located(path, line, problem)), path_(path), line_(line) {}

}  // namespace sc::io

namespace sc::io::detail {

std::optional<std::uint64_t> checked_mul(std::uint64_t a, std::uint64_t b) {
  std::uint64_t product = 0;
  if (__builtin_mul_overflow(a, b, &product)) {
    return std::nullopt;
  }
  return product;
}

std::optional<std::uint64_t> checked_add(std::uint64_t a, std::uint64_t b) {
  std::uint64_t sum = 0;
  if (__builtin_add_overflow(a, b, &sum)) {
    return std::nullopt;
  }
  return sum;
}

std::uint64_t declared_data_bytes(const PcdHeader& header) {
  std::uint64_t point_bytes = 0;
  for (const PcdField& field : header.fields) {
    const auto field_bytes = checked_mul(field.size, field.count);
    const auto sum = field_bytes ? checked_add(point_bytes, *field_bytes) : std::nullopt;
    if (!sum || *sum > kMaxDataBytes) {
      throw FormatError("a point of the declared fields is too large");
    }
    point_bytes = *sum;
  }
  const auto total = checked_mul(header.points, point_bytes);
  if (!total || *total > kMaxDataBytes) {
    throw FormatError(cat("declared data is too large: ", header.points, " points of ", point_bytes,
                          " bytes exceed the limit of ", kMaxDataBytes, " bytes"));
  }
  return *total;
}

std::string in_quotes(std::string_view token) {
  constexpr std::size_t kMaxShown = 40;
  std::string out = "'";
  for (std::size_t i = 0; i < token.size() && i < kMaxShown; ++i) {
    const auto byte = static_cast<unsigned char>(token[i]);
    if (byte < 0x20 || byte >= 0x7f || byte == '\'' || byte == '\\') {
      char escaped[8];
      std::snprintf(escaped, sizeof(escaped), "\\x%02x", static_cast<unsigned>(byte));
      out += escaped;
    } else {
      out += token[i];
    }
  }
  if (token.size() > kMaxShown) {
    out += "...";
  }
  out += "'";
  return out;
}

std::string type_name(PcdType type, std::size_t size) {
  return cat(static_cast<char>(type), size);
}

bool is_supported_value_type(PcdType type, std::size_t size) {
  switch (type) {
    case PcdType::kFloat:
      return size == 4 || size == 8;
    case PcdType::kSigned:
    case PcdType::kUnsigned:
      return size == 1 || size == 2 || size == 4 || size == 8;
  }
  return false;
}

}  // namespace sc::io::detail
