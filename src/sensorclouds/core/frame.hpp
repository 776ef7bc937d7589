// An incoming frame of points: named, typed columns (structure of arrays) owned by the device.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "sensorclouds/core/field_type.hpp"

namespace sc {

struct FrameColumn {
  std::string_view name;
  FieldType type = FieldType::f32;
  const void* data = nullptr;  // `count` values of `type`
};

/// A non-owning view of one frame. The data must stay valid until the cycle that consumes the
/// frame has finished.
struct PointFrame {
  double stamp_s = 0.0;
  std::uint64_t sequence = 0;
  std::size_t count = 0;
  std::span<const FrameColumn> columns;
  // Organized frames (images, scans as one row): count == width * height, row-major.
  // Unorganized: width == count, height == 1 (or both 0).
  std::uint32_t width = 0;
  std::uint32_t height = 0;

  const FrameColumn* find(std::string_view name) const {
    for (const FrameColumn& c : columns) {
      if (c.name == name) return &c;
    }
    return nullptr;
  }
};

/// A field a device promises its frames carry.
struct FieldDecl {
  std::string name;
  FieldType type = FieldType::f32;
};

}  // namespace sc
