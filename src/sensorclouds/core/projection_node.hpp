// Voxel-driven inserters: instead of running over a frame's points, they visit the model's active
// voxels, project each into the device's image and sample it (a thermal image onto the voxels the
// geometric sensors built). The position of a voxel is the model's x, y, z (so they run after the
// aggregators that finalize those fields); an occlusion test keeps voxels hidden from the camera
// out: a depth buffer of the voxels' footprints in the image, and only voxels within a margin of
// the nearest depth at their pixel are sampled.
//
// A module: contract with DataIn columns of the image, ModelIn<"x">, <"y">, <"z"> (f32), and its
// outputs; members `PinholeIntrinsics intrinsics` and `float occlusion_margin_m`; the kernel
//   void operator()(VoxelView<C>& v, const PixelInput<C>& px) const;
// is called for every visible voxel, with px reading the image at the voxel's pixel.
#pragma once

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <concepts>
#include <limits>
#include <memory>
#include <string>
#include <vector>

#include "sensorclouds/core/frame.hpp"
#include "sensorclouds/core/intrinsics.hpp"
#include "sensorclouds/core/processor_node.hpp"

namespace sc {

/// A voxel-driven inserter's read access to the image at one pixel: a PointInput at the pixel's
/// index, plus where the voxel landed.
template <class C>
class PixelInput : public PointInput<C> {
 public:
  /// The pixel and the voxel's depth along the optical axis.
  std::uint32_t u() const { return u_; }
  std::uint32_t v() const { return v_; }
  float depth_m() const { return depth_; }

  std::uint32_t u_ = 0, v_ = 0;
  float depth_ = 0.0f;
};

template <class P>
concept ProjectionInserterModule = HasContract<P> &&
    requires(const P& p, VoxelView<typename P::contract, false>& v,
             const PixelInput<typename P::contract>& px) {
  { p.intrinsics } -> std::convertible_to<PinholeIntrinsics>;
  { p.occlusion_margin_m } -> std::convertible_to<float>;
  p(v, px);
  requires P::contract::template index_of<Role::model_in, "x">() < P::contract::size;
  requires P::contract::template index_of<Role::model_in, "y">() < P::contract::size;
  requires P::contract::template index_of<Role::model_in, "z">() < P::contract::size;
};

/// What a projection did in its last cycle.
struct ProjectionCounts {
  std::uint64_t frames = 0;           // 1 when the cycle had a new image
  std::uint64_t frames_rejected = 0;  // the image lacked a column or had the wrong size
  std::uint64_t sampled = 0;          // voxels that got a value
  std::uint64_t occluded = 0;         // in view but hidden behind nearer voxels
  std::uint64_t outside = 0;          // behind the camera, outside the image, or no position
};

class ProjectionNode : public ProcessorNode {
 public:
  using ProcessorNode::ProcessorNode;
  /// The device's image this cycle (null: none) and the camera's pose at its timestamp.
  void set_source(const PointFrame* frame, const Eigen::Isometry3d& T_world_sensor) {
    frame_ = frame;
    T_sensor_world_ = T_world_sensor.inverse();
  }
  const ProjectionCounts& counts() const { return counts_; }
  const ProjectionCounts& totals() const { return totals_; }
  void set_name(std::string name) { rename(std::move(name)); }

 protected:
  const PointFrame* frame_ = nullptr;
  Eigen::Isometry3d T_sensor_world_ = Eigen::Isometry3d::Identity();
  ProjectionCounts counts_;
  ProjectionCounts totals_;
};

template <ProjectionInserterModule P>
class ProjectionNodeImpl final : public ProjectionNode {
  using C = typename P::contract;

 public:
  explicit ProjectionNodeImpl(const P& module)
      : ProjectionNode(std::string(module_name<P>()),
                       bind_slots<C>(module_name<P>(), bindings_of(module)), {},
                       ProcessorScope::active, false),
        module_(module) {
    const PinholeIntrinsics& k = module_.intrinsics;
    depth_.assign(k.pixel_count(), std::numeric_limits<float>::infinity());
    pixel_of_.clear();
  }

  void bind(std::vector<std::size_t> slot_columns, std::vector<std::size_t>,
            std::vector<FieldType>) override {
    slot_columns_ = std::move(slot_columns);
  }
  /// Scratch sized for the active set, at build.
  void reserve(std::size_t active_capacity) override { pixel_of_.resize(active_capacity); }

