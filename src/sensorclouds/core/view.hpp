// The views through which kernels reach data: only the fields their contract declares, with the
// declared role and type. Anything else is a compile-time error.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cfloat>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <type_traits>
#include <utility>

#include "sensorclouds/core/block_store.hpp"
#include "sensorclouds/core/contract.hpp"
#include "sensorclouds/core/grid.hpp"

namespace sc {

/// Codes a point-driven kernel's placement leaves in the x index when the point is dropped.
enum DropCode : std::int32_t { kOutOfGrid = -1, kNonFinite = -2, kNotPlaced = -3 };

/// A processor's (or voxel-driven inserter's) window on one voxel of the model.
///
/// kDense: every slot is a frame field and the voxel is active, so each access is a plain index
/// into a dense array (the common case, and the one loops over the active set vectorise).
template <class C, bool kDense = false>
class VoxelView {
 public:
  template <FixedString Name>
  auto read() const {
    constexpr std::size_t i = C::template index_of<Role::model_in, Name>();
    static_assert(i < C::size,
                  "read<>(): field not declared as a model input in the module's contract");
    using T = typename C::template slot_type<i>;
    const bool frame = kDense || (frame_slots_ >> i & 1u) != 0;
    if (!kDense && frame && !active_) return no_value<T>();  // a frame field not set this cycle
    T v;
    std::memcpy(&v, columns_[i] + (frame ? id_ : local_) * sizeof(T), sizeof(T));
    return v;
  }

  /// Writes a model output. On a voxel not active this cycle a frame field has no storage, and
  /// the write is dropped (only whole-map processors visit such voxels).
  template <FixedString Name, class V>
  void write(const V& value) {
    constexpr std::size_t i = C::template index_of<Role::model_out, Name>();
    static_assert(i < C::size,
                  "write<>(): field not declared as a model output in the module's contract");
    using T = typename C::template slot_type<i>;
    static_assert(std::is_same_v<V, T>,
                  "write<>(): the value's type is not the field's type in the module's contract; "
                  "convert it explicitly (sc::field_cast<T>(v) is defined for every value)");
    const bool frame = kDense || (frame_slots_ >> i & 1u) != 0;
    if (!kDense && frame && !active_) return;
    const T v = value;
    std::memcpy(columns_[i] + (frame ? id_ : local_) * sizeof(T), &v, sizeof(T));
  }

  /// Whether the voxel was touched this cycle (always true for processors over active voxels).
  bool active() const { return kDense || active_; }

  /// Fields named at registration rather than in the contract (e.g. an export's chosen fields),
  /// read as raw bytes; only the fields the module declared are reachable.
  std::size_t extra_count() const { return extra_.size(); }
  const std::byte* extra(std::size_t k, std::size_t element_bytes) const {
    const bool frame = kDense || (extra_frame_ >> k & 1u) != 0;
    return extra_[k] + (frame ? id_ : local_) * element_bytes;
  }

  VoxelIndex index() const { return store_->voxel_of_slot(slot_); }
  /// The voxel's centre in the world frame.
  Eigen::Vector3f center() const { return grid_->center_of(index()).template cast<float>(); }

  // --- set up by the framework ------------------------------------------------------------
  /// Sets every frame output to its reset value, so a kernel that writes conditionally leaves
  /// no value from an earlier cycle behind.
  void clear_frame_outputs() { clear_outputs(std::make_index_sequence<C::size>{}); }

  const Grid* grid_ = nullptr;
  const BlockStore* store_ = nullptr;
  // Frame slots: the column's base, indexed by id_. Persistent: the block's column, by local_.
  std::array<std::byte*, C::size> columns_{};
  std::uint64_t frame_slots_ = 0;  // bit i: slot i is a frame column
  std::span<const std::byte* const> extra_{};
  std::uint64_t extra_frame_ = 0;
  std::uint32_t id_ = 0;
  std::uint32_t local_ = 0;
  std::uint32_t slot_ = 0;
  bool active_ = true;

