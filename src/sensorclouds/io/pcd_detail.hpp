// Internals of the PCD reader/writer shared by its .cpp files; not part of the public API.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <new>
#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "sensorclouds/io/file_access.hpp"
#include "sensorclouds/io/pcd.hpp"

namespace sc::io::detail {

// A problem found while decoding file contents. The decoders know nothing about paths; read_pcd
// turns this into a FileError that names the file.
class FormatError : public std::runtime_error {
 public:
  explicit FormatError(const std::string& problem, std::size_t line = 0)
      : std::runtime_error(problem), line_(line) {}
  std::size_t line() const noexcept { return line_; }

 private:
  std::size_t line_;
};

// Reads `path` (a regular file, `kind` names it in messages) and decodes it with `parse`: its
// format errors become a FileError naming the file and line, its other failures too.
template <class Parse>
auto read_and_decode(const std::filesystem::path& path, std::string_view kind, Parse&& parse) {
  const std::string file = read_regular_file(path, kind);
  try {
    return parse(std::string_view(file));
  } catch (const FormatError& error) {
    throw FileError(path, error.line(), error.what());
  } catch (const std::invalid_argument& error) {
    // The cloud's own checks should never fire after header validation; report, don't escape.
    throw FileError(path, error.what());
  } catch (const std::bad_alloc&) {
    throw FileError(path, "not enough memory to hold the data");
  }
}

// Nothing this reader holds in memory may exceed this, whatever a header declares (1 TiB).
inline constexpr std::uint64_t kMaxDataBytes = std::uint64_t{1} << 40;

// A parsed and validated header. The fields have no data yet.
struct PcdHeader {
  std::string version = "0.7";
  std::vector<PcdField> fields;
  std::uint64_t width = 0;
  std::uint64_t height = 1;
  std::uint64_t points = 0;
  PcdCloud::Viewpoint viewpoint = PcdCloud::kIdentityViewpoint;
  bool viewpoint_stated = false;  // the header has a VIEWPOINT line
  PcdEncoding encoding = PcdEncoding::kAscii;
  std::size_t data_offset = 0;  // first byte after the DATA line
};

// Parses the header at the start of `file`; throws FormatError with the line of the problem.
PcdHeader parse_header(std::string_view file);
// The v0.7 header text for `cloud`, ending with the DATA line and its newline.
std::string format_header(const PcdCloud& cloud, PcdEncoding encoding);

// Fill header.fields' data from the bytes after the header; throw FormatError on any mismatch.
// Sizes are checked against data.size() before anything is allocated.
void decode_ascii(std::string_view data, PcdHeader& header);
void decode_binary(std::string_view data, PcdHeader& header);
void decode_binary_compressed(std::string_view data, PcdHeader& header);

// Append the data section of `cloud` to `out`.
void encode_ascii(const PcdCloud& cloud, std::string& out);
void encode_binary(const PcdCloud& cloud, std::string& out);
// Throws FormatError if the data exceeds the format's 32-bit sizes.
void encode_binary_compressed(const PcdCloud& cloud, std::string& out);

// Declared data bytes (points * bytes per point) of a header; throws FormatError when the
// product overflows or exceeds kMaxDataBytes.
std::uint64_t declared_data_bytes(const PcdHeader& header);

// a * b, or nullopt on overflow.
std::optional<std::uint64_t> checked_mul(std::uint64_t a, std::uint64_t b);
std::optional<std::uint64_t> checked_add(std::uint64_t a, std::uint64_t b);

// Concatenates text and numbers into a message. Messages are built with this rather than
// "literal" + std::string, which trips GCC 12's false -Wrestrict positive (PR 105329) at -O3.
template <class... Parts>
std::string cat(const Parts&... parts) {
  std::string out;
  const auto append = [&out](const auto& part) {
    using Part = std::decay_t<decltype(part)>;
    if constexpr (std::is_same_v<Part, char>) {
      out.push_back(part);
    } else if constexpr (std::is_arithmetic_v<Part>) {
      out.append(std::to_string(part));
    } else {
      out.append(std::string_view(part));
    }
  };
  (append(parts), ...);
  return out;
}

// `token` in single quotes for an error message: non-printable bytes escaped as \xNN and long
// tokens shortened, so that garbage from a file can never break the one-line message.
std::string in_quotes(std::string_view token);

// The "F4" / "U1" spelling of a value type, for messages.
std::string type_name(PcdType type, std::size_t size);
// Whether TYPE/SIZE names one of the ten value types this reader understands.
bool is_supported_value_type(PcdType type, std::size_t size);

// Calls f(T{}) with the C++ type of a supported TYPE/SIZE pair.
template <class F>
decltype(auto) visit_value_type(PcdType type, std::size_t size, F&& f) {
  switch (type) {
    case PcdType::kFloat:
      if (size == 4) {
        return f(float{});
      }
      if (size == 8) {
        return f(double{});
      }
      break;
    case PcdType::kSigned:
      if (size == 1) {
        return f(std::int8_t{});
      }
      if (size == 2) {
        return f(std::int16_t{});
      }
      if (size == 4) {
        return f(std::int32_t{});
      }
      if (size == 8) {
        return f(std::int64_t{});
      }
      break;
    case PcdType::kUnsigned:
      if (size == 1) {
        return f(std::uint8_t{});
      }
      if (size == 2) {
        return f(std::uint16_t{});
      }
      if (size == 4) {
        return f(std::uint32_t{});
      }
      if (size == 8) {
        return f(std::uint64_t{});
      }
      break;
  }
  throw std::logic_error("unsupported PCD value type " + type_name(type, size));
}

}  // namespace sc::io::detail
