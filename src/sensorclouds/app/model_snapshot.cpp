#include "sensorclouds/app/model_snapshot.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <utility>

#include "sensorclouds/io/pcd.hpp"
#include "sensorclouds/io/ply.hpp"

namespace sc::app {
namespace {

// Columns of an export, as float/u8/... byte columns named for the file.
struct OutColumn {
  std::string name;
  FieldType type;  // never vec3f: split into three f32 columns
  std::vector<std::byte> bytes;
};

void append_value(std::vector<OutColumn>& cols, std::size_t first, FieldType type,
                  const std::byte* value) {
  if (type == FieldType::vec3f) {
    for (std::size_t k = 0; k < 3; ++k) {
      auto& b = cols[first + k].bytes;
      b.insert(b.end(), value + 4 * k, value + 4 * k + 4);
    }
  } else {
    auto& b = cols[first].bytes;
    b.insert(b.end(), value, value + size_of(type));
  }
}

void add_columns(std::vector<OutColumn>& cols, const std::string& name, FieldType type) {
  if (type == FieldType::vec3f) {
    for (const char* axis : {"_x", "_y", "_z"}) {
      std::string n = name;
      n.append(axis);
      cols.push_back({n, FieldType::f32, {}});
    }
  } else {
    cols.push_back({name, type, {}});
  }
}

template <class T>
std::span<const T> typed(const std::vector<std::byte>& b) {
  return {reinterpret_cast<const T*>(b.data()), b.size() / sizeof(T)};
}

void write_columns(const ExportOutput& out, const std::string& path,
                   const std::vector<OutColumn>& cols, std::size_t count) {
  if (out.format == ExportOutput::Format::pcd) {
    io::PcdCloud cloud(count, 1);
    for (const OutColumn& c : cols) {
      visit_field_type(c.type, [&](auto tag) {
        using T = decltype(tag);
        if constexpr (io::kIsPcdValue<T>) cloud.add_column<T>(c.name, typed<T>(c.bytes));
      });
    }
    io::write_pcd(path, cloud, io::PcdEncoding::kBinary);
  } else {
    io::PlyCloud cloud(count);
    for (const OutColumn& c : cols) {
      visit_field_type(c.type, [&](auto tag) {
        using T = decltype(tag);
        if constexpr (io::kIsPlyValue<T>) cloud.add_column<T>(c.name, typed<T>(c.bytes));
      });
    }
    io::write_ply(path, cloud, io::PlyFormat::kBinaryLittleEndian);
  }
}

std::string export_path(const std::string& pattern, std::uint64_t cycle) {
  std::string path = pattern;
  const std::size_t at = path.find("{cycle}");
  if (at != std::string::npos) path.replace(at, 7, fmt::format("{:08}", cycle));
  return path;
}

}  // namespace

ModelSnapshot snapshot(const Pipeline& pipeline, const std::vector<std::string>& fields) {
  ModelSnapshot s;
  pipeline.for_each_active([&](VoxelIndex v) { s.voxels.push_back(v); });
  std::vector<const FieldInfo*> infos;
  if (fields.empty()) {
    for (const FieldInfo& f : pipeline.fields()) infos.push_back(&f);
  } else {
    for (const std::string& name : fields) {
      const FieldInfo* f = pipeline.field(name);
      if (f == nullptr) throw std::invalid_argument("the model has no field '" + name + "'");
      infos.push_back(f);
    }
  }
  for (const FieldInfo* f : infos) {
    FieldValues values{f->name, f->type, {}};
    values.bytes.resize(s.voxels.size() * size_of(f->type));
    visit_field_type(f->type, [&](auto tag) {
      using T = decltype(tag);
      for (std::size_t i = 0; i < s.voxels.size(); ++i) {
        const std::optional<T> v = pipeline.value<T>(f->name, s.voxels[i]);
        const T value = v.value_or(no_value<T>());
        std::memcpy(values.bytes.data() + i * sizeof(T), &value, sizeof(T));
      }
    });
    s.fields.push_back(std::move(values));
  }
  return s;
}

ModelSnapshot persistent_snapshot(const Pipeline& pipeline) {
  const BlockStore& store = pipeline.store();
  std::vector<std::pair<std::array<std::uint32_t, 3>, std::uint32_t>> blocks;
  for (const std::uint32_t b : store.live_blocks()) blocks.push_back({store.block_coords(b), b});
  std::sort(blocks.begin(), blocks.end());
  ModelSnapshot s;
  for (const auto& [c, b] : blocks) {
    for (std::uint32_t l = 0; l < BlockStore::kVoxels; ++l)
      s.voxels.push_back(store.voxel_of_slot(BlockStore::slot_of(b, l)));
  }
  for (const FieldInfo& f : pipeline.fields()) {
    if (f.lifetime != Lifetime::persistent) continue;
    const std::size_t w = size_of(f.type);
    FieldValues values{f.name, f.type, {}};
    values.bytes.reserve(s.voxels.size() * w);
    for (const auto& [c, b] : blocks) {
      const std::byte* column = store.block_column(b, f.column);
      values.bytes.insert(values.bytes.end(), column, column + BlockStore::kVoxels * w);
    }
    s.fields.push_back(std::move(values));
  }
  return s;
}

std::string first_difference(const ModelSnapshot& a, const ModelSnapshot& b) {
  if (a.voxels.size() != b.voxels.size())
    return fmt::format("{} active voxels against {}", a.voxels.size(), b.voxels.size());
  for (std::size_t i = 0; i < a.voxels.size(); ++i) {
    if (!(a.voxels[i] == b.voxels[i])) return fmt::format("active voxel {} differs", i);
  }
  if (a.fields.size() != b.fields.size())
    return fmt::format("{} fields against {}", a.fields.size(), b.fields.size());
  for (std::size_t f = 0; f < a.fields.size(); ++f) {
    const FieldValues &x = a.fields[f], &y = b.fields[f];
    if (x.name != y.name || x.type != y.type)
      return fmt::format("field {} is {} against {}", f, x.name, y.name);
    const std::size_t w = size_of(x.type);
    for (std::size_t i = 0; i * w < x.bytes.size(); ++i) {
      if (std::memcmp(x.bytes.data() + i * w, y.bytes.data() + i * w, w) != 0)
        return fmt::format("field {} differs at active voxel {}", x.name, i);
    }
  }
  return "";
}

void write_export(const Application& app, const ExportOutput& out, std::uint64_t cycle) {
  const Pipeline& p = app.pipeline();
  const std::string path = export_path(out.path, cycle);
  const std::filesystem::path parent = std::filesystem::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) std::filesystem::create_directories(parent, ec);
  std::vector<OutColumn> cols;
  if (!out.from.empty()) {
    const NamedExport* x = nullptr;
    for (const NamedExport& n : app.exports()) x = n.name == out.from ? &n : x;
    const ExportBuffer& b = *x->buffer;
    add_columns(cols, "x", FieldType::f32);
    add_columns(cols, "y", FieldType::f32);
    add_columns(cols, "z", FieldType::f32);
    for (std::size_t f = 0; f < b.field_count(); ++f) {
      add_columns(cols, f < x->fields.size() ? x->fields[f] : fmt::format("field{}", f),
                  b.field_type(f));
    }
    for (std::size_t i = 0; i < b.size(); ++i) {
      const Vec3f c = b.center(i);
      append_value(cols, 0, FieldType::f32, reinterpret_cast<const std::byte*>(&c.x));
      append_value(cols, 1, FieldType::f32, reinterpret_cast<const std::byte*>(&c.y));
      append_value(cols, 2, FieldType::f32, reinterpret_cast<const std::byte*>(&c.z));
      std::size_t col = 3;
      for (std::size_t f = 0; f < b.field_count(); ++f) {
        visit_field_type(b.field_type(f), [&](auto tag) {
          using T = decltype(tag);
          const T v = b.value<T>(f, i);
          append_value(cols, col, b.field_type(f), reinterpret_cast<const std::byte*>(&v));
        });
        col += b.field_type(f) == FieldType::vec3f ? 3 : 1;
      }
    }
    write_columns(out, path, cols, b.size());
    return;
  }
  bool has_xyz = false;
  for (const std::string& f : out.fields) has_xyz = has_xyz || f == "x" || f == "y" || f == "z";
  std::vector<std::string> names = out.fields;
  if (!out.select.empty()) names.push_back(out.select);
  const ModelSnapshot s = snapshot(p, names);
  const std::size_t first = has_xyz ? 0 : 3;
  if (!has_xyz) {
    add_columns(cols, "x", FieldType::f32);
    add_columns(cols, "y", FieldType::f32);
    add_columns(cols, "z", FieldType::f32);
  }
  for (std::size_t f = 0; f < out.fields.size(); ++f)
    add_columns(cols, out.fields[f], s.fields[f].type);
  std::size_t count = 0;
  for (std::size_t i = 0; i < s.voxels.size(); ++i) {
    if (!out.select.empty() && s.fields.back().bytes[i] == std::byte{0}) continue;
    ++count;
    if (!has_xyz) {
      const Eigen::Vector3d c = p.grid().center_of(s.voxels[i]);
      const float xyz[3] = {static_cast<float>(c.x()), static_cast<float>(c.y()),
                            static_cast<float>(c.z())};
      for (std::size_t k = 0; k < 3; ++k)
        append_value(cols, k, FieldType::f32, reinterpret_cast<const std::byte*>(&xyz[k]));
    }
    std::size_t col = first;
    for (std::size_t f = 0; f < out.fields.size(); ++f) {
      const std::size_t w = size_of(s.fields[f].type);
      append_value(cols, col, s.fields[f].type, s.fields[f].bytes.data() + i * w);
      col += s.fields[f].type == FieldType::vec3f ? 3 : 1;
    }
  }
  write_columns(out, path, cols, count);
}

}  // namespace sc::app
