// The validation kit: randomized approaches and injected faults in the simulated cell, each run
// stepped through the application's whole monitor and judged against the cell's ground truth.
//
// Approaches (the person's walk, speed 0.5 to 2.0 m/s, height 1.55 to 1.95 m, set by the
// scenario's seed): a straight walk in; one that starts where a safety sensor cannot see the
// person; one along the RGB-D camera's viewing direction; one that stands still inside the
// protective region for 3 s; a 70 mm leg that only the laser sees (the camera's view of the
// person blocked; judged on the legs the scanner sees at its height); one that passes the protective region without entering it. Faults (the
// person away): a sensor's frames dropped, frozen, repeated, reordered or delayed, a masked
// camera, NaN joint states.
//
// Ground truth (CellTruth) is the cell's own: the person's capsules, the arm's true joint
// states, and the protective regions as the file states them, placed on the true links and
// grown by S_p at the true speed of the arm's fastest point (link origins and tool tip).
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sensorclouds/app/application.hpp"

namespace sc::app {

enum class ScenarioKind : std::uint8_t {
  walk_in,
  occluded_start,
  camera_axis,
  stand_inside,
  leg_laser_only,
  pass_by,
  fault,
};
inline constexpr std::size_t kApproachKinds = 6;  // every kind before fault
std::string_view name_of(ScenarioKind k);

struct Scenario {
  std::size_t index = 0;
  ScenarioKind kind = ScenarioKind::walk_in;
  std::uint64_t seed = 1;        // the cell's sensor noise
  CellScenario cell;             // the person's walk, the faults
  double duration_s = 0.0;       // data time simulated
  double walk_from_s = 0.0;      // the person starts walking
  std::string sensor;            // a fault's sensor ("" for joints)
  double fault_onset_s = 0.0;    // when the fault's first bad input is due
  double fault_limit_s = 0.0;    // STOP due by onset + this: two of the sensor's periods
  std::string fault;             // the fault's name (drop, ..., nan_joints)
  std::string note;              // what was drawn, for the report
};

/// Whether a fault lasts once it began (STOP must hold), rather than being one bad frame.
bool fault_lasts(std::string_view fault);

/// What the monitor did in one scenario, against ground truth.
struct ScenarioResult {
  std::size_t index = 0;
  ScenarioKind kind = ScenarioKind::walk_in;
  bool ran = false;                    // the monitor left STOP before the person walked
  bool entered = false;                // the body entered a protective region
  double entered_s = 0.0;              // the exact moment (bisected between cycles)
  std::optional<double> response_s;    // entry to the cycle that decided STOP, plus its compute
  // The detection itself: from the exact moment the body entered the zone the monitor watches
  // (the region grown by its detection margin) to STOP.
  std::optional<double> detection_s;
  double longest_unstopped_s = 0.0;    // longest time inside while below STOP
  bool missed = false;                 // ... longer than the allowed time
  int false_stops = 0;  // STOP cycles with the body farther than margin + cluster from them all
  std::string false_stop_reason;       // the first one's
  // Faults.
  std::optional<double> fault_latency_s;  // onset to STOP
  bool fault_in_time = false;             // within two of the sensor's periods
  bool fault_held = false;                // STOP held while the fault lasted (where it lasts)
  std::string stop_reason;                // the monitor's reason at the first STOP after onset
  double wall_s = 0.0;
};

struct ValidateOptions {
  std::size_t approaches = 100;
  std::size_t faults = 10;
  std::uint64_t seed = 1;
  unsigned jobs = 0;  // parallel scenarios; 0: one per core
  std::filesystem::path world;  // the scanned static world (required)
  /// Run only this scenario of those the seed and counts draw (to look again at one).
  std::optional<std::size_t> only;
  const std::atomic<bool>* stop = nullptr;
  /// From the calling thread about every 0.2 s: scenarios done, in all.
  std::function<void(std::size_t, std::size_t)> on_progress;
};

struct ValidateRun {
  std::vector<Scenario> scenarios;
  std::vector<ScenarioResult> results;  // parallel; fewer when stopped early
  double allowed_s = 0.0;               // a miss: inside below STOP longer than this
  double slowest_period_s = 0.0;
  double wall_s = 0.0;
};

/// Loads the application for one scenario (the kit sets world, seed, threads and scenario).
using AppLoader = std::function<std::unique_ptr<Application>(const LoadOptions&)>;

/// The scenarios for this application (its safety sensors and regions), from the seed alone.
std::vector<Scenario> make_scenarios(const Application& app, const ValidateOptions& options);

/// Runs one scenario (stepped) and judges it.
ScenarioResult run_scenario(const AppLoader& load, const Scenario& scenario,
                            const std::filesystem::path& world);

/// Every scenario, on `jobs` threads; results in scenario order whatever the thread count.
/// Throws std::invalid_argument for an application that is not the simulated cell with a
/// safety: section.
ValidateRun validate(const AppLoader& load, const ValidateOptions& options);

/// The cell's ground truth for the monitor's protective regions.
class CellTruth {
 public:
  CellTruth(const sim::RobotCell& cell, const std::vector<safety::RegionSpec>& regions);
  /// The arm's fastest point (link origins and tool tip) at t, m/s, from the true joint state.
  double robot_speed_mps(double t_s) const;
  /// Whether the person's body reaches into a protective region grown by `extra_m` at t. With
  /// `laser_at`, only what a floor-level scanner there can see counts: the legs' cross-sections
  /// at its height, each unless the other leg hides it.
  bool body_inside(double t_s, double extra_m = 0.0,
                   const std::optional<Eigen::Vector3d>& laser_at = std::nullopt) const;

 private:
  const sim::RobotCell& cell_;
  std::vector<const safety::RegionSpec*> protective_;
  std::vector<std::optional<std::size_t>> link_;
};

}  // namespace sc::app
