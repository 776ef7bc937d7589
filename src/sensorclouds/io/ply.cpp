// read_ply / write_ply: file access, and turning decoder problems into FileErrors with the path.
#include "sensorclouds/io/ply.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <memory>
#include <new>
#include <system_error>

#include "sensorclouds/io/file_access.hpp"
#include "sensorclouds/io/ply_detail.hpp"

namespace sc::io {
namespace {

namespace fs = std::filesystem;
using detail::cat;

PlyCloud parse_file(std::string_view file) {
  if (file.empty()) {
    throw detail::FormatError("empty file");
  }
  const detail::PlyHeader header = detail::parse_ply_header(file);
  const std::string_view data = file.substr(header.data_offset);
  PlyCloud cloud = header.format == PlyFormat::kAscii ? detail::decode_ply_ascii(data, header)
                                                      : detail::decode_ply_binary(data, header);
  cloud.comments() = header.comments;
  cloud.obj_info() = header.obj_info;
  return cloud;
}

}  // namespace

std::size_t ply_type_size(PlyType type) noexcept {
  return detail::visit_ply_type(type, [](auto zero) { return sizeof(zero); });
}

std::string_view ply_type_name(PlyType type) noexcept {
  switch (type) {
    case PlyType::kInt8:
      return "char";
    case PlyType::kUint8:
      return "uchar";
    case PlyType::kInt16:
      return "short";
    case PlyType::kUint16:
      return "ushort";
    case PlyType::kInt32:
      return "int";
    case PlyType::kUint32:
      return "uint";
    case PlyType::kFloat32:
      return "float";
    case PlyType::kFloat64:
      break;
  }
  return "double";
}

PlyCloud read_ply(const fs::path& path) {
  return detail::read_and_decode(path, "a PLY file", parse_file);
}

void write_ply(const fs::path& path, const PlyCloud& cloud, PlyFormat format) {
  std::string contents;
  try {
    contents = detail::format_ply_header(cloud, format);
  } catch (const detail::FormatError& error) {
    throw FileError(path, error.what());
  }
  if (format == PlyFormat::kAscii) {
    detail::encode_ply_ascii(cloud, contents);
  } else {
    detail::encode_ply_binary(cloud, format == PlyFormat::kBinaryBigEndian, contents);
  }
  detail::write_regular_file(path, contents);
}

}  // namespace sc::io
