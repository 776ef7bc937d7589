// The safety monitor's part of an application file: the robot it watches and the `safety:`
// section (the static world, the sensors it evaluates, the regions, the decision's parameters).
//
//   robot:                      # the simulated cell's arm and controller
//     connection: sim           # or none: no robot (a recording of a cell without one, or
//                               # whose robot is not connected); regions stay in the world
//     urdf: ur5.urdf            # optional: the chain the monitor uses (default: the cell's UR5)
//     link_radius: 0.09         # capsules between consecutive link origins
//     tool_length: 0.12
//     margin: 0.05              # added when leaving the robot out of the ROI
//   safety:
//     world: cell.scw           # or --world; without one the monitor stays in STOP
//     tolerance: 0.05           # farther than this from the world is a deviation
//     hold: 0.5                 # clear this long before SLOW or RUN again
//     slow_fraction: 0.3
//     deadline: 0.1             # a cycle longer than this is a fault (0: none)
//     detection_margin: 0.2     # regions are watched this much larger than they are
//     unseen_is_occupied: false # true: protective cells no camera sees now, though the world
//                               # left them in view, count as occupied (not the robot's shadow)
//     sensors: [{device: rgbd, points: points_rgbd}, {device: laser, points: points_laser}]
//     regions:
//       - name: near_arm
//         kind: protective      # or warning
//         cylinder: {centre: [0, 0], radius: 0.6, z: [0, 2.2]}   # or box: {min, max},
//                                                                # capsule: {a, b, radius}
//         link: flange          # optional: moves with that robot link
//         position: [0, 0, 0]   # the region's frame in the world (or the link)
//         ssm: {human_speed: 1.6, reaction: 0.1, stop_time: 0.3}  # optional growth by S_p
//         density: {points: 70, cluster: 0.1}
//         k: 2
//         n: 3
#pragma once

#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "sensorclouds/app/yaml_reader.hpp"
#include "sensorclouds/safety/monitor.hpp"
#include "sensorclouds/safety/region.hpp"

namespace sc::app {

struct RobotConfig {
  std::string connection = "sim";
  std::filesystem::path urdf;  // empty: the simulated cell's arm
  std::optional<YamlValue> urdf_value;
  double link_radius_m = 0.09;
  double tool_length_m = 0.12;
  double margin_m = 0.05;
  double max_speed_mps = 3.0;
};

struct SafetySensorConfig {
  std::string device;
  std::string points_field;
  std::optional<double> period_s;  // default: the source's rate
  YamlValue where;
};

struct SafetyConfig {
  std::filesystem::path world;  // empty: none given
  double tolerance_m = 0.05;
  safety::MonitorParams params;
  std::vector<SafetySensorConfig> sensors;
  std::vector<safety::RegionSpec> regions;
  /// Per region, where the file states it and whether it states a density: a region that asks
  /// for a detection capability (detect:) needs one for a sensor that capability cannot be
  /// counted for (no intrinsics, no laser geometry: a point cloud device).
  std::vector<YamlValue> region_values;
  std::vector<bool> density_given;
};

/// Each throws ConfigError at the offending key. Paths are resolved by `input_path`.
RobotConfig parse_robot(const YamlValue& value,
                        const std::function<std::filesystem::path(const std::string&)>& input_path);
SafetyConfig parse_safety(const YamlValue& value,
                          const std::function<std::filesystem::path(const std::string&)>& input_path);
safety::RegionSpec parse_region(const YamlValue& value);

}  // namespace sc::app
