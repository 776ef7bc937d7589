// PCD (Point Cloud Data, PCL's format) v0.7 reader and writer.
//
// A PcdCloud keeps the whole header and one raw byte column per field (structure of arrays), so
// every field type, padding fields ("_") included, survives a read/write cycle bit for bit. Typed
// access goes through column<T>(), which checks the field's TYPE and SIZE against T.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace sc::io {

// Any problem reading or writing a file. what() is a single line, "<path>: <problem>", or
// "<path>:<line>: <problem>" when the problem is in a header line.
class FileError : public std::runtime_error {
 public:
  FileError(const std::filesystem::path& path, std::string_view problem);
  FileError(const std::filesystem::path& path, std::size_t line, std::string_view problem);

  const std::filesystem::path& path() const noexcept { return path_; }
  // 1-based header line of the problem, 0 when it is not about one header line.
  std::size_t line() const noexcept { return line_; }

 private:
  std::filesystem::path path_;
  std::size_t line_ = 0;
};

// The PCD TYPE letter of a field.
enum class PcdType : char { kSigned = 'I', kUnsigned = 'U', kFloat = 'F' };

// The DATA line of a PCD file.
enum class PcdEncoding { kAscii, kBinary, kBinaryCompressed };

// One FIELDS entry with its SIZE, TYPE and COUNT, and its data for every point: point i's COUNT
// values of SIZE bytes each start at byte i * bytes_per_point(), in the file's (little-endian)
// byte order.
struct PcdField {
  std::string name;
  PcdType type = PcdType::kFloat;
  std::size_t size = 4;   // bytes per value: 1, 2, 4 or 8 (F: 4 or 8)
  std::size_t count = 1;  // values per point
  std::vector<std::byte> data;

  std::size_t bytes_per_point() const noexcept { return size * count; }
  friend bool operator==(const PcdField&, const PcdField&) = default;
};

// The PCD type a C++ value type maps to; only the ten fixed-width arithmetic types are valid.
template <class T>
inline constexpr bool kIsPcdValue =
    std::is_same_v<T, float> || std::is_same_v<T, double> || std::is_same_v<T, std::int8_t> ||
    std::is_same_v<T, std::int16_t> || std::is_same_v<T, std::int32_t> ||
    std::is_same_v<T, std::int64_t> || std::is_same_v<T, std::uint8_t> ||
    std::is_same_v<T, std::uint16_t> || std::is_same_v<T, std::uint32_t> ||
    std::is_same_v<T, std::uint64_t>;

template <class T>
constexpr PcdType pcd_type_of() noexcept {
  static_assert(kIsPcdValue<T>, "PCD values are float, double or fixed-width integers");
  if constexpr (std::is_floating_point_v<T>) {
    return PcdType::kFloat;
  }
  if constexpr (std::is_signed_v<T>) {
    return PcdType::kSigned;
  }
  return PcdType::kUnsigned;
}

// The x, y and z columns of a cloud, one float per point each.
struct XyzColumns {
  std::span<const float> x;
  std::span<const float> y;
  std::span<const float> z;
};

// A PCD point cloud: header (VERSION, WIDTH, HEIGHT, VIEWPOINT, fields) plus column data. Every
// column always holds exactly size() points, so the cloud is always writable.
//
// Misuse of the in-memory API (unknown field, wrong type, column of the wrong length) throws
// std::invalid_argument; only file problems throw FileError.
class PcdCloud {
 public:
  // VIEWPOINT translation (tx ty tz) then orientation quaternion (qw qx qy qz).
  using Viewpoint = std::array<double, 7>;
  static constexpr Viewpoint kIdentityViewpoint = {0, 0, 0, 1, 0, 0, 0};

  // An empty cloud: no fields, 0 x 1 points.
  PcdCloud() = default;
  // A cloud of width * height points without fields yet; height > 1 makes it organized.
  PcdCloud(std::size_t width, std::size_t height);

  // An unorganized cloud (width n, height 1) with F4 fields x, y, z copied from equal-length
  // spans.
  static PcdCloud from_xyz(std::span<const float> x, std::span<const float> y,
                           std::span<const float> z);

