// Whole-file reads and writes shared by every reader and writer: one FileError per problem.
#include "sensorclouds/io/file_access.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <memory>
#include <system_error>

#include "sensorclouds/io/pcd.hpp"
#include "sensorclouds/io/pcd_detail.hpp"

namespace sc::io::detail {
namespace {

namespace fs = std::filesystem;

struct FileCloser {
  void operator()(std::FILE* file) const { std::fclose(file); }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

std::string errno_text(int error) {
  return std::generic_category().message(error);
}

}  // namespace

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