  void run(BlockStore& store, const Grid& grid, Executor&) override {
    counts_ = {};
    const std::size_t n = store.active_count();
    // Without an image this cycle every voxel's outputs keep their reset value.
    const auto clear_all = [&] {
      for_each_voxel(store, grid, n, [](VoxelView<C>& v, std::size_t) { v.clear_frame_outputs(); });
    };
    if (frame_ == nullptr) return clear_all();
    counts_.frames = 1;
    const PinholeIntrinsics& k = module_.intrinsics;
    PixelInput<C> px;
    for (std::size_t s = 0; s < C::size; ++s) {
      if (C::slots[s].role != Role::data_in) continue;
      const FrameColumn* col = frame_->find(slots()[s].field);
      if (col == nullptr || col->type != slots()[s].type || frame_->count != k.pixel_count()) {
        counts_.frames_rejected = 1;
        totals_.frames_rejected += 1;
        return clear_all();
      }
      px.columns_[s] = col->data;
    }
    const Eigen::Matrix3f R = T_sensor_world_.rotation().cast<float>();
    const Eigen::Vector3f t = T_sensor_world_.translation().cast<float>();
    const auto fx = static_cast<float>(k.fx), fy = static_cast<float>(k.fy);
    const auto cx = static_cast<float>(k.cx), cy = static_cast<float>(k.cy);
    const auto w = static_cast<std::int64_t>(k.width), h = static_cast<std::int64_t>(k.height);
    // Half a voxel's footprint in pixels at depth z is about r * f / (2 z).
    const float half_voxel = static_cast<float>(grid.resolution_m()) * 0.5f * std::max(fx, fy);
    std::fill(depth_.begin(), depth_.end(), std::numeric_limits<float>::infinity());
    // Pass 1: every voxel's footprint into the depth buffer.
    for_each_voxel(store, grid, n, [&](VoxelView<C>& v, std::size_t id) {
      const Eigen::Vector3f p(v.template read<"x">(), v.template read<"y">(),
                              v.template read<"z">());
      pixel_of_[id] = kNoPixel;
      const Eigen::Vector3f q = R * p + t;
      if (!(q.z() > 0.0f)) return;  // behind the camera, or NaN
      const float u = fx * q.x() / q.z() + cx, vv = fy * q.y() / q.z() + cy;
      const float ur = std::round(u), vr = std::round(vv);
      if (!(ur >= 0.0f && vr >= 0.0f && ur < static_cast<float>(w) && vr < static_cast<float>(h)))
        return;
      const auto pu = static_cast<std::int64_t>(ur), pv = static_cast<std::int64_t>(vr);
      pixel_of_[id] = static_cast<std::uint32_t>(pv * w + pu);
      // The pixels whose centres the voxel covers (at least its own).
      const float half = half_voxel / q.z();
      const std::int64_t u0 =
          std::max<std::int64_t>(0, std::min(pu, static_cast<std::int64_t>(std::ceil(u - half))));
      const std::int64_t u1 = std::min<std::int64_t>(
          w - 1, std::max(pu, static_cast<std::int64_t>(std::floor(u + half))));
      const std::int64_t v0 =
          std::max<std::int64_t>(0, std::min(pv, static_cast<std::int64_t>(std::ceil(vv - half))));
      const std::int64_t v1 = std::min<std::int64_t>(
          h - 1, std::max(pv, static_cast<std::int64_t>(std::floor(vv + half))));
      for (std::int64_t y = v0; y <= v1; ++y) {
        float* row = depth_.data() + y * w;
        for (std::int64_t x = u0; x <= u1; ++x) row[x] = std::min(row[x], q.z());
      }
    });
    // Pass 2: the visible voxels sample the image.
    const float margin = module_.occlusion_margin_m;
    for_each_voxel(store, grid, n, [&](VoxelView<C>& v, std::size_t id) {
      v.clear_frame_outputs();
      const std::uint32_t pixel = pixel_of_[id];
      if (pixel == kNoPixel) {
        ++counts_.outside;
        return;
      }
      const Eigen::Vector3f p(v.template read<"x">(), v.template read<"y">(),
                              v.template read<"z">());
      const float z = (R * p + t).z();
      if (z > depth_[pixel] + margin) {
        ++counts_.occluded;
        return;
      }
      px.index_ = pixel;
      px.u_ = static_cast<std::uint32_t>(pixel % static_cast<std::uint32_t>(w));
      px.v_ = static_cast<std::uint32_t>(pixel / static_cast<std::uint32_t>(w));
      px.depth_ = z;
      module_(v, px);
      ++counts_.sampled;
    });
    totals_.frames += 1;
    totals_.sampled += counts_.sampled;
    totals_.occluded += counts_.occluded;
    totals_.outside += counts_.outside;
  }

 private:
  static constexpr std::uint32_t kNoPixel = 0xffffffffu;

  template <class F>
  void for_each_voxel(BlockStore& store, const Grid& grid, std::size_t n, const F& f) {
    VoxelView<C> v;
    v.grid_ = &grid;
    v.store_ = &store;
    for (std::size_t s = 0; s < C::size; ++s) {
      if (C::slots[s].role == Role::data_in) continue;
      if (store.is_frame(slot_columns_[s])) {
        v.frame_slots_ |= std::uint64_t{1} << s;
        v.columns_[s] = store.frame_column(slot_columns_[s]);
      }
    }
    const auto slots_of_id = store.active_slots();
    std::uint32_t block = BlockStore::kNone;
    for (std::size_t id = 0; id < n; ++id) {
      const std::uint32_t slot = slots_of_id[id];
      if (BlockStore::block_of(slot) != block) {
        block = BlockStore::block_of(slot);
        for (std::size_t s = 0; s < C::size; ++s) {
          if (C::slots[s].role == Role::data_in || (v.frame_slots_ >> s & 1u) != 0) continue;
          v.columns_[s] = store.block_column(block, slot_columns_[s]);
        }
      }
      v.id_ = static_cast<std::uint32_t>(id);
      v.local_ = BlockStore::local_of(slot);
      v.slot_ = slot;
      f(v, id);
    }
  }

  P module_;
  std::vector<std::size_t> slot_columns_;
  std::vector<float> depth_;
  std::vector<std::uint32_t> pixel_of_;
};

}  // namespace sc
