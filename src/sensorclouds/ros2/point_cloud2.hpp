// sensor_msgs/PointCloud2 and frames: a cloud's declared layout checked against its bytes, its
// points copied into a frame's columns, and a frame's (or the model's) columns packed into a
// cloud.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "sensorclouds/core/frame.hpp"
#include "sensorclouds/core/frame_buffer.hpp"
#include "sensorclouds/ros2/messages.hpp"

namespace sc::ros2 {

/// A message whose fields disagree with each other (its layout, its sizes, its encoding).
class MessageError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// PointField datatypes.
enum class PointDatatype : std::uint8_t {
  int8 = 1,
  uint8 = 2,
  int16 = 3,
  uint16 = 4,
  int32 = 5,
  uint32 = 6,
  float32 = 7,
  float64 = 8
};
std::string_view name_of(PointDatatype t);
std::size_t size_of(PointDatatype t);

/// An unsigned integer with its bytes in the other order.
template <class U>
constexpr U byte_swapped(U u) {
  if constexpr (sizeof(U) == 8) return __builtin_bswap64(u);
  if constexpr (sizeof(U) == 4) return __builtin_bswap32(u);
  if constexpr (sizeof(U) == 2) return __builtin_bswap16(u);
  if constexpr (sizeof(U) == 1) return u;
}

/// One field of a checked cloud, and the frame field it becomes.
struct CloudField {
  std::string name;
  PointDatatype datatype = PointDatatype::float32;
  std::uint32_t offset = 0;
  std::uint32_t count = 1;
  /// The frame field: FLOAT32 f32, FLOAT64 f64, UINT8 u8, UINT16 u16, UINT32 u32, INT8, INT16
  /// and INT32 i32; FLOAT32 with count 3 vec3f. Null where none holds it (other counts).
  std::optional<FieldType> frame_type;
};

struct CloudLayout {
  std::uint32_t width = 0, height = 0, point_step = 0, row_step = 0;
  bool big_endian = false;
  std::vector<CloudField> fields;
  std::size_t points() const { return std::size_t{width} * height; }
  const CloudField* find(std::string_view name) const;
  /// The frame fields this cloud can deliver, in its order.
  std::vector<FieldDecl> frame_fields() const;
};

/// Checks that a cloud's fields fit in point_step, that row_step holds a row, that the data
/// holds height rows, that every datatype is known and every name given once. Throws
/// MessageError saying which field or size disagrees.
CloudLayout check_layout(const PointCloud2& cloud);

/// Copies the cloud's points into `frame` (reshaped to `fields`, each of which the cloud must
/// have with that type: MessageError otherwise): organized clouds keep width x height.
void to_frame(const PointCloud2& cloud, const CloudLayout& layout,
              std::span<const FieldDecl> fields, OwnedFrame& frame);

/// Packs columns into a PointCloud2 (little-endian, unorganized unless width * height given):
/// the cloud's fields point into `data`, which this resizes; f32 columns become FLOAT32, f64
/// FLOAT64, vec3f one FLOAT32 field of count 3, and so on (so that unpacking gives the same
/// columns back). The message's
/// sequences borrow `fields` and `data`: keep them while the message is used.
struct CloudBuffer {
  std::vector<std::string> names;
  std::vector<PointField> fields;
  std::vector<std::uint8_t> data;
};
void pack(std::span<const FrameColumn> columns, std::size_t count, CloudBuffer& buffer,
          PointCloud2& cloud);

}  // namespace sc::ros2
