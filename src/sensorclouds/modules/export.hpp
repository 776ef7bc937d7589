// Copies the voxels a mask selects (centres and chosen fields) into a buffer allocated at build.
#pragma once

#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "sensorclouds/core/binding.hpp"
#include "sensorclouds/core/field_type.hpp"
#include "sensorclouds/core/module.hpp"

namespace sc {

/// Where an Export processor writes; owned by the application, filled anew each cycle.
class ExportBuffer {
 public:
  explicit ExportBuffer(std::size_t capacity)
      : capacity_(capacity), centers_(capacity), voxels_(capacity) {}

  std::size_t size() const { return count_; }
  std::size_t capacity() const { return capacity_; }
  /// Selected voxels that did not fit this cycle.
  std::size_t overflow() const { return overflow_; }
  const Vec3f& center(std::size_t i) const { return centers_[i]; }
  VoxelIndex voxel(std::size_t i) const { return voxels_[i]; }
  std::size_t field_count() const { return types_.size(); }
  FieldType field_type(std::size_t f) const { return types_[f]; }
  template <FieldValue T>
  T value(std::size_t f, std::size_t i) const {
    T v;
    std::memcpy(&v, columns_[f].data() + i * sizeof(T), sizeof(T));
    return v;
  }

  // --- used by Export -----------------------------------------------------------------------
  void prepare(std::span<const FieldType> types) {
    types_.assign(types.begin(), types.end());
    columns_.resize(types.size());
    for (std::size_t f = 0; f < types.size(); ++f)
      columns_[f].assign(capacity_ * size_of(types[f]), std::byte{0});
  }
  void clear() { count_ = overflow_ = 0; }
  template <class View>
  void push(const View& v) {
    if (count_ == capacity_) {
      ++overflow_;
      return;
    }
    const Eigen::Vector3f c = v.center();
    centers_[count_] = {c.x(), c.y(), c.z()};
    voxels_[count_] = v.index();
    for (std::size_t f = 0; f < types_.size(); ++f) {
      const std::size_t bytes = size_of(types_[f]);
      std::memcpy(columns_[f].data() + count_ * bytes, v.extra(f, bytes), bytes);
    }
    ++count_;
  }

 private:
  std::size_t capacity_;
  std::vector<Vec3f> centers_;
  std::vector<VoxelIndex> voxels_;
  std::vector<FieldType> types_;
  std::vector<std::vector<std::byte>> columns_;
  std::size_t count_ = 0;
  std::size_t overflow_ = 0;
};

inline void prepare_export(ExportBuffer* out, std::span<const FieldType> types,
                           std::string_view module) {
  if (out == nullptr)
    throw BuildError("processor '" + std::string(module) + "' has no output buffer");
  out->prepare(types);
}

struct Export {
  static constexpr std::string_view name = "export";
  static constexpr bool parallel = false;  // one buffer, filled in a deterministic order
  using contract = Contract<ModelIn<"mask", std::uint8_t>>;

  std::string mask = "mask";
  std::vector<std::string> fields;  // copied for each selected voxel
  ExportBuffer* out = nullptr;

  Bindings bindings() const { return {{"mask", mask}}; }
  std::vector<std::string> extra_reads() const { return fields; }
  void prepare(std::span<const FieldType> types) { prepare_export(out, types, name); }
  void begin_cycle() { out->clear(); }

  template <class View>
  void operator()(View& v) {
    if (v.template read<"mask">() != 0) out->push(v);
  }
};

/// Copies every active voxel (centres and chosen fields), e.g. a voxel filter's output.
struct ExportActive {
  static constexpr std::string_view name = "export_active";
  static constexpr bool parallel = false;
  using contract = Contract<>;

  std::vector<std::string> fields;
  ExportBuffer* out = nullptr;

  std::vector<std::string> extra_reads() const { return fields; }
  void prepare(std::span<const FieldType> types) { prepare_export(out, types, name); }
  void begin_cycle() { out->clear(); }

  template <class View>
  void operator()(View& v) {
    out->push(v);
  }
};

}  // namespace sc
