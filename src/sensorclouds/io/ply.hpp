// PLY (Stanford polygon format) reader and writer for point clouds.
//
// The `vertex` element becomes a PlyCloud: one raw byte column per scalar property (structure of
// arrays), in the host's byte order, so every value survives a binary read/write cycle bit for
// bit. Other elements (faces, edges, anything unknown) and list properties are parsed, checked
// and skipped. Typed access goes through column<T>(), which checks the property type against T.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "sensorclouds/io/pcd.hpp"  // FileError, XyzColumns, PcdCloud

namespace sc::io {

// The eight scalar PLY types; the file may spell them char/uchar/short/ushort/int/uint/float/
// double or int8/uint8/int16/uint16/int32/uint32/float32/float64.
enum class PlyType : std::uint8_t {
  kInt8,
  kUint8,
  kInt16,
  kUint16,
  kInt32,
  kUint32,
  kFloat32,
  kFloat64
};

enum class PlyFormat { kAscii, kBinaryLittleEndian, kBinaryBigEndian };

// Bytes of one value of `type`.
std::size_t ply_type_size(PlyType type) noexcept;
// The classic spelling ("uchar", "float", ...), which the writer uses.
std::string_view ply_type_name(PlyType type) noexcept;

template <class T>
inline constexpr bool kIsPlyValue =
    std::is_same_v<T, float> || std::is_same_v<T, double> || std::is_same_v<T, std::int8_t> ||
    std::is_same_v<T, std::int16_t> || std::is_same_v<T, std::int32_t> ||
    std::is_same_v<T, std::uint8_t> || std::is_same_v<T, std::uint16_t> ||
    std::is_same_v<T, std::uint32_t>;

template <class T>
constexpr PlyType ply_type_of() noexcept {
  static_assert(kIsPlyValue<T>, "PLY values are float, double or 8/16/32-bit integers");
  if constexpr (std::is_same_v<T, std::int8_t>) return PlyType::kInt8;
  if constexpr (std::is_same_v<T, std::uint8_t>) return PlyType::kUint8;
  if constexpr (std::is_same_v<T, std::int16_t>) return PlyType::kInt16;
  if constexpr (std::is_same_v<T, std::uint16_t>) return PlyType::kUint16;
  if constexpr (std::is_same_v<T, std::int32_t>) return PlyType::kInt32;
  if constexpr (std::is_same_v<T, std::uint32_t>) return PlyType::kUint32;
  if constexpr (std::is_same_v<T, float>) return PlyType::kFloat32;
  if constexpr (std::is_same_v<T, double>) return PlyType::kFloat64;
}

// One scalar vertex property and its value for every vertex, in host byte order.
struct PlyColumn {
  std::string name;
  PlyType type = PlyType::kFloat32;
  std::vector<std::byte> data;

  friend bool operator==(const PlyColumn&, const PlyColumn&) = default;
};

// The vertices of a PLY file plus its comment and obj_info lines. Every column always holds
// exactly size() values. Misuse of the in-memory API throws std::invalid_argument; only file
// problems throw FileError.
class PlyCloud {
 public:
  PlyCloud() = default;
  // size vertices without columns yet.
  explicit PlyCloud(std::size_t size);

  // Float32 columns x, y, z copied from equal-length spans.
  static PlyCloud from_xyz(std::span<const float> x, std::span<const float> y,
                           std::span<const float> z);
  static PlyCloud from_xyz(const XyzColumns& xyz) { return from_xyz(xyz.x, xyz.y, xyz.z); }
  // Every PCD field as columns (organization is dropped: PLY has none). A field with COUNT k > 1
  // becomes columns name_0 .. name_{k-1}; padding fields "_" are left out. Throws
  // std::invalid_argument for 64-bit integer fields, which PLY cannot hold.
  static PlyCloud from_pcd(const PcdCloud& cloud);
  // An unorganized PCD cloud (size() x 1) with one COUNT 1 field per column.
  PcdCloud to_pcd() const;

  std::size_t size() const noexcept { return size_; }
  std::span<const PlyColumn> columns() const noexcept { return columns_; }
  const PlyColumn* find(std::string_view name) const noexcept;

  // The values of column `name` as T; throws std::invalid_argument if there is no such column or
  // its type is not T.
  template <class T>
  std::span<const T> column(std::string_view name) const& {
    const auto& data = columns_[checked_index(name, ply_type_of<T>())].data;
    // The byte buffer comes from operator new, so it is aligned for every PLY value type.
    return {reinterpret_cast<const T*>(data.data()), data.size() / sizeof(T)};
  }
  template <class T>
  std::span<const T> column(std::string_view name) const&& = delete;
  template <class T>
  std::span<T> mutable_column(std::string_view name) & {
    auto& data = columns_[checked_index(name, ply_type_of<T>())].data;
    return {reinterpret_cast<T*>(data.data()), data.size() / sizeof(T)};
  }

  // Spans over the x, y and z columns; throws std::invalid_argument unless all three are float.
  XyzColumns xyz() const&;
  XyzColumns xyz() const&& = delete;

  // Appends a column of size() values. Names must be non-empty, without whitespace or control
  // characters, and unique.
  void add_column(PlyColumn column);
  template <class T>
  void add_column(std::string name, std::span<const T> values) {
    PlyColumn column{std::move(name), ply_type_of<T>(), {}};
    const auto* bytes = reinterpret_cast<const std::byte*>(values.data());
    column.data.assign(bytes, bytes + values.size_bytes());
    add_column(std::move(column));
  }
  void add_zero_column(std::string name, PlyType type);

  // "comment" and "obj_info" header lines, without the keyword and its space, in file order.
  // The writer refuses lines that contain line breaks.
  std::vector<std::string>& comments() noexcept { return comments_; }
  const std::vector<std::string>& comments() const noexcept { return comments_; }
  std::vector<std::string>& obj_info() noexcept { return obj_info_; }
  const std::vector<std::string>& obj_info() const noexcept { return obj_info_; }

  // Compares sizes, columns (raw bytes, so NaNs are equal when their bits are) and header lines.
  friend bool operator==(const PlyCloud&, const PlyCloud&) = default;

 private:
  std::size_t checked_index(std::string_view name, PlyType type) const;

  std::size_t size_ = 0;
  std::vector<PlyColumn> columns_;
  std::vector<std::string> comments_;
  std::vector<std::string> obj_info_;
};

// Reads ascii, binary_little_endian and binary_big_endian files. Throws FileError
// ("<path>[:line]: problem") on any problem, without allocating more than the file's size
// justifies.
PlyCloud read_ply(const std::filesystem::path& path);

// Writes one `vertex` element with every column, plus the comment and obj_info lines. Reading it
// back gives an equal cloud; ascii uses the shortest text that reads back to the same value (NaNs
// keep their sign, not their payload). Throws FileError if the file cannot be written or a
// comment holds a line break.
void write_ply(const std::filesystem::path& path, const PlyCloud& cloud, PlyFormat format);

}  // namespace sc::io