 private:
  template <std::size_t... I>
  void clear_outputs(std::index_sequence<I...>) {
    (clear_output<I>(), ...);
  }
  template <std::size_t I>
  void clear_output() {
    if constexpr (C::slots[I].role == Role::model_out) {
      using T = typename C::template slot_type<I>;
      if (kDense || (frame_slots_ >> I & 1u) != 0) {
        const T v = no_value<T>();
        std::memcpy(columns_[I] + id_ * sizeof(T), &v, sizeof(T));
      }
    }
  }
};

/// What a point-driven inserter gets besides its point: the device's pose and identity.
struct InsertContext {
  Eigen::Matrix3f R_world_sensor = Eigen::Matrix3f::Identity();
  Eigen::Vector3f t_world_sensor = Eigen::Vector3f::Zero();
  float weight = 1.0f;
  double stamp_s = 0.0;
};

/// A point-driven inserter's read access to one point of the incoming frame.
template <class C>
class PointInput {
 public:
  template <FixedString Name>
  auto read() const {
    constexpr std::size_t i = C::template index_of<Role::data_in, Name>();
    static_assert(i < C::size,
                  "read<>(): field not declared as a data input in the module's contract");
    using T = typename C::template slot_type<i>;
    if constexpr (std::is_same_v<T, Vec3f>) {
      // Component by component: a whole-struct load keeps the point loop from vectorising.
      const float* f = static_cast<const float*>(columns_[i]) + 3 * index_;
      return Vec3f{f[0], f[1], f[2]};
    } else {
      return static_cast<const T*>(columns_[i])[index_];
    }
  }
  /// The point's number in its frame (row-major pixel index for images).
  std::size_t index() const { return index_; }

  std::array<const void*, C::size> columns_{};
  std::size_t index_ = 0;
};

/// A point-driven inserter's output for one point: the voxel it lands in and the values it
/// hands to the aggregators of the fields it writes.
template <class C>
class PointOutput {
 public:
  /// Places the point at a world position. A point that is not finite or lies outside the grid
  /// is dropped (and counted) by the framework.
  void place(const Eigen::Vector3f& p_world) {
    const bool finite = (std::abs(p_world.x()) <= FLT_MAX) & (std::abs(p_world.y()) <= FLT_MAX) &
                        (std::abs(p_world.z()) <= FLT_MAX);
    const std::int32_t ix = axis_index(p_world.x(), *mapping_, 0);
    ix_[index_] = finite ? ix : kNonFinite;
    iy_[index_] = axis_index(p_world.y(), *mapping_, 1);
    iz_[index_] = axis_index(p_world.z(), *mapping_, 2);
  }

  /// After place(): the point is not inserted after all (counted as not placed).
  void drop() { ix_[index_] = kNotPlaced; }
  /// drop() when `condition` holds, without a branch (the kernel loop stays vectorisable).
  void drop_if(bool condition) {
    ix_[index_] = condition ? static_cast<std::int32_t>(kNotPlaced) : ix_[index_];
  }

  template <FixedString Name, class V>
  void write(const V& value) {
    constexpr std::size_t i = C::template index_of<Role::model_out, Name>();
    static_assert(i < C::size,
                  "write<>(): field not declared as a model output in the module's contract");
    using T = typename C::template slot_type<i>;
    static_assert(std::is_same_v<V, T>,
                  "write<>(): the value's type is not the field's type in the module's contract; "
                  "convert it explicitly (sc::field_cast<T>(v) is defined for every value)");
    if constexpr (std::is_same_v<T, Vec3f>) {
      const Vec3f v = value;
      float* f = static_cast<float*>(columns_[i]) + 3 * index_;
      f[0] = v.x;
      f[1] = v.y;
      f[2] = v.z;
    } else {
      static_cast<T*>(columns_[i])[index_] = value;
    }
  }

  std::array<void*, C::size> columns_{};
  std::int32_t* ix_ = nullptr;
  std::int32_t* iy_ = nullptr;
  std::int32_t* iz_ = nullptr;
  const Grid::Mapping* mapping_ = nullptr;
  std::size_t index_ = 0;
};

}  // namespace sc
