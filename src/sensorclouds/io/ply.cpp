// read_ply / write_ply: file access, and turning decoder problems into FileErrors with the path.
#include "sensorclouds/io/ply.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <memory>
#include <new>
#include <system_error>

#include "sensorclouds/io/ply_detail.hpp"

namespace sc::io {
namespace {

namespace fs = std::filesystem;
using detail::cat;

struct FileCloser {
  void operator()(std::FILE* file) const { std::fclose(file); }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

std::string errno_text(int error) {
  return std::generic_category().message(error);
}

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
  const std::string file = detail::read_regular_file(path, "a PLY file");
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

namespace sc::io::detail {

std::string read_regular_file(const fs::path& path, std::string_view kind) {
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (ec || !fs::exists(status)) {
    throw FileError(path, cat("cannot open: ", ec ? ec.message() : errno_text(ENOENT)));
  }
  if (fs::is_directory(status)) {
    throw FileError(path, cat("is a directory, not ", kind));
  }
  if (!fs::is_regular_file(status)) {
    throw FileError(path, "is not a regular file");
  }
  const FilePtr file(std::fopen(path.c_str(), "rb"));
  if (!file) {
    throw FileError(path, cat("cannot open: ", errno_text(errno)));
  }
  // Reads until EOF rather than trusting the size, which can change under us; the size only
  // sizes the first read (one byte more, so that a file of unchanged size needs a single read).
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
    throw FileError(path, cat("read error: ", errno_text(errno)));
  }
  return contents;
}

void write_regular_file(const fs::path& path, std::string_view contents) {
  FilePtr file(std::fopen(path.c_str(), "wb"));
  if (!file) {
    throw FileError(path, cat("cannot open for writing: ", errno_text(errno)));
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
    throw FileError(path, cat("write failed: ", errno_text(error)));
  }
}

}  // namespace sc::io::detail
