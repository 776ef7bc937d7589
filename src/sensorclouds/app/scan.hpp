// Scanning the static world: the application's sensors over many frames, stepped, with the
// robot left out, into a world file for the safety monitor.
//
// Each cycle the monitor's Deviation processors (with no world yet) mark the voxels that hold
// the sensor's points and are not the robot (its capsules at the frame's times, plus the
// margin). A voxel is static when it was marked in at least `min_fraction` of the cycles. Of
// those seen in fewer than `steady_fraction` of the cycles (counting the sightings of its 26
// neighbours with its own: a surface on a voxel boundary splits its points between two), one
// with fewer than `min_neighbours` static voxels within `neighbour_radius` voxels (a cube) is an
// outlier and removed: noise that recurs by chance stays alone, surfaces do not, and a laser's
// surface (one beam every few voxels at range, a single beam past an edge) is steady. The voxel grid itself is the voxel filter on the way in.
//
// A device marked `pose: icp` is registered instead (scan_icp.hpp): before each cycle its new
// frame is aligned with the world built so far by the mount-posed sensors (the centre of every
// voxel they marked in at least min_fraction of the cycles before, and at least once),
// and merged only if it registers. Where every sensor is registered by ICP, the world is all
// the frames merged so far.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/scan_icp.hpp"
#include "sensorclouds/io/world_file.hpp"

namespace sc::app {

struct ScanOptions {
  double until_s = 9.0;         // data time scanned from its start (the cell's arm: one programme)
  double min_fraction = 0.2;    // of the cycles
  double steady_fraction = 0.5;  // seen this often: kept whatever its neighbours
  int min_neighbours = 2;
  int neighbour_radius = 2;      // voxels: a 5 x 5 x 5 cube
  /// After each cycle: cycles done, cycles in all.
  std::function<void(std::uint64_t, std::uint64_t)> on_progress;
};

struct ScanResult {
  io::WorldFile world;
  std::uint64_t cycles = 0;
  std::uint64_t candidates = 0;  // voxels marked often enough, before outlier removal
  std::uint64_t outliers = 0;
  std::vector<ScanRegistration> registrations;  // one per `pose: icp` device, in file order
};

/// Needs an application with a safety: section (its sensors and robot); throws
/// std::invalid_argument otherwise.
ScanResult scan(Application& app, const ScanOptions& options);

}  // namespace sc::app