  const std::string& version() const noexcept { return version_; }
  void set_version(std::string version) { version_ = std::move(version); }
  std::size_t width() const noexcept { return width_; }
  std::size_t height() const noexcept { return height_; }
  std::size_t size() const noexcept { return width_ * height_; }
  bool organized() const noexcept { return height_ > 1; }
  // Changes WIDTH and HEIGHT without touching the data; width * height must equal size().
  void reshape(std::size_t width, std::size_t height);
  const Viewpoint& viewpoint() const noexcept { return viewpoint_; }
  void set_viewpoint(const Viewpoint& viewpoint) noexcept { viewpoint_ = viewpoint; }

  std::span<const PcdField> fields() const noexcept { return fields_; }
  // The first field with this name, or nullptr.
  const PcdField* find(std::string_view name) const noexcept;
  // Bytes of all fields of one point, i.e. the point size in DATA binary.
  std::size_t bytes_per_point() const noexcept;

  // The values of field `name` as T: size() * COUNT values, point-major. Throws
  // std::invalid_argument if there is no such field or its TYPE/SIZE is not T.
  template <class T>
  std::span<const T> column(std::string_view name) const& {
    const auto& data = fields_[checked_index(name, pcd_type_of<T>(), sizeof(T))].data;
    // The byte buffer comes from operator new, so it is aligned for every PCD value type.
    return {reinterpret_cast<const T*>(data.data()), data.size() / sizeof(T)};
  }
  // Spans into a temporary cloud would dangle at once.
  template <class T>
  std::span<const T> column(std::string_view name) const&& = delete;
  template <class T>
  std::span<T> mutable_column(std::string_view name) & {
    auto& data = fields_[checked_index(name, pcd_type_of<T>(), sizeof(T))].data;
    return {reinterpret_cast<T*>(data.data()), data.size() / sizeof(T)};
  }

  // Spans over the x, y and z columns; throws std::invalid_argument unless all three exist as F4
  // with COUNT 1.
  XyzColumns xyz() const&;
  XyzColumns xyz() const&& = delete;

  // Appends a field. `data` must hold size() * size * count bytes. Names must be non-empty,
  // without whitespace or '#', and unique except for the padding name "_".
  void add_column(PcdField field);
  // Appends a field of T values; `values` must hold size() * count values.
  template <class T>
  void add_column(std::string name, std::span<const T> values, std::size_t count = 1) {
    PcdField field{std::move(name), pcd_type_of<T>(), sizeof(T), count, {}};
    const auto* bytes = reinterpret_cast<const std::byte*>(values.data());
    field.data.assign(bytes, bytes + values.size_bytes());
    add_column(std::move(field));
  }
  // Appends a zero-filled field, to be filled through mutable_column().
  void add_zero_column(std::string name, PcdType type, std::size_t size, std::size_t count = 1);

  // Compares headers and raw column bytes, so NaNs are equal when their bits are.
  friend bool operator==(const PcdCloud&, const PcdCloud&) = default;

 private:
  // Index of field `name`; throws std::invalid_argument if it is missing or not TYPE/SIZE.
  std::size_t checked_index(std::string_view name, PcdType type, std::size_t size) const;

  std::string version_ = "0.7";
  std::size_t width_ = 0;
  std::size_t height_ = 1;
  Viewpoint viewpoint_ = kIdentityViewpoint;
  std::vector<PcdField> fields_;
};

// Reads DATA ascii, binary and binary_compressed files. Throws FileError on any problem, without
// allocating more than the file's contents justify.
PcdCloud read_pcd(const std::filesystem::path& path);

// A cloud and what its header says beyond it: whether it states a VIEWPOINT (without one the
// cloud's viewpoint is the identity, as PCL assumes).
struct PcdFile {
  PcdCloud cloud;
  bool viewpoint_stated = false;
};
// read_pcd, telling also whether the header states a VIEWPOINT.
PcdFile read_pcd_file(const std::filesystem::path& path);

// Writes a v0.7 file (VERSION is always written as 0.7). Reading it back gives a cloud equal to
// `cloud` (with version "0.7"); in ascii, NaNs keep their sign but not a non-default payload.
// Throws FileError if the file cannot be written, the cloud has no fields, or binary_compressed
// data would exceed the format's 4 GiB limit.
void write_pcd(const std::filesystem::path& path, const PcdCloud& cloud, PcdEncoding encoding);

}  // namespace sc::io
