// The model as values: every field of every active voxel, for comparisons (record and replay,
// YAML against C++) and for exports to PCD and PLY.
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/core/pipeline.hpp"

namespace sc::app {

struct FieldValues {
  std::string name;
  FieldType type = FieldType::f32;
  std::vector<std::byte> bytes;  // one value per voxel, in the snapshot's voxel order
  friend bool operator==(const FieldValues&, const FieldValues&) = default;
};

struct ModelSnapshot {
  std::vector<VoxelIndex> voxels;  // the active voxels, in the order first touched (or see below)
  std::vector<FieldValues> fields;
  friend bool operator==(const ModelSnapshot&, const ModelSnapshot&) = default;
};

/// The named fields (every model field when empty) of every active voxel.
ModelSnapshot snapshot(const Pipeline& pipeline, const std::vector<std::string>& fields = {});

/// Every persistent field (a log-odds map, say) of every voxel of every block the model holds,
/// active this cycle or not, blocks in coordinate order: what the model carries from one cycle
/// to the next beyond the active voxels.
ModelSnapshot persistent_snapshot(const Pipeline& pipeline);

/// The first difference between two snapshots ("voxel 12 field temperature: ..."), or "".
std::string first_difference(const ModelSnapshot& a, const ModelSnapshot& b);

/// Writes one export: voxel centres as x, y, z (f32) plus the chosen fields (vec3f as three
/// columns name_x, name_y, name_z). Throws io::FileError.
void write_export(const Application& app, const ExportOutput& out, std::uint64_t cycle);

}  // namespace sc::app
