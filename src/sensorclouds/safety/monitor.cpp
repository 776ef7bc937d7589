#include "sensorclouds/safety/monitor.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <stdexcept>
#include <utility>

namespace sc::safety {
namespace {

// Body samples: a link moves at most ~1 m/s, so 6 ms apart leaves 6 mm between them.
constexpr double kBodyStepS = 0.006;
// Along the joint velocities for the robot's speed.
constexpr double kSpeedStepS = 1e-3;

std::vector<WatchedSensor> watched(const std::vector<MonitorSensor>& sensors) {
  std::vector<WatchedSensor> out;
  for (const MonitorSensor& s : sensors) out.push_back({s.device, s.period_s});
  return out;
}

std::vector<std::string> names(const std::vector<MonitorSensor>& sensors) {
  std::vector<std::string> out;
  for (const MonitorSensor& s : sensors) out.push_back(s.device);
  return out;
}

}  // namespace

Monitor::Monitor(std::vector<RegionSpec> regions, std::vector<MonitorSensor> sensors,
                 const MonitorRobot& robot, std::shared_ptr<const StaticWorld> world,
                 const MonitorParams& params)
    : regions_(std::move(regions)),
      sensors_(std::move(sensors)),
      robot_(robot),
      world_(std::move(world)),
      params_(params),
      decision_(regions_, names(sensors_), params.decision),
      watchdog_(watched(sensors_), robot.model != nullptr && robot.connection != nullptr
                                       ? robot.connection->period_s()
                                       : 0.0,
                robot.model != nullptr ? robot.model->joint_count() : 0) {
  if (sensors_.empty()) throw std::invalid_argument("the monitor needs at least one sensor");
  if (!(params_.slow_fraction > 0.0 && params_.slow_fraction < 1.0))
    throw std::invalid_argument("slow fraction must lie in (0, 1)");
  for (const RegionSpec& r : regions_) validate(r);
  region_link_.resize(regions_.size());
  for (std::size_t r = 0; r < regions_.size(); ++r) {
    if (regions_[r].link.empty()) continue;
    if (robot_.model == nullptr) {
      throw std::invalid_argument(
          fmt::format("region '{}': on link '{}', but there is no robot", regions_[r].name,
                      regions_[r].link));
    }
    region_link_[r] = robot_.model->link_index(regions_[r].link);
    if (!region_link_[r]) {
      std::string known;
      for (const std::string& l : robot_.model->link_names()) known += (known.empty() ? "" : ", ") + l;
      throw std::invalid_argument(fmt::format("region '{}': the robot has no link '{}' (its links: {})",
                                              regions_[r].name, regions_[r].link, known));
    }
  }
  for (const MonitorSensor& s : sensors_) body_window_s_ = std::max(body_window_s_, s.period_s);
  if (robot_.model != nullptr) {
    link_poses_.resize(robot_.model->link_count());
    scratch_poses_.resize(robot_.model->link_count());
  }
  placed_.resize(regions_.size());
  if (sensors_.size() + 1 > ClusterCounter::kMaxChannels)
    throw std::invalid_argument(fmt::format("the monitor evaluates at most {} sensors",
                                            ClusterCounter::kMaxChannels - 1));
  for (std::size_t r = 0; r < regions_.size(); ++r)
    counter_.emplace_back(std::size_t{16384}, sensors_.size() + 1);
  weights_.assign(sensors_.size() + 1, 0);
  windows_.assign(sensors_.size() + 1, 0);
  sensor_cluster_.assign(sensors_.size() * regions_.size(), 0);
  fused_cluster_.assign(regions_.size(), 0);
  unseen_cells_.assign(regions_.size(), 0);
  sensor_threshold_.assign(sensors_.size() * regions_.size(), 0);
  frame_ok_.assign(sensors_.size(), false);
  roi_of_.assign(sensors_.size(), nullptr);
  points_of_.assign(sensors_.size(), nullptr);
  view_mask_.resize(sensors_.size());
  masked_.assign(sensors_.size(), false);
  masked_fraction_.assign(sensors_.size(), 0.0);
  if (world_ != nullptr) {
    const std::vector<VoxelIndex> voxels = world_->voxels();
    for (std::size_t s = 0; s < sensors_.size(); ++s) {
      if (sensors_[s].depth_intrinsics)
        view_mask_[s].emplace(*sensors_[s].depth_intrinsics, sensors_[s].T_world_sensor,
                              world_->grid(), voxels);
    }
  }
  std::size_t longest = 0;
  for (const MonitorSensor& s : sensors_) longest = std::max(longest, s.device.size());
  mask_detail_.reserve(160 + longest);
  event_.reserve(1024 + 128 * (regions_.size() + sensors_.size()));
}

Deviation Monitor::deviation(std::size_t s) const {
  Deviation d;
  d.points = sensors_.at(s).points_field;
  d.roi = sensors_.at(s).roi_field;
  d.world = world_.get();
  d.robot = robot_.model != nullptr ? &body_ : nullptr;
  return d;
}

void Monitor::attach(const Pipeline& pipeline) {
  const auto column = [&](const MonitorSensor& s, const std::string& name, FieldType type) {
    const FieldInfo* f = pipeline.field(name);
    if (f == nullptr) {
      throw std::invalid_argument(fmt::format(
          "safety sensor '{}': the model has no field '{}' (count the sensor's own points there)",
          s.device, name));
    }
    if (f->type != type || f->lifetime != Lifetime::frame) {
      throw std::invalid_argument(fmt::format("safety sensor '{}': field '{}' is {} {}, expected "
                                              "a per-cycle {}",
                                              s.device, name, name_of(f->type),
                                              f->lifetime == Lifetime::frame ? "per cycle"
                                                                             : "persistent",
                                              name_of(type)));
    }
    return f->column;
  };
  points_column_.clear();
  roi_column_.clear();
  for (const MonitorSensor& s : sensors_) {
    points_column_.push_back(column(s, s.points_field, FieldType::u32));
    roi_column_.push_back(column(s, s.roi_field, FieldType::u8));
  }
  pipeline_ = &pipeline;
}

void Monitor::place_robot(double t_s) {
  if (robot_.model == nullptr) return;
  std::optional<robot::JointState> js;
  if (robot_.connection != nullptr) js = robot_.connection->joint_state(t_s);
  watchdog_.joint_state(js);
  if (js && js->count == robot_.model->joint_count()) history_.push(*js);
  if (history_.size() == 0) {
    body_.clear(static_cast<float>(robot_.margin_m));
    robot_speed_mps_ = robot_.max_speed_mps;  // unknown: the fastest
    return;
  }
  const robot::JointState& now = history_.newest();
  robot_.model->link_poses(now.q(), link_poses_);
  // The speed along the joint velocities: every link origin and the tool tip.
  robot::JointState ahead = now;
  for (std::size_t j = 0; j < ahead.count; ++j) ahead.q_rad[j] += kSpeedStepS * ahead.qd_radps[j];
  robot_.model->link_poses(ahead.q(), scratch_poses_);
  double fastest = 0.0;
  const Eigen::Vector3d tool(0.0, 0.0, robot_.tool_length_m);
  for (std::size_t i = 0; i < link_poses_.size(); ++i) {
    fastest = std::max(fastest, (scratch_poses_[i].translation() - link_poses_[i].translation()).norm());
  }
  fastest = std::max(fastest, (scratch_poses_.back() * tool - link_poses_.back() * tool).norm());
  robot_speed_mps_ = fastest / kSpeedStepS;
  fill_body(t_s);
}

void Monitor::fill_body(double t_s) {
  // The capsules at the times the cycle's frames can have: from t - (longest period) to t.
  const std::size_t per_sample = link_poses_.size();  // segments between origins, and the tool
  const std::size_t max_samples = std::max<std::size_t>(1, RobotBody::kMaxCapsules / per_sample);
  const std::size_t samples = std::clamp<std::size_t>(
      static_cast<std::size_t>(std::ceil(body_window_s_ / kBodyStepS)) + 1, 1, max_samples);
  body_.clear(static_cast<float>(robot_.margin_m));
  const double max_ahead = 2.0 * (robot_.connection != nullptr ? robot_.connection->period_s() : 0.0);
  const Eigen::Vector3d tool(0.0, 0.0, robot_.tool_length_m);
  const auto r = static_cast<float>(robot_.link_radius_m);
  for (std::size_t k = 0; k < samples; ++k) {
    const double tau =
        samples == 1 ? t_s : t_s - body_window_s_ * static_cast<double>(k) / static_cast<double>(samples - 1);
    std::optional<robot::JointState> js = history_.at(tau, max_ahead);
    const robot::JointState& q = js ? *js : (tau < history_.oldest().stamp_s ? history_.oldest()
                                                                            : history_.newest());
    robot_.model->link_poses(q.q(), scratch_poses_);
    for (std::size_t i = 0; i < per_sample; ++i) {
      const Eigen::Vector3d a = robot_.T_world_base * scratch_poses_[i].translation();
      const Eigen::Vector3d b =
          i + 1 < per_sample ? Eigen::Vector3d(robot_.T_world_base * scratch_poses_[i + 1].translation())
                             : Eigen::Vector3d(robot_.T_world_base * (scratch_poses_[i] * tool));
      body_.add(a.cast<float>(), b.cast<float>(), r);
    }
  }
}

void Monitor::before_cycle(double t_s) {
  place_robot(t_s);
  for (std::size_t r = 0; r < regions_.size(); ++r) {
    const RegionSpec& spec = regions_[r];
    Eigen::Isometry3d T = spec.T_parent_region;
    if (region_link_[r]) {
      const Eigen::Isometry3d T_base_link =
          history_.size() > 0 ? link_poses_[*region_link_[r]] : Eigen::Isometry3d::Identity();
      T = robot_.T_world_base * T_base_link * spec.T_parent_region;
    }
    const double grow =
        spec.ssm ? protective_separation_m(*spec.ssm, robot_speed_mps_, robot_.max_speed_mps) : 0.0;
    placed_[r] = PlacedRegion(spec.shape, T, grow + params_.detection_margin_m);
  }
  thresholds();
}

void Monitor::thresholds() {
  const std::size_t R = regions_.size();
  for (std::size_t r = 0; r < R; ++r) {
    const RegionSpec& spec = regions_[r];
    const Box b = placed_[r].bounds();
    for (std::size_t s = 0; s < sensors_.size(); ++s) {
      std::uint32_t need = spec.density.min_points;
      const MonitorSensor& sensor = sensors_[s];
      if (spec.detect_m && (sensor.camera || sensor.laser_increment_rad)) {
        // The far side: the region's farthest corner from the sensor (fewest points there).
        double far = 0.0;
        for (int c = 0; c < 8; ++c) {
          const Eigen::Vector3d corner((c & 1) ? b.max_m.x() : b.min_m.x(),
                                       (c & 2) ? b.max_m.y() : b.min_m.y(),
                                       (c & 4) ? b.max_m.z() : b.min_m.z());
          far = std::max(far, (corner - sensor.position_m).norm());
        }
        const double expected =
            sensor.camera ? camera_points_on_object(*sensor.camera, *spec.detect_m,
                                                    spec.density.cluster_m, far)
                          : laser_points_on_object(*sensor.laser_increment_rad, *spec.detect_m,
                                                   spec.density.cluster_m, far);
        need = min_points_for(expected, 0.5, sensor.camera ? kCameraMinPoints : kLaserMinPoints);
      }
      sensor_threshold_[s * R + r] = need;
    }
  }
}

void Monitor::evaluate(const Pipeline& pipeline) {
  const std::size_t R = regions_.size();
  for (std::size_t r = 0; r < R; ++r) {
    counter_[r].clear(regions_[r].density.cluster_m);
  }
  const BlockStore& store = pipeline.store();
  const Grid& grid = pipeline.grid();
  const std::span<const std::uint32_t> slots = store.active_slots();
  const std::size_t S = sensors_.size();
  for (std::size_t s = 0; s < S; ++s) {
    roi_of_[s] = frame_ok_[s] ? store.frame_values<std::uint8_t>(roi_column_[s]) : nullptr;
    points_of_[s] = store.frame_values<std::uint32_t>(points_column_[s]);
  }
  // Most of the model deviates nowhere: chunks of 64 voxels whose ROI bytes are all zero (an
  // OR the compiler vectorizes) are passed over whole.
  constexpr std::size_t kChunk = 64;
  for (std::size_t base = 0; base < slots.size(); base += kChunk) {
    const std::size_t end = std::min(slots.size(), base + kChunk);
    std::uint8_t any_in_chunk = 0;
    for (std::size_t s = 0; s < S; ++s) {
      if (roi_of_[s] == nullptr) continue;
      for (std::size_t id = base; id < end; ++id) any_in_chunk |= roi_of_[s][id];
    }
    if (any_in_chunk == 0) continue;
    for (std::size_t id = base; id < end; ++id) {
      bool any = false;
      for (std::size_t s = 0; s < S && !any; ++s) any = roi_of_[s] != nullptr && roi_of_[s][id] != 0;
      if (!any) continue;
      const Eigen::Vector3d p = grid.center_of(store.voxel_of_slot(slots[id]));
      for (std::size_t r = 0; r < R; ++r) {
        if (!placed_[r].contains(p)) continue;
        std::uint32_t sum = 0;
        for (std::size_t s = 0; s < S; ++s) {
          const bool in = roi_of_[s] != nullptr && roi_of_[s][id] != 0;
          weights_[s] = in ? points_of_[s][id] : 0;
          sum += weights_[s];
        }
        weights_[S] = sum;
        counter_[r].add(p, weights_);
      }
    }
  }
  for (std::size_t r = 0; r < R; ++r) {
    const std::uint32_t need = regions_[r].density.min_points;
    counter_[r].max_windows(windows_);
    fused_cluster_[r] = windows_[sensors_.size()];
    decision_.fused_evaluation(r, fused_cluster_[r] >= need || unseen_cells_[r] > 0);
    for (std::size_t s = 0; s < sensors_.size(); ++s) {
      if (!frame_ok_[s]) continue;
      sensor_cluster_[s * R + r] = windows_[s];
      decision_.sensor_evaluation(s, r, sensor_cluster_[s * R + r] >= sensor_threshold_[s * R + r]);
    }
  }
}

const Verdict& Monitor::after_cycle(double t_s, std::span<const SensorFrame> frames,
                                    double cycle_s) {
  if (frames.size() != sensors_.size())
    throw std::invalid_argument("Monitor::after_cycle: one frame entry per sensor");
  if (pipeline_ == nullptr) throw std::logic_error("Monitor::after_cycle before attach()");
  decision_.begin_cycle(t_s);
  for (std::size_t s = 0; s < sensors_.size(); ++s) {
    frame_ok_[s] = frames[s].took && watchdog_.frame(s, frames[s].stamp_s, frames[s].sequence);
  }
  check_masks(frames);
  check_unseen(frames);
  evaluate(*pipeline_);
  watchdog_.check(t_s, decision_);
  if (world_ == nullptr) {
    decision_.fault(Fault::no_world, "no static world loaded (build one with `sensorclouds scan`)");
  }
  if (params_.deadline_s > 0.0 && cycle_s > params_.deadline_s) {
    decision_.fault(Fault::deadline_missed, "the cycle ran past its deadline");
  }
  std::uint64_t overflow = 0;
  for (const InserterStats& s : pipeline_->inserter_stats()) overflow += s.cycle.overflow;
  if (overflow > 0) decision_.fault(Fault::pool_overflow, "the model's block pool is full");
  verdict_ = decision_.end_cycle();
  if (verdict_.changed || !last_command_) command(t_s);
  return verdict_;
}

void Monitor::check_masks(std::span<const SensorFrame> frames) {
  for (std::size_t s = 0; s < sensors_.size(); ++s) {
    if (!view_mask_[s]) continue;
    if (frame_ok_[s]) {
      // A new frame decides; without one the last frame's finding stands.
      masked_fraction_[s] =
          view_mask_[s]->masked_fraction(frames[s].depth_m, frames[s].width, frames[s].height);
      masked_[s] = masked_fraction_[s] > view_mask_[s]->params().masked_fraction;
    }
    if (!masked_[s]) continue;
    mask_detail_.clear();
    fmt::format_to(std::back_inserter(mask_detail_),
                   "sensor '{}': {:.0f} % of its view is blind or nearer than half the static "
                   "world's depth (limit {:.0f} %)",
                   sensors_[s].device, 100.0 * masked_fraction_[s],
                   100.0 * view_mask_[s]->params().masked_fraction);
    decision_.fault(Fault::sensor_masked, mask_detail_);
    frame_ok_[s] = false;  // what a masked sensor shows is not evaluated
  }
}

void Monitor::check_unseen(std::span<const SensorFrame> frames) {
  if (!params_.unseen_is_occupied || world_ == nullptr) return;
  bool fresh = false;  // without a new camera frame the last frame's finding stands
  for (std::size_t s = 0; s < sensors_.size(); ++s) fresh |= view_mask_[s] && frame_ok_[s];
  if (!fresh) return;
  const Grid& grid = world_->grid();
  for (std::size_t r = 0; r < regions_.size(); ++r) {
    unseen_cells_[r] = 0;
    if (regions_[r].kind != RegionKind::protective) continue;
    const double step = std::max(regions_[r].density.cluster_m, grid.resolution_m());
    const Box b = placed_[r].bounds();
    const Eigen::Vector3d extent = b.max_m - b.min_m;
    const auto cells = [&](int axis) {
      return std::max(1, static_cast<int>(std::ceil(extent[axis] / step)));
    };
    const int nx = cells(0), ny = cells(1), nz = cells(2);
    for (int k = 0; k < nz; ++k) {
      for (int j = 0; j < ny; ++j) {
        for (int i = 0; i < nx; ++i) {
          const Eigen::Vector3d c = b.min_m + step * Eigen::Vector3d(i + 0.5, j + 0.5, k + 0.5);
          if (!placed_[r].contains(c) || body_.contains(c.cast<float>())) continue;
          VoxelIndex v;
          if (grid.voxel_of(c.cast<float>(), v) && world_->occupied(v)) continue;
          // Seen by a camera; or hidden from one, which the world left it in view of, by
          // something nearer that is neither the robot nor the world. A camera with no depth
          // there says nothing.
          bool seen = false, hidden = false;
          for (std::size_t s = 0; s < sensors_.size() && !seen; ++s) {
            if (!view_mask_[s] || !frame_ok_[s]) continue;  // no good frame: sees nothing
            const ViewMask::PointView pv = view_mask_[s]->view_of(
                c, frames[s].depth_m, frames[s].width, frames[s].height, 0.5 * step);
            seen = pv.seen_now;
            if (!pv.seen_in_world || !pv.hidden_by_valid) continue;
            const Eigen::Vector3f by = pv.hidden_by_world_m.cast<float>();
            VoxelIndex w;
            hidden |= !body_.contains(by) && !(grid.voxel_of(by, w) && world_->near(w));
          }
          unseen_cells_[r] += !seen && hidden;
        }
      }
    }
  }
}

void Monitor::command(double t_s) {
  if (robot_.connection == nullptr) return;
  robot::RobotCommand c;
  c.stamp_s = t_s;
  switch (verdict_.state) {
    case SafetyState::stop:
      c.kind = robot::MotionCommand::protective_stop;
      c.speed_fraction = 0.0;
      break;
    case SafetyState::slow:
      // Leaving a stop for SLOW: resume first (a protective stop latches until resume).
      if (last_command_ && last_command_->kind == robot::MotionCommand::protective_stop) {
        robot::RobotCommand resume{robot::MotionCommand::resume, 1.0, t_s};
        robot_.connection->send(resume);
      }
      c.kind = robot::MotionCommand::slow;
      c.speed_fraction = params_.slow_fraction;
      break;
    case SafetyState::run:
      c.kind = last_command_ && last_command_->kind == robot::MotionCommand::protective_stop
                   ? robot::MotionCommand::resume
                   : robot::MotionCommand::run;
      c.speed_fraction = 1.0;
      break;
  }
  robot_.connection->send(c);
  last_command_ = c;
}

std::string_view Monitor::event_json(double t_s) {
  event_.clear();
  auto out = std::back_inserter(event_);
  fmt::format_to(out, "{{\"t\":{:.3f},\"state\":\"{}\",\"reason\":\"", t_s,
                 name_of(verdict_.state));
  for (const char c : verdict_.reason) {
    if (c == '"' || c == '\\') event_.push_back('\\');
    event_.push_back(c);
  }
  fmt::format_to(out, "\",\"robot_speed_mps\":{:.3f},\"regions\":[", robot_speed_mps_);
  bool first = true;
  for (std::size_t r = 0; r < regions_.size(); ++r) {
    if (!decision_.region_violated(r)) continue;
    fmt::format_to(out, "{}{{\"name\":\"{}\",\"kind\":\"{}\",\"fused_points\":{},\"unseen_cells\":{},\"sensors\":{}}}",
                   first ? "" : ",", regions_[r].name, name_of(regions_[r].kind),
                   fused_cluster_[r], unseen_cells_[r], decision_.sensors_latched(r));
    first = false;
  }
  event_.append("],\"sensors\":{");
  for (std::size_t s = 0; s < sensors_.size(); ++s) {
    fmt::format_to(out, "{}\"{}\":\"{}\"", s == 0 ? "" : ",", sensors_[s].device,
                   masked_[s] ? "masked" : watchdog_.sensor_healthy(s) ? "ok" : "fault");
  }
  event_.append("}}");
  return event_;
}

}  // namespace sc::safety
