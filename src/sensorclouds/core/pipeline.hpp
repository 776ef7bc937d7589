// The built pipeline: the model's columns composed from the contracts, the modules in execution
// order, and the real-time cycle that runs them.
#pragma once

#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "sensorclouds/core/aggregator.hpp"
#include "sensorclouds/core/block_store.hpp"
#include "sensorclouds/core/device.hpp"
#include "sensorclouds/core/executor.hpp"
#include "sensorclouds/core/grid.hpp"
#include "sensorclouds/core/insert_counts.hpp"
#include "sensorclouds/core/processor_node.hpp"
#include "sensorclouds/core/stage_timer.hpp"

namespace sc {

/// An aggregator as registered: which fields it governs and how to make its node per type.
struct AggregatorRegistration {
  std::string module;
  std::vector<std::string> fields;
  std::function<std::unique_ptr<AggregatorNode>(FieldType, std::size_t)> make;
};

struct PipelineOptions {
  std::size_t block_capacity = 8192;     // 4^3-voxel blocks in the pool
  std::size_t active_capacity = 131072;  // voxels one cycle may touch
  int threads = 1;
};

struct InserterStats {
  std::string device;
  std::string module;
  InsertCounts cycle;  // the last cycle
  InsertCounts total;  // since build
};

/// A model field as composed at build.
struct FieldInfo {
  std::string name;
  FieldType type = FieldType::f32;
  Lifetime lifetime = Lifetime::frame;
  std::size_t column = 0;
  std::vector<std::string> writers;  // "device/inserter" or processor names
  std::string aggregator;            // governing aggregator; empty for processor outputs
};

/// One entry of the execution order.
struct StepInfo {
  enum class Stage { insert, aggregate, process } stage;
  std::string name;
  std::vector<std::string> reads;
  std::vector<std::string> writes;
};

enum class StageId : std::size_t { reset, insert, aggregate, process, cycle, count };

class Pipeline {
 public:
  /// Validates every contract against the whole graph and allocates all memory. Throws
  /// BuildError naming the module and field at fault.
  Pipeline(const Grid& grid, std::vector<Device*> devices,
           std::vector<AggregatorRegistration> aggregators,
           std::vector<std::unique_ptr<ProcessorNode>> processors, const PipelineOptions& options);
  ~Pipeline();
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  /// One cycle: reset the last frame, take each device's newest frame, insert, finalize the
  /// aggregators, run the processors. Allocates nothing after the first cycle.
  void execute();

  const Grid& grid() const { return grid_; }
  const BlockStore& store() const { return *store_; }
  std::span<const FieldInfo> fields() const { return fields_; }
  const FieldInfo* field(std::string_view name) const;
  std::span<const StepInfo> steps() const { return step_info_; }
  std::span<const InserterStats> inserter_stats() const { return inserter_stats_; }
  std::uint64_t cycles() const { return cycles_; }
  int threads() const { return executor_.threads(); }
  /// Keeps the pipeline's worker threads off one CPU (see Executor::keep_workers_off): for a
  /// caller that pins the cycle, and threads it shares a core with, to that CPU.
  void keep_workers_off(int cpu) { executor_.keep_workers_off(cpu); }

  /// A field's value at a voxel: nullopt when the voxel's block is not allocated or the type
  /// does not match; the field's reset value when a frame field was not set this cycle.
  template <FieldValue T>
  std::optional<T> value(std::string_view field_name, VoxelIndex v) const;
  /// Calls f(VoxelIndex) for every voxel touched by the last cycle, in the order first touched.
  void for_each_active(const std::function<void(VoxelIndex)>& f) const;
  std::size_t active_voxels() const { return store_->active_count(); }

  /// Bytes of model memory, all reserved at build.
  std::size_t model_bytes() const;
  const DurationRing& timing(StageId s) const { return timings_[static_cast<std::size_t>(s)]; }
  /// Stages in order, modules, fields with types and lifetimes, memory.
  std::string describe() const;

 private:
  struct Impl;
  void run_inserter(std::size_t step);
  void run_wide(std::size_t step, std::size_t points, const InsertContext& ctx, InsertCounts& c);
  void reset();

  Grid grid_;
  Executor executor_;
  std::unique_ptr<BlockStore> store_;
  std::vector<FieldInfo> fields_;
  std::vector<StepInfo> step_info_;
  std::vector<InserterStats> inserter_stats_;
  std::unique_ptr<Impl> impl_;
  std::uint64_t cycles_ = 0;
  std::array<DurationRing, static_cast<std::size_t>(StageId::count)> timings_;
};

template <FieldValue T>
std::optional<T> Pipeline::value(std::string_view field_name, VoxelIndex v) const {
  const FieldInfo* f = field(field_name);
  if (f == nullptr || f->type != field_type_of<T>()) return std::nullopt;
  if (v.x < 0 || v.y < 0 || v.z < 0 || v.x >= grid_.n() || v.y >= grid_.n() || v.z >= grid_.n())
    return std::nullopt;
  constexpr int e = BlockStore::kEdgeBits;
  const std::uint32_t b =
      store_->find(static_cast<std::uint32_t>(v.x) >> e, static_cast<std::uint32_t>(v.y) >> e,
                   static_cast<std::uint32_t>(v.z) >> e);
  if (b == BlockStore::kNone) return std::nullopt;
  constexpr std::uint32_t m = BlockStore::kEdge - 1;
  const std::uint32_t local = (static_cast<std::uint32_t>(v.x) & m) |
                              (static_cast<std::uint32_t>(v.y) & m) << e |
                              (static_cast<std::uint32_t>(v.z) & m) << (2 * e);
  T out;
  const std::byte* src;
  if (!store_->is_frame(f->column)) {
    src = store_->block_column(b, f->column) + local * sizeof(T);
  } else if (store_->is_active(b, local)) {
    src = store_->frame_column(f->column) + store_->active_id(b, local) * sizeof(T);
  } else {
    src = store_->column_spec(f->column).reset_value.data();
  }
  std::memcpy(&out, src, sizeof(T));
  return out;
}

}  // namespace sc
