// PlyCloud: the in-memory vertex columns, and conversions to and from PCD clouds.
#include <algorithm>
#include <stdexcept>
#include <string>

#include "sensorclouds/io/ply.hpp"
#include "sensorclouds/io/ply_detail.hpp"

namespace sc::io {
namespace {

using detail::cat;
using detail::in_quotes;

// Names end up space-separated on "property" lines, so they must be one clean token.
void check_column_name(std::string_view name) {
  if (name.empty()) {
    throw std::invalid_argument("PLY column names must not be empty");
  }
  const bool clean = std::all_of(name.begin(), name.end(), [](char c) {
    const auto byte = static_cast<unsigned char>(c);
    return byte > 0x20 && byte != 0x7f;
  });
  if (!clean) {
    throw std::invalid_argument(
        cat("PLY column name ", in_quotes(name), " contains whitespace or control characters"));
  }
}

// The PLY type of a PCD TYPE/SIZE, or throws for the 64-bit integers PLY lacks.
PlyType ply_type_for(const PcdField& field) {
  switch (field.type) {
    case PcdType::kFloat:
      return field.size == 4 ? PlyType::kFloat32 : PlyType::kFloat64;
    case PcdType::kSigned:
      if (field.size == 1) return PlyType::kInt8;
      if (field.size == 2) return PlyType::kInt16;
      if (field.size == 4) return PlyType::kInt32;
      break;
    case PcdType::kUnsigned:
      if (field.size == 1) return PlyType::kUint8;
      if (field.size == 2) return PlyType::kUint16;
      if (field.size == 4) return PlyType::kUint32;
      break;
  }
  throw std::invalid_argument(cat("PCD field ", in_quotes(field.name), " is ",
                                  detail::type_name(field.type, field.size),
                                  ", which PLY cannot hold"));
}

PcdType pcd_type_for(PlyType type) {
  switch (type) {
    case PlyType::kFloat32:
    case PlyType::kFloat64:
      return PcdType::kFloat;
    case PlyType::kInt8:
    case PlyType::kInt16:
    case PlyType::kInt32:
      return PcdType::kSigned;
    case PlyType::kUint8:
    case PlyType::kUint16:
    case PlyType::kUint32:
      break;
  }
  return PcdType::kUnsigned;
}

}  // namespace

PlyCloud::PlyCloud(std::size_t size) : size_(size) {
  const auto bytes = detail::checked_mul(size, 8);
  if (!bytes || *bytes > detail::kMaxDataBytes) {
    throw std::invalid_argument(cat("PLY cloud of ", size, " vertices is too large"));
  }
}

PlyCloud PlyCloud::from_xyz(std::span<const float> x, std::span<const float> y,
                            std::span<const float> z) {
  if (x.size() != y.size() || x.size() != z.size()) {
    throw std::invalid_argument(
        cat("from_xyz: x, y and z have ", x.size(), ", ", y.size(), " and ", z.size(), " values"));
  }
  PlyCloud cloud(x.size());
  cloud.add_column<float>("x", x);
  cloud.add_column<float>("y", y);
  cloud.add_column<float>("z", z);
  return cloud;
}

PlyCloud PlyCloud::from_pcd(const PcdCloud& pcd) {
  PlyCloud cloud(pcd.size());
  for (const PcdField& field : pcd.fields()) {
    if (field.name == "_") {
      continue;
    }
    const PlyType type = ply_type_for(field);
    if (field.count == 1) {
      cloud.add_column(PlyColumn{field.name, type, field.data});
      continue;
    }
    // De-interleave point-major COUNT values into one column per element.
    for (std::size_t element = 0; element < field.count; ++element) {
      PlyColumn column{cat(field.name, '_', element), type, {}};
      column.data.resize(pcd.size() * field.size);
      for (std::size_t point = 0; point < pcd.size(); ++point) {
        const std::byte* from =
            field.data.data() + point * field.bytes_per_point() + element * field.size;
        std::copy(from, from + field.size, column.data.data() + point * field.size);
      }
      cloud.add_column(std::move(column));
    }
  }
  return cloud;
}

PcdCloud PlyCloud::to_pcd() const {
  PcdCloud cloud(size_, 1);
  for (const PlyColumn& column : columns_) {
    cloud.add_column(PcdField{column.name, pcd_type_for(column.type), ply_type_size(column.type), 1,
                              column.data});
  }
  return cloud;
}

const PlyColumn* PlyCloud::find(std::string_view name) const noexcept {
  const auto it = std::find_if(columns_.begin(), columns_.end(),
                               [name](const PlyColumn& column) { return column.name == name; });
  return it == columns_.end() ? nullptr : &*it;
}

std::size_t PlyCloud::checked_index(std::string_view name, PlyType type) const {
  const PlyColumn* column = find(name);
  if (column == nullptr) {
    throw std::invalid_argument(cat("the cloud has no column ", in_quotes(name)));
  }
  if (column->type != type) {
    throw std::invalid_argument(cat("column ", in_quotes(name), " is ", ply_type_name(column->type),
                                    ", not ", ply_type_name(type)));
  }
  return static_cast<std::size_t>(column - columns_.data());
}

XyzColumns PlyCloud::xyz() const& {
  const auto coordinate = [this](std::string_view name) {
    const PlyColumn* found_column = find(name);
    if (found_column == nullptr || found_column->type != PlyType::kFloat32) {
      const std::string found = found_column == nullptr
                                    ? std::string("there is none")
                                    : cat("it is ", ply_type_name(found_column->type));
      throw std::invalid_argument(
          cat("xyz() needs float columns x, y and z; for ", in_quotes(name), " ", found));
    }
    return this->column<float>(name);
  };
  return {coordinate("x"), coordinate("y"), coordinate("z")};
}

void PlyCloud::add_column(PlyColumn column) {
  check_column_name(column.name);
  if (find(column.name) != nullptr) {
    throw std::invalid_argument(cat("the cloud already has a column ", in_quotes(column.name)));
  }
  const std::size_t expected = size_ * ply_type_size(column.type);
  if (column.data.size() != expected) {
    throw std::invalid_argument(cat("column ", in_quotes(column.name), " has ", column.data.size(),
                                    " bytes; ", size_, " vertices need ", expected));
  }
  columns_.push_back(std::move(column));
}

void PlyCloud::add_zero_column(std::string name, PlyType type) {
  add_column(PlyColumn{std::move(name), type, std::vector<std::byte>(size_ * ply_type_size(type))});
}

}  // namespace sc::io
