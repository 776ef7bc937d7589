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

#include "sensorclouds/io/pcd_detail.hpp"

namespace sc::io {
namespace {

namespace fs = std::filesystem;

struct FileCloser {
  void operator()(std::FILE* file) const { std::fclose(file); }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

std::string errno_text(int error) {
  return std::generic_category().message(error);
}

// Refuses directories, FIFOs and devices up front: reading them could block or never end.
void check_readable(const fs::path& path) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (ec || !fs::exists(status)) {
    throw FileError(path, detail::cat("cannot open: ", ec ? ec.message() : errno_text(ENOENT)));
  }
  if (fs::is_directory(status)) {
    throw FileError(path, "is a directory, not a PCD file");
  }
  if (!fs::is_regular_file(status)) {
    throw FileError(path, "is not a regular file");
  }
}

std::string read_file(const fs::path& path) {
  check_readable(path);
  const FilePtr file(std::fopen(path.c_str(), "rb"));
  if (!file) {
    throw FileError(path, detail::cat("cannot open: ", errno_text(errno)));
  }
  // Reads until EOF rather than trusting the size, which can change under us; the size only
  // sizes the first read (one byte more, so that a file of unchanged size needs a single read).
  std::error_code ec;
  const std::uintmax_t size_hint = fs::file_size(path, ec);
  constexpr std::size_t kMinChunk = std::size_t{1} << 16;
  std::size_t chunk = ec ? kMinChunk : static_cast<std::size_t>(size_hint) + 1;
  std::string contents;
  while (true) {
    contents.resize(contents.size() + chunk);
    const std::size_t got =
        std::fread(contents.data() + contents.size() - chunk, 1, chunk, file.get());
    contents.resize(contents.size() - chunk + got);
    if (got < chunk) {
      break;
    }
    chunk = std::max(chunk, kMinChunk);
  }
  if (std::ferror(file.get())) {
    throw FileError(path, detail::cat("read error: ", errno_text(errno)));
  }
  return contents;
}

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

PcdCloud parse_file(std::string_view file) {
  if (file.empty()) {
    throw detail::FormatError("empty file");
  }
  detail::PcdHeader header = detail::parse_header(file);
  decode_data(file.substr(header.data_offset), header);
  return to_cloud(std::move(header));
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

void write_file(const fs::path& path, std::string_view contents) {
  FilePtr file(std::fopen(path.c_str(), "wb"));
  if (!file) {
    throw FileError(path, detail::cat("cannot open for writing: ", errno_text(errno)));
  }
  const bool written =
      std::fwrite(contents.data(), 1, contents.size(), file.get()) == contents.size();
  const int write_errno = errno;
  // fclose flushes, so its result decides too.
  const bool closed = std::fclose(file.release()) == 0;
  if (!written || !closed) {
    const int error = written ? errno : write_errno;
    // A partial file would later read as a truncation error far from its cause.
    std::error_code ignored;
    fs::remove(path, ignored);
    throw FileError(path, detail::cat("write failed: ", errno_text(error)));
  }
}

}  // namespace

PcdCloud read_pcd(const fs::path& path) {
  const std::string file = read_file(path);
  try {
    return parse_file(file);
  } catch (const detail::FormatError& error) {
    throw FileError(path, error.line(), error.what());
  } catch (const std::invalid_argument& error) {
    // The cloud's own checks should never fire after header validation; report, don't escape.
    throw FileError(path, error.what());
  } catch (const std::bad_alloc&) {
    throw FileError(path, "not enough memory to hold the data");
  }
}

void write_pcd(const fs::path& path, const PcdCloud& cloud, PcdEncoding encoding) {
  check_writable(path, cloud);
  std::string contents;
  try {
    contents = encode(cloud, encoding);
  } catch (const detail::FormatError& error) {
    throw FileError(path, error.what());
  }
  write_file(path, contents);
}

}  // namespace sc::io
