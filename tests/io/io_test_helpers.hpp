// Small helpers for the file format tests: temporary folders, whole-file bytes, error messages.
#pragma once

#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>
#include <limits>

#include "sensorclouds/io/pcd.hpp"

namespace sc::io::testing {

namespace fs = std::filesystem;

inline fs::path shared_pcl_dir() {
  return fs::path(SC_SHARED_DATA_DIR) / "pcl";
}

// A fresh directory under the system temp dir, removed with everything in it.
class TempDir {
 public:
  TempDir() {
    std::random_device seed;
    path_ = fs::temp_directory_path() /
            ("sc_io_test_" + std::to_string(seed()) + "_" + std::to_string(seed()));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ignored;
    fs::remove_all(path_, ignored);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  fs::path operator/(const std::string& name) const { return path_ / name; }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

inline std::string read_bytes(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream contents;
  contents << in.rdbuf();
  return contents.str();
}

inline void write_bytes(const fs::path& path, std::string_view bytes) {
  // A new file rather than a truncated one: ext4 flushes files rewritten by truncation on close,
  // which makes thousands of rewrites take seconds.
  std::error_code ignored;
  fs::remove(path, ignored);
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

// Appends `value`'s `bytes` low bytes in little- or big-endian order, by shifts (independent of
// the host's byte order and of the code under test).
inline void append_int(std::string& out, std::uint64_t value, int bytes, bool big_endian) {
  for (int i = 0; i < bytes; ++i) {
    const int shift = 8 * (big_endian ? bytes - 1 - i : i);
    out += static_cast<char>((value >> shift) & 0xffu);
  }
}

// The message of the FileError that `read()` throws, or a description of what happened instead.
template <class Read>
std::string error_of(Read&& read) {
  try {
    read();
  } catch (const FileError& error) {
    return error.what();
  } catch (const std::exception& error) {
    return std::string("NOT A FileError: ") + error.what();
  }
  return "NO ERROR";
}

// Floating-point values a file format must carry unchanged: NaN of both signs, infinities,
// signed zero, a subnormal, the extremes and values without an exact decimal form.
inline std::vector<float> special_floats() {
  return {std::numeric_limits<float>::quiet_NaN(),
          -std::numeric_limits<float>::quiet_NaN(),
          std::numeric_limits<float>::infinity(),
          -std::numeric_limits<float>::infinity(),
          -0.0f,
          std::numeric_limits<float>::denorm_min(),
          std::numeric_limits<float>::max(),
          std::numeric_limits<float>::lowest(),
          0.1f};
}
inline std::vector<double> special_doubles() {
  return {std::numeric_limits<double>::quiet_NaN(),
          std::numeric_limits<double>::denorm_min(),
          std::numeric_limits<double>::max(),
          -0.0,
          0.1,
          1.0 / 3.0};
}

}  // namespace sc::io::testing
