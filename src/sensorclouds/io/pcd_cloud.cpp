// PcdCloud: the in-memory cloud and the invariant that every column holds size() points.
#include <algorithm>
#include <string>

#include "sensorclouds/io/pcd.hpp"
#include "sensorclouds/io/pcd_detail.hpp"

namespace sc::io {
namespace {

using detail::cat;
using detail::in_quotes;
using detail::type_name;

// Names end up space-separated on the FIELDS line, so they must be one clean token.
void check_field_name(std::string_view name) {
  if (name.empty()) {
    throw std::invalid_argument("PCD field names must not be empty");
  }
  const bool clean = std::all_of(name.begin(), name.end(), [](char c) {
    const auto byte = static_cast<unsigned char>(c);
    return byte > 0x20 && byte != 0x7f && c != '#';
  });
  if (!clean) {
    throw std::invalid_argument(
        cat("PCD field name ", in_quotes(name), " contains whitespace, '#' or control characters"));
  }
}

std::size_t checked_product(std::size_t a, std::size_t b, const char* what) {
  const auto product = detail::checked_mul(a, b);
  if (!product || *product > detail::kMaxDataBytes) {
    throw std::invalid_argument(cat(what, " is too large"));
  }
  return static_cast<std::size_t>(*product);
}

}  // namespace

PcdCloud::PcdCloud(std::size_t width, std::size_t height) : width_(width), height_(height) {
  checked_product(width, height, "PCD cloud width * height");
}

PcdCloud PcdCloud::from_xyz(std::span<const float> x, std::span<const float> y,
                            std::span<const float> z) {
  if (x.size() != y.size() || x.size() != z.size()) {
    throw std::invalid_argument(
        cat("from_xyz: x, y and z have ", x.size(), ", ", y.size(), " and ", z.size(), " values"));
  }
  PcdCloud cloud(x.size(), 1);
  cloud.add_column<float>("x", x);
  cloud.add_column<float>("y", y);
  cloud.add_column<float>("z", z);
  return cloud;
}

void PcdCloud::reshape(std::size_t width, std::size_t height) {
  const auto product = detail::checked_mul(width, height);
  if (!product || *product != size()) {
    throw std::invalid_argument(
        cat("reshape to ", width, " x ", height, " does not keep the ", size(), " points"));
  }
  width_ = width;
  height_ = height;
}

const PcdField* PcdCloud::find(std::string_view name) const noexcept {
  const auto it = std::find_if(fields_.begin(), fields_.end(),
                               [name](const PcdField& field) { return field.name == name; });
  return it == fields_.end() ? nullptr : &*it;
}

std::size_t PcdCloud::bytes_per_point() const noexcept {
  std::size_t bytes = 0;
  for (const PcdField& field : fields_) {
    bytes += field.bytes_per_point();
  }
  return bytes;
}

std::size_t PcdCloud::checked_index(std::string_view name, PcdType type, std::size_t size) const {
  const PcdField* field = find(name);
  if (field == nullptr) {
    throw std::invalid_argument(cat("the cloud has no field ", in_quotes(name)));
  }
  if (field->type != type || field->size != size) {
    throw std::invalid_argument(cat("field ", in_quotes(name), " is ",
                                    type_name(field->type, field->size), ", not ",
                                    type_name(type, size)));
  }
  return static_cast<std::size_t>(field - fields_.data());
}

XyzColumns PcdCloud::xyz() const& {
  const auto coordinate = [this](std::string_view name) {
    const PcdField* field = find(name);
    if (field == nullptr || field->type != PcdType::kFloat || field->size != 4 ||
        field->count != 1) {
      const std::string found =
          field == nullptr
              ? std::string("there is none")
              : cat("it is ", type_name(field->type, field->size), " with COUNT ", field->count);
      throw std::invalid_argument(
          cat("xyz() needs F4 fields x, y and z with COUNT 1; for ", in_quotes(name), " ", found));
    }
    return column<float>(name);
  };
  return {coordinate("x"), coordinate("y"), coordinate("z")};
}

void PcdCloud::add_column(PcdField field) {
  check_field_name(field.name);
  if (field.name != "_" && find(field.name) != nullptr) {
    throw std::invalid_argument(cat("the cloud already has a field ", in_quotes(field.name)));
  }
  if (!detail::is_supported_value_type(field.type, field.size)) {
    throw std::invalid_argument(cat("field ", in_quotes(field.name), " has unsupported type ",
                                    type_name(field.type, field.size)));
  }
  if (field.count == 0) {
    throw std::invalid_argument(cat("field ", in_quotes(field.name), " has COUNT 0"));
  }
  const std::size_t expected =
      checked_product(size(), checked_product(field.size, field.count, "field size"), "column");
  if (field.data.size() != expected) {
    throw std::invalid_argument(cat("field ", in_quotes(field.name), " has ", field.data.size(),
                                    " bytes; ", size(), " points need ", expected));
  }
  fields_.push_back(std::move(field));
}

void PcdCloud::add_zero_column(std::string name, PcdType type, std::size_t size,
                               std::size_t count) {
  const std::size_t bytes =
      checked_product(this->size(), checked_product(size, count, "field size"), "column");
  add_column(PcdField{std::move(name), type, size, count, std::vector<std::byte>(bytes)});
}

}  // namespace sc::io
