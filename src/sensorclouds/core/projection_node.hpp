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
#include <utility>
#include <vector>

#include "sensorclouds/core/frame.hpp"
#include "sensorclouds/core/grid.hpp"
#include "sensorclouds/core/intrinsics.hpp"
#include "sensorclouds/core/processor_node.hpp"
#include "sensorclouds/core/projection_visibility.hpp"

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
                       ProcessorScope::active, true),
        module_(module) {
    reserve(0, 1);
  }

  void bind(std::vector<std::size_t> slot_columns, std::vector<std::size_t>,
            std::vector<FieldType>) override {
    slot_columns_ = std::move(slot_columns);
  }
  /// Scratch sized for the active set, and one depth buffer and one set of counts per thread,
  /// at build.
  void reserve(std::size_t active_capacity, int threads) override {
    threads_ = static_cast<std::size_t>(std::max(1, threads));
    pixels_ = module_.intrinsics.pixel_count();
    depth_.assign(threads_ * pixels_, std::numeric_limits<float>::infinity());
    thread_counts_.assign(threads_, ProjectionCounts{});
    pixel_of_.resize(active_capacity);
    z_of_.resize(active_capacity);
  }

  void run(BlockStore& store, const Grid& grid, Executor& pipeline_executor) override {
    // One depth buffer and one set of counts per thread, as reserve() sized them; an executor
    // with more threads than that (never the pipeline's own) runs this serially instead of
    // sharing them.
    Executor serial(1);
    Executor& executor = static_cast<std::size_t>(pipeline_executor.threads()) <= threads_
                             ? pipeline_executor
                             : serial;
    counts_ = {};
    const std::size_t n = store.active_count();
    // Without an image this cycle every voxel's outputs keep their reset value.
    const auto clear_all = [&] {
      executor.parallel_for(n, kGrain, [&](std::size_t begin, std::size_t end) {
        clear_frame_outputs(store, begin, end);
      });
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
    const auto w = static_cast<std::int64_t>(k.width);
    const std::int32_t w32 = k.width, h32 = k.height;
    const auto wf = static_cast<float>(k.width), hf = static_cast<float>(k.height);
    // Half a voxel's footprint in pixels at depth z is about r * f / (2 z).
    const float half_voxel = static_cast<float>(grid.resolution_m()) * 0.5f * std::max(fx, fy);
    const auto thread_slot = [&] { return static_cast<std::size_t>(executor.thread_index()); };
    const auto buffers = static_cast<std::size_t>(executor.threads());
    std::fill(depth_.begin(), depth_.begin() + static_cast<std::ptrdiff_t>(buffers * pixels_),
              std::numeric_limits<float>::infinity());
    // Pass 1: every voxel's footprint into its thread's depth buffer, a batch at a time: the
    // projection of a batch in one branch-free loop, then its footprints.
    const std::array<const float*, 3> xyz = dense_position(store);
    // R (column-major) and t as plain scalars, which the batch loop below keeps in registers.
    const float r0 = R(0, 0), r1 = R(1, 0), r2 = R(2, 0), r3 = R(0, 1), r4 = R(1, 1), r5 = R(2, 1),
                r6 = R(0, 2), r7 = R(1, 2), r8 = R(2, 2);
    const float tx = t.x(), ty = t.y(), tz = t.z();
    executor.parallel_for(n, kGrain, [&](std::size_t begin, std::size_t end) {
      float* depth = depth_.data() + thread_slot() * pixels_;
      // Copies in locals: as captured references, the stores below could alias them, which
      // keeps the batch loop from vectorising.
      const float c0 = r0, c1 = r1, c2 = r2, c3 = r3, c4 = r4, c5 = r5, c6 = r6, c7 = r7, c8 = r8;
      const float sx = tx, sy = ty, sz = tz, gx = fx, gy = fy, ox = cx, oy = cy, wl = wf, hl = hf;
      const float half_voxel_px = half_voxel;
      const std::int32_t wi = w32, hi = h32;
      alignas(64) float bx[kBatch], by[kBatch], bz[kBatch];
      alignas(64) std::int32_t bu0[kBatch], bu1[kBatch], bv0[kBatch], bv1[kBatch];
      for (std::size_t b0 = begin; b0 < end; b0 += kBatch) {
        const std::size_t m = std::min(kBatch, end - b0);
        std::uint32_t* const pixel_out = pixel_of_.data() + b0;
        float* const z_out = z_of_.data() + b0;
        if (xyz[0] != nullptr) {
          std::copy_n(xyz[0] + b0, m, bx);
          std::copy_n(xyz[1] + b0, m, by);
          std::copy_n(xyz[2] + b0, m, bz);
        } else {
          for_each_voxel(store, grid, b0, b0 + m, [&](VoxelView<C>& v, std::size_t id) {
            bx[id - b0] = v.template read<"x">();
            by[id - b0] = v.template read<"y">();
            bz[id - b0] = v.template read<"z">();
          });
        }
        for (std::size_t j = 0; j < m; ++j) {
          // R * p + t in scalars (an Eigen temporary keeps the loop from vectorising).
          const float qx = c0 * bx[j] + c3 * by[j] + c6 * bz[j] + sx;
          const float qy = c1 * bx[j] + c4 * by[j] + c7 * bz[j] + sy;
          const float qz = c2 * bx[j] + c5 * by[j] + c8 * bz[j] + sz;
          const bool ahead = qz > 0.0f;  // false behind the camera, or for NaN
          const float inv_z = 1.0f / (ahead ? qz : 1.0f);
          // Clamped a little beyond the image (NaN to its lower bound) so that the conversions
          // below are defined; the clamped values land outside the image.
          const float u = std::min(std::max(-2.0f, gx * qx * inv_z + ox), wl + 2.0f);
          const float v = std::min(std::max(-2.0f, gy * qy * inv_z + oy), hl + 2.0f);
          const std::int32_t pu = floor_to_int(u + 0.5f), pv = floor_to_int(v + 0.5f);
          const bool inside = ahead & (pu >= 0) & (pv >= 0) & (pu < wi) & (pv < hi);
          // The pixels whose centres the voxel covers (at least its own).
          const float half = std::min(half_voxel_px * inv_z, wl + hl);
          bu0[j] = std::max(0, std::min(pu, -floor_to_int(half - u)));
          bu1[j] = std::min(wi - 1, std::max(pu, floor_to_int(u + half)));
          bv0[j] = std::max(0, std::min(pv, -floor_to_int(half - v)));
          bv1[j] = std::min(hi - 1, std::max(pv, floor_to_int(v + half)));
          pixel_out[j] = inside ? static_cast<std::uint32_t>(pv * wi + pu) : kNoPixel;
          z_out[j] = qz;
        }
        // Consecutive voxels mostly land on the same pixels, and each minimum would wait on the
        // one before it through memory: the batch in four runs from its quarters, in turns (the
        // minimum does not depend on the order). Most voxels cover at most 2 x 2 pixels; which
        // do not (voxels near the camera), and which are out of view, comes in stretches of the
        // numbering (regions of the scene), so a branch predicts it.
        const std::size_t q = (m + 3) / 4;
        for (std::size_t i = 0; i < q; ++i) {
          for (std::size_t r = 0; r < 4; ++r) {
            const std::size_t j = i + r * q;
            if (j >= m || pixel_out[j] == kNoPixel) continue;
            if ((bu1[j] - bu0[j] <= 1) & (bv1[j] - bv0[j] <= 1)) [[likely]] {
              splat_2x2(depth, wi, bu0[j], bu1[j], bv0[j], bv1[j], z_out[j]);
            } else {
              for (std::int32_t y = bv0[j]; y <= bv1[j]; ++y) {
                float* row = depth + static_cast<std::ptrdiff_t>(y) * wi;
                for (std::int32_t x = bu0[j]; x <= bu1[j]; ++x)
                  row[x] = std::min(row[x], z_out[j]);
              }
            }
          }
        }
      }
    });
    // The nearest depth at each pixel over all threads' buffers (a minimum: the order in which
    // the threads ran does not matter).
    for (std::size_t b = 1; b < buffers; ++b) {
      const float* other = depth_.data() + b * pixels_;
      for (std::size_t i = 0; i < pixels_; ++i) depth_[i] = std::min(depth_[i], other[i]);
    }
    // Pass 2: which voxels the camera sees (in view, and not behind the nearest depth at their
    // pixel by more than the margin), listed by a loop without branches, whose outcome follows
    // no pattern; every voxel's frame outputs reset; then the kernel on the listed voxels. A
    // batch at a time, so that the list and the outputs the kernel writes stay in cache.
    const float margin = module_.occlusion_margin_m;
    std::fill(thread_counts_.begin(), thread_counts_.end(), ProjectionCounts{});
    executor.parallel_for(n, kGrain, [&](std::size_t begin, std::size_t end) {
      const std::uint32_t* const pixel = pixel_of_.data();
      const float* const z = z_of_.data();
      const float* const nearest = depth_.data();
      const float within = margin;
      PixelInput<C> pixel_in = px;
      const auto width = static_cast<std::uint32_t>(w);
      std::size_t sampled = 0, outside = 0;
      alignas(64) std::uint32_t shown[kShownBatch];
      for (std::size_t b0 = begin; b0 < end; b0 += kShownBatch) {
        const std::size_t b1 = std::min(end, b0 + kShownBatch);
        const std::size_t count = list_visible(pixel, z, nearest, within, b0, b1, shown, outside);
        sampled += count;
        clear_frame_outputs(store, b0, b1);
        for_each_listed(store, grid, shown, count, [&](VoxelView<C>& v, std::size_t id) {
          pixel_in.index_ = pixel[id];
          pixel_in.u_ = pixel[id] % width;
          pixel_in.v_ = pixel[id] / width;
          pixel_in.depth_ = z[id];
          module_(v, pixel_in);
        });
      }
      ProjectionCounts& counts = thread_counts_[thread_slot()];
      counts.sampled += sampled;
      counts.outside += outside;
      counts.occluded += end - begin - sampled - outside;
    });
    for (const ProjectionCounts& c : thread_counts_) {
      counts_.sampled += c.sampled;
      counts_.occluded += c.occluded;
      counts_.outside += c.outside;
    }
    totals_.frames += 1;
    totals_.sampled += counts_.sampled;
    totals_.occluded += counts_.occluded;
    totals_.outside += counts_.outside;
  }

 private:
  // Voxels per parallel range: coarse, so the two threads hand off rarely.
  static constexpr std::size_t kGrain = 16384;

  // Voxels per batch of pass 1, and of pass 2.
  static constexpr std::size_t kBatch = 256;
  static constexpr std::size_t kShownBatch = 1024;

  /// The nearest depth z into the pixels [u0, u1] x [v0, v1] of a row-major depth buffer of
  /// width w, for a footprint of at most 2 x 2 pixels, without a branch: always two columns and
  /// two rows, the last the first again where the footprint is narrower (a minimum taken twice
  /// ends the same). The loads come before the stores, so none waits on this voxel's own store
  /// to a repeated pixel.
  static void splat_2x2(float* depth, std::int32_t w, std::int32_t u0, std::int32_t u1,
                        std::int32_t v0, std::int32_t v1, float z) {
    float* const r0 = depth + static_cast<std::ptrdiff_t>(v0) * w;
    float* const r1 = depth + static_cast<std::ptrdiff_t>(v1) * w;
    const float a00 = r0[u0], a01 = r0[u1], a10 = r1[u0], a11 = r1[u1];
    r0[u0] = std::min(a00, z);
    r0[u1] = std::min(a01, z);
    r1[u0] = std::min(a10, z);
    r1[u1] = std::min(a11, z);
  }

  /// The x, y, z columns when all three are frame fields (indexed by the active number), else
  /// nulls.
  std::array<const float*, 3> dense_position(const BlockStore& store) const {
    constexpr std::array<std::size_t, 3> slot = {C::template index_of<Role::model_in, "x">(),
                                                 C::template index_of<Role::model_in, "y">(),
                                                 C::template index_of<Role::model_in, "z">()};
    std::array<const float*, 3> out{};
    for (std::size_t a = 0; a < 3; ++a) {
      const std::size_t c = slot_columns_[slot[a]];
      if (!store.is_frame(c)) return {};
      out[a] = reinterpret_cast<const float*>(store.frame_column(c));
    }
    return out;
  }

  /// What VoxelView::clear_frame_outputs() does for each of the active voxels [begin, end): its
  /// frame outputs to no value (persistent ones keep theirs), a fill of each frame column.
  void clear_frame_outputs(BlockStore& store, std::size_t begin, std::size_t end) const {
    clear_columns(store, begin, end, std::make_index_sequence<C::size>{});
  }
  template <std::size_t... I>
  void clear_columns(BlockStore& store, std::size_t begin, std::size_t end,
                     std::index_sequence<I...>) const {
    (clear_column<I>(store, begin, end), ...);
  }
  template <std::size_t I>
  void clear_column(BlockStore& store, std::size_t begin, std::size_t end) const {
    if constexpr (C::slots[I].role == Role::model_out) {
      using T = typename C::template slot_type<I>;
      const std::size_t c = slot_columns_[I];
      if (store.is_frame(c))
        std::fill_n(reinterpret_cast<T*>(store.frame_column(c)) + begin, end - begin, no_value<T>());
    }
  }

  template <class F>
  void for_each_voxel(BlockStore& store, const Grid& grid, std::size_t begin, std::size_t end,
                      const F& f) const {
    visit(
        store, grid, end - begin, [begin](std::size_t k) { return begin + k; }, f);
  }
  /// f(view, id) for the active voxels ids[0, count).
  template <class F>
  void for_each_listed(BlockStore& store, const Grid& grid, const std::uint32_t* ids,
                       std::size_t count, const F& f) const {
    visit(
        store, grid, count, [ids](std::size_t k) { return std::size_t{ids[k]}; }, f);
  }
  template <class Id, class F>
  void visit(BlockStore& store, const Grid& grid, std::size_t count, const Id& id_of,
             const F& f) const {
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
    for (std::size_t k = 0; k < count; ++k) {
      const std::size_t id = id_of(k);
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
  std::size_t threads_ = 1;
  std::size_t pixels_ = 0;
  std::vector<float> depth_;  // threads_ buffers of pixels_ each
  std::vector<ProjectionCounts> thread_counts_;
  std::vector<std::uint32_t> pixel_of_;  // per active voxel: its pixel, or kNoPixel
  std::vector<float> z_of_;              // per active voxel: its depth along the optical axis
};

}  // namespace sc
