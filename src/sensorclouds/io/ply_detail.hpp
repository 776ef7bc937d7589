// Internals of the PLY reader/writer shared by its .cpp files; not part of the public API.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sensorclouds/io/file_access.hpp"
#include "sensorclouds/io/pcd_detail.hpp"  // FormatError, cat, in_quotes, checked_mul
#include "sensorclouds/io/ply.hpp"

namespace sc::io::detail {

// One property of an element: a scalar, or a list of `type` values preceded by a count.
struct PlyProperty {
  std::string name;
  PlyType type = PlyType::kFloat32;
  bool is_list = false;
  PlyType count_type = PlyType::kUint8;  // lists only
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
  std::size_t line = 0;  // header line of the "element" keyword

  bool has_lists() const noexcept;
  // Bytes of one item without lists; with lists, the least one item can take (empty lists).
  std::uint64_t min_item_bytes() const noexcept;
};

struct PlyHeader {
  PlyFormat format = PlyFormat::kAscii;
  std::vector<std::string> comments;
  std::vector<std::string> obj_info;
  std::vector<PlyElement> elements;
  std::optional<std::size_t> vertex;  // index of the "vertex" element
  std::size_t data_offset = 0;        // first byte after the end_header line
  std::size_t data_line = 0;          // file line number of that byte
};

// Parses the header at the start of `file`; throws FormatError with the line of the problem.
PlyHeader parse_ply_header(std::string_view file);
// The header text for `cloud`, ending with "end_header\n"; throws FormatError for comments with
// line breaks.
std::string format_ply_header(const PlyCloud& cloud, PlyFormat format);

// A cloud sized for the header's vertex element, with a zeroed column per scalar property.
PlyCloud make_vertex_cloud(const PlyHeader& header);
// The bytes of column `name` of `cloud`, for the decoders to fill.
std::byte* column_bytes(PlyCloud& cloud, const PlyColumn& column);
// Where each property of element `e` goes in `cloud`: the column's bytes for the vertex
// element's scalar properties, nullptr for what is only checked.
std::vector<std::byte*> element_targets(const PlyHeader& header, std::size_t e, PlyCloud& cloud);

// Decode the data after the header into a vertex cloud; the other elements are checked and
// skipped. Sizes are checked against data.size() before anything is allocated.
PlyCloud decode_ply_ascii(std::string_view data, const PlyHeader& header);
PlyCloud decode_ply_binary(std::string_view data, const PlyHeader& header);

void encode_ply_ascii(const PlyCloud& cloud, std::string& out);
void encode_ply_binary(const PlyCloud& cloud, bool big_endian, std::string& out);

// Calls f(T{}) with the C++ type of a PLY type.
template <class F>
decltype(auto) visit_ply_type(PlyType type, F&& f) {
  switch (type) {
    case PlyType::kInt8:
      return f(std::int8_t{});
    case PlyType::kUint8:
      return f(std::uint8_t{});
    case PlyType::kInt16:
      return f(std::int16_t{});
    case PlyType::kUint16:
      return f(std::uint16_t{});
    case PlyType::kInt32:
      return f(std::int32_t{});
    case PlyType::kUint32:
      return f(std::uint32_t{});
    case PlyType::kFloat32:
      return f(float{});
    case PlyType::kFloat64:
      break;
  }
  return f(double{});
}

}  // namespace sc::io::detail
