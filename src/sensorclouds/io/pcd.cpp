// read_pcd / write_pcd: file access, and turning decoder problems into FileErrors with the path.
#include "sensorclouds/io/pcd.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <new>
#include <system_error>

#include "sensorclouds/io/file_access.hpp"
#include "sensorclouds/io/pcd_detail.hpp"

namespace sc::io {
namespace {

namespace fs = std::filesystem;

void decode_data(std::string_view data, detail::PcdHeader& header) {
  switch (header.encoding) {
    case PcdEncoding::kAscii:
      return detail::decode_ascii(data, header);
    case PcdEncoding::kBinary:
      return detail::decode_binary(data, header);
    case PcdEncoding::kBinaryCompressed:
      return detail::decode_binary_compressed(data, header);
  }
}

PcdCloud to_cloud(detail::PcdHeader header) {
  PcdCloud cloud(static_cast<std::size_t>(header.width), static_cast<std::size_t>(header.height));
  cloud.set_version(std::move(header.version));
  cloud.set_viewpoint(header.viewpoint);
  for (PcdField& field : header.fields) {
    cloud.add_column(std::move(field));
  }
  return cloud;
}

PcdFile parse_file(std::string_view file) {
  if (file.empty()) {
    throw detail::FormatError("empty file");
  }
  detail::PcdHeader header = detail::parse_header(file);
  decode_data(file.substr(header.data_offset), header);
  const bool stated = header.viewpoint_stated;
  return {to_cloud(std::move(header)), stated};
}

void check_writable(const fs::path& path, const PcdCloud& cloud) {
  if (cloud.fields().empty()) {
    throw FileError(path, "cannot write a cloud without fields");
  }
  constexpr std::size_t kMaxDimension = std::numeric_limits<std::uint32_t>::max();
  if (cloud.width() > kMaxDimension || cloud.height() > kMaxDimension) {
    throw FileError(path, "WIDTH and HEIGHT must fit in 32 bits");
  }
  for (const double value : cloud.viewpoint()) {
    if (!std::isfinite(value)) {
      throw FileError(path, "VIEWPOINT values must be finite");
    }
  }
}

std::string encode(const PcdCloud& cloud, PcdEncoding encoding) {
  std::string out = detail::format_header(cloud, encoding);
  switch (encoding) {
    case PcdEncoding::kAscii:
      detail::encode_ascii(cloud, out);
      break;
    case PcdEncoding::kBinary:
      detail::encode_binary(cloud, out);
      break;
    case PcdEncoding::kBinaryCompressed:
      detail::encode_binary_compressed(cloud, out);
      break;
  }
  return out;
}

}  // namespace

PcdCloud read_pcd(const fs::path& path) {
  return read_pcd_file(path).cloud;
}

PcdFile read_pcd_file(const fs::path& path) {
  return detail::read_and_decode(path, "a PCD file", parse_file);
}

void write_pcd(const fs::path& path, const PcdCloud& cloud, PcdEncoding encoding) {
  check_writable(path, cloud);
  std::string contents;
  try {
    contents = encode(cloud, encoding);
  } catch (const detail::FormatError& error) {
    throw FileError(path, error.what());
  }
  detail::write_regular_file(path, contents);
}

}  // namespace sc::io
