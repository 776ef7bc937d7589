#include "sensorclouds/ros2/point_cloud2.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cstring>
#include <optional>
#include <set>

namespace sc::ros2 {

std::string_view name_of(PointDatatype t) {
  switch (t) {
    case PointDatatype::int8:
      return "INT8";
    case PointDatatype::uint8:
      return "UINT8";
    case PointDatatype::int16:
      return "INT16";
    case PointDatatype::uint16:
      return "UINT16";
    case PointDatatype::int32:
      return "INT32";
    case PointDatatype::uint32:
      return "UINT32";
    case PointDatatype::float32:
      return "FLOAT32";
    case PointDatatype::float64:
      return "FLOAT64";
  }
  return "?";
}

std::size_t size_of(PointDatatype t) {
  switch (t) {
    case PointDatatype::int8:
    case PointDatatype::uint8:
      return 1;
    case PointDatatype::int16:
    case PointDatatype::uint16:
      return 2;
    case PointDatatype::int32:
    case PointDatatype::uint32:
    case PointDatatype::float32:
      return 4;
    case PointDatatype::float64:
      return 8;
  }
  return 0;
}

namespace {

std::optional<FieldType> frame_type_of(PointDatatype t, std::uint32_t count) {
  if (t == PointDatatype::float32 && count == 3) return FieldType::vec3f;
  if (count != 1) return std::nullopt;
  switch (t) {
    case PointDatatype::int8:
    case PointDatatype::int16:
    case PointDatatype::int32:
      return FieldType::i32;
    case PointDatatype::uint8:
      return FieldType::u8;
    case PointDatatype::uint16:
      return FieldType::u16;
    case PointDatatype::uint32:
      return FieldType::u32;
    case PointDatatype::float32:
      return FieldType::f32;
    case PointDatatype::float64:
      return FieldType::f64;
  }
  return std::nullopt;
}

template <class T>
T load(const std::uint8_t* p, bool swap) {
  using U = std::conditional_t<
      sizeof(T) == 8, std::uint64_t,
      std::conditional_t<sizeof(T) == 4, std::uint32_t,
                         std::conditional_t<sizeof(T) == 2, std::uint16_t, std::uint8_t>>>;
  U u;
  std::memcpy(&u, p, sizeof(U));
  if constexpr (sizeof(U) > 1) {
    if (swap) u = byte_swapped(u);
  }
  return std::bit_cast<T>(u);
}

// Copies one field of every point into a column of D, point (r, c) at r * row_step + c *
// point_step + offset.
template <class S, class D>
void copy_field(const PointCloud2& cloud, const CloudLayout& l, std::uint32_t offset,
                std::uint32_t components, bool swap, D* out) {
  const std::uint8_t* data = cloud.data._buffer;
  std::size_t i = 0;
  for (std::uint32_t r = 0; r < l.height; ++r) {
    const std::uint8_t* row = data + std::size_t{r} * l.row_step + offset;
    for (std::uint32_t c = 0; c < l.width; ++c, ++i) {
      const std::uint8_t* p = row + std::size_t{c} * l.point_step;
      for (std::uint32_t k = 0; k < components; ++k)
        out[i * components + k] = static_cast<D>(load<S>(p + k * sizeof(S), swap));
    }
  }
}

template <class D>
void copy_as(const PointCloud2& cloud, const CloudLayout& l, const CloudField& f, D* out) {
  constexpr bool kLittleHost = std::endian::native == std::endian::little;
  const bool swap = l.big_endian == kLittleHost;
  switch (f.datatype) {
    case PointDatatype::int8:
      return copy_field<std::int8_t>(cloud, l, f.offset, 1, swap, out);
    case PointDatatype::uint8:
      return copy_field<std::uint8_t>(cloud, l, f.offset, 1, swap, out);
    case PointDatatype::int16:
      return copy_field<std::int16_t>(cloud, l, f.offset, 1, swap, out);
    case PointDatatype::uint16:
      return copy_field<std::uint16_t>(cloud, l, f.offset, 1, swap, out);
    case PointDatatype::int32:
      return copy_field<std::int32_t>(cloud, l, f.offset, 1, swap, out);
    case PointDatatype::uint32:
      return copy_field<std::uint32_t>(cloud, l, f.offset, 1, swap, out);
    case PointDatatype::float32:
      return copy_field<float>(cloud, l, f.offset, f.count, swap, out);
    case PointDatatype::float64:
      return copy_field<double>(cloud, l, f.offset, 1, swap, out);
  }
}

}  // namespace

const CloudField* CloudLayout::find(std::string_view name) const {
  for (const CloudField& f : fields) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

std::vector<FieldDecl> CloudLayout::frame_fields() const {
  std::vector<FieldDecl> out;
  for (const CloudField& f : fields) {
    if (f.frame_type) out.push_back({f.name, *f.frame_type});
  }
  return out;
}

CloudLayout check_layout(const PointCloud2& cloud) {
  CloudLayout l;
  l.width = cloud.width;
  l.height = cloud.height;
  l.point_step = cloud.point_step;
  l.row_step = cloud.row_step;
  l.big_endian = cloud.is_bigendian;
  std::set<std::string, std::less<>> names;
  for (std::uint32_t i = 0; i < cloud.fields._length; ++i) {
    const PointField& pf = cloud.fields._buffer[i];
    const std::string name = pf.name != nullptr ? pf.name : "";
    if (pf.datatype < 1 || pf.datatype > 8)
      throw MessageError(
          fmt::format("PointCloud2: field '{}' has datatype {}, not one of INT8 (1) .. FLOAT64 (8)",
                      name, pf.datatype));
    const auto type = static_cast<PointDatatype>(pf.datatype);
    if (pf.count == 0) throw MessageError(fmt::format("PointCloud2: field '{}' has count 0", name));
    const std::uint64_t end = std::uint64_t{pf.offset} + std::uint64_t{pf.count} * size_of(type);
    if (end > cloud.point_step)
      throw MessageError(fmt::format(
          "PointCloud2: field '{}' ({} x {} at offset {}) ends at byte {}, past point_step {}",
          name, pf.count, name_of(type), pf.offset, end, cloud.point_step));
    if (!names.insert(name).second)
      throw MessageError(fmt::format("PointCloud2: field '{}' is declared twice", name));
    l.fields.push_back({name, type, pf.offset, pf.count, frame_type_of(type, pf.count)});
  }
  const std::uint64_t row = std::uint64_t{cloud.width} * cloud.point_step;
  if (cloud.height > 0 && cloud.width > 0 && cloud.row_step < row)
    throw MessageError(
        fmt::format("PointCloud2: row_step {} is less than width {} x point_step {} = {}",
                    cloud.row_step, cloud.width, cloud.point_step, row));
  // The last row need only hold its points (some drivers trim its padding).
  const std::uint64_t needed = cloud.height == 0 || cloud.width == 0
                                   ? 0
                                   : std::uint64_t{cloud.row_step} * (cloud.height - 1) + row;
  if (cloud.data._length < needed ||
      cloud.data._length > std::uint64_t{cloud.row_step} * cloud.height)
    throw MessageError(
        fmt::format("PointCloud2: {} bytes of data, but height {} x row_step {} declares {}",
                    cloud.data._length, cloud.height, cloud.row_step,
                    std::uint64_t{cloud.row_step} * cloud.height));
  return l;
}

void to_frame(const PointCloud2& cloud, const CloudLayout& layout,
              std::span<const FieldDecl> fields, OwnedFrame& frame) {
  for (const FieldDecl& want : fields) {
    const CloudField* f = layout.find(want.name);
    if (f == nullptr || f->frame_type != want.type) {
      std::string have;
      for (const CloudField& g : layout.fields)
        have += fmt::format("{}{} {}{}", have.empty() ? "" : ", ", g.name, name_of(g.datatype),
                            g.count == 1 ? std::string() : fmt::format(" x {}", g.count));
      throw MessageError(fmt::format("PointCloud2: no field {} of type {} (the cloud has {})",
                                     want.name, sc::name_of(want.type), have));
    }
  }
  frame.reshape(fields, layout.points());
  for (const FieldDecl& want : fields) {
    const CloudField& f = *layout.find(want.name);
    std::byte* out = frame.data(want.name);
    switch (want.type) {
      case FieldType::f32:
        copy_as(cloud, layout, f, reinterpret_cast<float*>(out));
        break;
      case FieldType::f64:
        copy_as(cloud, layout, f, reinterpret_cast<double*>(out));
        break;
      case FieldType::i32:
        copy_as(cloud, layout, f, reinterpret_cast<std::int32_t*>(out));
        break;
      case FieldType::u8:
        copy_as(cloud, layout, f, reinterpret_cast<std::uint8_t*>(out));
        break;
      case FieldType::u16:
        copy_as(cloud, layout, f, reinterpret_cast<std::uint16_t*>(out));
        break;
      case FieldType::u32:
        copy_as(cloud, layout, f, reinterpret_cast<std::uint32_t*>(out));
        break;
      case FieldType::vec3f:
        copy_as(cloud, layout, f, reinterpret_cast<float*>(out));
        break;
    }
  }
  const bool organized = cloud.height > 1;
  frame.width = organized ? layout.width : static_cast<std::uint32_t>(layout.points());
  frame.height = organized ? layout.height : 1;
  frame.stamp_s = seconds(cloud.header.stamp);
}

void pack(std::span<const FrameColumn> columns, std::size_t count, CloudBuffer& buffer,
          PointCloud2& cloud) {
  struct Part {
    std::size_t column;
    PointDatatype type;
    std::uint32_t count;
  };
  std::vector<Part> parts;  // small: one per column
  buffer.names.clear();
  for (std::size_t i = 0; i < columns.size(); ++i) {
    const FrameColumn& c = columns[i];
    buffer.names.emplace_back(c.name);
    switch (c.type) {
      case FieldType::f32:
        parts.push_back({i, PointDatatype::float32, 1});
        break;
      case FieldType::f64:
        parts.push_back({i, PointDatatype::float64, 1});
        break;
      case FieldType::i32:
        parts.push_back({i, PointDatatype::int32, 1});
        break;
      case FieldType::u8:
        parts.push_back({i, PointDatatype::uint8, 1});
        break;
      case FieldType::u16:
        parts.push_back({i, PointDatatype::uint16, 1});
        break;
      case FieldType::u32:
        parts.push_back({i, PointDatatype::uint32, 1});
        break;
      case FieldType::vec3f:
        parts.push_back({i, PointDatatype::float32, 3});
        break;
    }
  }
  buffer.fields.resize(parts.size());
  std::uint32_t step = 0;
  for (std::size_t j = 0; j < parts.size(); ++j) {
    const auto size = static_cast<std::uint32_t>(size_of(parts[j].type));
    step = (step + size - 1) / size * size;  // each field at its natural alignment
    buffer.fields[j] = {buffer.names[j].data(), step, static_cast<std::uint8_t>(parts[j].type),
                        parts[j].count};
    step += size * parts[j].count;
  }
  step = (step + 3) / 4 * 4;
  buffer.data.resize(count * step);
  for (std::size_t j = 0; j < parts.size(); ++j) {
    const FrameColumn& c = columns[parts[j].column];
    const std::size_t size = sc::size_of(c.type);
    const auto* src = static_cast<const std::uint8_t*>(c.data);
    std::uint8_t* dst = buffer.data.data() + buffer.fields[j].offset;
    for (std::size_t i = 0; i < count; ++i) std::memcpy(dst + i * step, src + i * size, size);
  }
  cloud.height = 1;
  cloud.width = static_cast<std::uint32_t>(count);
  cloud.fields._maximum = cloud.fields._length = static_cast<std::uint32_t>(buffer.fields.size());
  cloud.fields._buffer = buffer.fields.data();
  cloud.fields._release = false;
  cloud.is_bigendian = std::endian::native == std::endian::big;
  cloud.point_step = step;
  cloud.row_step = static_cast<std::uint32_t>(count * step);
  cloud.data._maximum = cloud.data._length = static_cast<std::uint32_t>(buffer.data.size());
  cloud.data._buffer = buffer.data.data();
  cloud.data._release = false;
  cloud.is_dense = true;
}

}  // namespace sc::ros2
