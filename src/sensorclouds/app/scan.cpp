#include "sensorclouds/app/scan.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <unordered_map>

namespace sc::app {
namespace {

std::uint64_t key_of(VoxelIndex v, int n) {
  return static_cast<std::uint64_t>(v.x) +
         static_cast<std::uint64_t>(n) *
             (static_cast<std::uint64_t>(v.y) + static_cast<std::uint64_t>(n) * static_cast<std::uint64_t>(v.z));
}

VoxelIndex voxel_of(std::uint64_t key, int n) {
  const auto N = static_cast<std::uint64_t>(n);
  return {static_cast<std::int32_t>(key % N), static_cast<std::int32_t>(key / N % N),
          static_cast<std::int32_t>(key / (N * N))};
}

// The world built so far, for ICP's target: the centre of each voxel marked in at least `need`
// cycles. Centres, not the model's mean points: a voxel's mean mixes in the points of the very
// frames being registered, and pulls the target towards their error; the centres' rounding
// averages out over the many voxels of each plane.
std::vector<Eigen::Vector3f> world_so_far(
    const std::unordered_map<std::uint64_t, std::uint32_t>& seen, double need, const Grid& grid) {
  std::vector<Eigen::Vector3f> out;
  for (const auto& [key, cycles] : seen) {
    if (static_cast<double>(cycles) >= need)
      out.push_back(grid.center_of(voxel_of(key, grid.n())).cast<float>());
  }
  return out;
}

}  // namespace

ScanResult scan(Application& app, const ScanOptions& options) {
  safety::Monitor* monitor = app.monitor();
  if (monitor == nullptr) throw std::invalid_argument("scan needs an application with a safety: section");
  if (monitor->has_world())
    throw std::invalid_argument("scan builds the world: load the application without one");
  if (!(options.until_s > 0.0)) throw std::invalid_argument("scan: --until must be positive");
  Pipeline& pipeline = app.pipeline();
  const int n = pipeline.grid().n();
  std::vector<std::size_t> roi, mounted_roi;
  for (std::size_t s = 0; s < monitor->sensors().size(); ++s) {
    roi.push_back(pipeline.field(monitor->sensors()[s].roi_field)->column);
    if (!app.devices()[app.monitor_devices()[s]].icp) mounted_roi.push_back(roi.back());
  }
  // ICP registers against the mount-posed sensors' world, never against its own frames (which
  // would carry one frame's error into the next); where every sensor is registered, against
  // all the frames merged so far.
  if (mounted_roi.empty()) mounted_roi = roi;

  const double rate = app.rate_hz();
  const double t0 = app.next_frame_time().value_or(0.0);  // where the data starts
  const auto total = static_cast<std::uint64_t>(std::floor(options.until_s * rate + 1e-9)) + 1;
  std::unordered_map<std::uint64_t, std::uint32_t> hits;
  ScanResult result;
  ScanIcp icp(app);
  std::unordered_map<std::uint64_t, std::uint32_t> mounted;  // hits by those sensors, for ICP
  for (std::uint64_t k = 0; k < total; ++k) {
    const double t = t0 + static_cast<double>(k) / rate;
    if (!app.next_frame_time()) break;  // a recording shorter than until_s: its frames only
    for (AppDevice& d : app.devices()) d.source->publish_due(*d.device, t);
    if (!icp.empty()) {
      const double need = std::max(1.0, options.min_fraction * static_cast<double>(k));
      std::size_t voxels = 0;
      for (const auto& [key, cycles] : mounted) voxels += static_cast<double>(cycles) >= need ? 1 : 0;
      if (icp.wants_world(voxels)) icp.set_world(world_so_far(mounted, need, pipeline.grid()));
      icp.register_frames();
    }
    monitor->before_cycle(t);  // the robot's body; no decision, no command: the arm runs on
    pipeline.execute();
    const BlockStore& store = pipeline.store();
    const auto slots = store.active_slots();
    for (std::size_t id = 0; id < slots.size(); ++id) {
      bool marked = false;
      for (const std::size_t c : roi) marked = marked || store.frame_values<std::uint8_t>(c)[id] != 0;
      if (!marked) continue;
      const std::uint64_t key = key_of(store.voxel_of_slot(slots[id]), n);
      ++hits[key];
      if (icp.empty()) continue;
      bool by_mount = false;
      for (const std::size_t c : mounted_roi)
        by_mount = by_mount || store.frame_values<std::uint8_t>(c)[id] != 0;
      if (by_mount) ++mounted[key];
    }
    ++result.cycles;
    if (options.on_progress) options.on_progress(k + 1, total);
  }
  const double need = options.min_fraction * static_cast<double>(result.cycles);
  const double steady = options.steady_fraction * static_cast<double>(result.cycles);
  std::unordered_map<std::uint64_t, std::uint32_t> kept;
  for (const auto& [key, count] : hits) {
    if (static_cast<double>(count) >= need) kept.emplace(key, count);
  }
  result.candidates = kept.size();
  std::vector<VoxelIndex>& out = result.world.voxels;
  const int r = options.neighbour_radius;
  const auto hits_of = [&](const VoxelIndex& w) -> std::uint32_t {
    if (w.x < 0 || w.y < 0 || w.z < 0 || w.x >= n || w.y >= n || w.z >= n) return 0;
    const auto it = hits.find(key_of(w, n));
    return it == hits.end() ? 0 : it->second;
  };
  for (const auto& [key, count] : kept) {
    const VoxelIndex v = voxel_of(key, n);
    // Steady: seen often, counting its 26 neighbours' sightings with its own (a surface that
    // lies on a voxel boundary splits its points between two voxels, by the noise).
    std::uint64_t around = count;
    for (int dz = -1; dz <= 1; ++dz) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          if (dx != 0 || dy != 0 || dz != 0) around += hits_of({v.x + dx, v.y + dy, v.z + dz});
        }
      }
    }
    if (static_cast<double>(around) >= steady) {
      out.push_back(v);
      continue;
    }
    int neighbours = 0;
    for (int dz = -r; dz <= r; ++dz) {
      for (int dy = -r; dy <= r; ++dy) {
        for (int dx = -r; dx <= r; ++dx) {
          if (dx == 0 && dy == 0 && dz == 0) continue;
          const VoxelIndex w{v.x + dx, v.y + dy, v.z + dz};
          if (w.x < 0 || w.y < 0 || w.z < 0 || w.x >= n || w.y >= n || w.z >= n) continue;
          neighbours += kept.contains(key_of(w, n)) ? 1 : 0;
        }
      }
    }
    if (neighbours >= options.min_neighbours) {
      out.push_back(v);
    } else {
      ++result.outliers;
    }
  }
  const Grid& g = pipeline.grid();
  result.world.voxels_per_axis = n;
  result.world.resolution_m = g.resolution_m();
  result.world.min_corner_m = g.min_corner_m();
  result.world.frames = result.cycles;
  result.registrations = icp.results();
  for (const ScanRegistration& reg : result.registrations)
    if (reg.T_world_sensor) result.world.poses.push_back({reg.device, *reg.T_world_sensor});
  return result;
}

}  // namespace sc::app
