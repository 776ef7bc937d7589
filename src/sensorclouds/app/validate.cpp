#include "sensorclouds/app/validate.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>
#include <mutex>
#include <numbers>
#include <random>
#include <stdexcept>
#include <thread>

#include "sensorclouds/app/runner.hpp"
#include "sensorclouds/safety/region.hpp"
#include "sensorclouds/safety/ssm.hpp"
#include "sensorclouds/sim/aabb.hpp"
#include "sensorclouds/sim/shapes.hpp"

namespace sc::app {

std::string_view name_of(ScenarioKind k) {
  switch (k) {
    case ScenarioKind::walk_in:
      return "walk in";
    case ScenarioKind::occluded_start:
      return "occluded start";
    case ScenarioKind::camera_axis:
      return "along camera axis";
    case ScenarioKind::stand_inside:
      return "stand inside";
    case ScenarioKind::leg_laser_only:
      return "70 mm leg, laser only";
    case ScenarioKind::pass_by:
      return "pass by";
    case ScenarioKind::fault:
      return "fault";
  }
  return "?";
}

bool fault_lasts(std::string_view fault) {
  return fault == "drop" || fault == "freeze" || fault == "delay" || fault == "mask" ||
         fault == "nan_joints";
}

// --- ground truth ------------------------------------------------------------------------------

CellTruth::CellTruth(const sim::RobotCell& cell, const std::vector<safety::RegionSpec>& regions)
    : cell_(cell) {
  for (const safety::RegionSpec& r : regions) {
    if (r.kind != safety::RegionKind::protective) continue;
    protective_.push_back(&r);
    link_.push_back(r.link.empty() ? std::nullopt : cell.arm().model().link_index(r.link));
    if (!r.link.empty() && !link_.back())
      throw std::invalid_argument("region '" + r.name + "': the cell's arm has no link '" + r.link + "'");
  }
}

double CellTruth::robot_speed_mps(double t_s) const {
  const robot::JointState s = cell_.controller().state_at(t_s);
  sim::JointAngles lo{}, hi{};
  constexpr double h = 1e-5;  // seconds along the joint velocities
  for (std::size_t j = 0; j < lo.size(); ++j) {
    lo[j] = s.q_rad[j] - h * s.qd_radps[j];
    hi[j] = s.q_rad[j] + h * s.qd_radps[j];
  }
  const robot::RobotModel& model = cell_.arm().model();
  const std::vector<Eigen::Isometry3d> a = model.link_poses(lo), b = model.link_poses(hi);
  double fastest = (cell_.arm().T_world_tool(hi).translation() -
                    cell_.arm().T_world_tool(lo).translation()).norm();
  for (std::size_t k = 0; k < a.size(); ++k)
    fastest = std::max(fastest, (b[k].translation() - a[k].translation()).norm());
  return fastest / (2.0 * h);
}

namespace {

// The legs' cross-sections at the scanner's height that it sees (not in the other leg's
// shadow), as spheres: what a floor-level laser can detect of a person.
std::vector<sim::Capsule> legs_seen(const std::vector<sim::Capsule>& body, const Eigen::Vector3d& laser) {
  std::vector<sim::Capsule> discs;
  for (const sim::BodyPart part : {sim::BodyPart::right_leg, sim::BodyPart::left_leg}) {
    const sim::Capsule& leg = body[static_cast<std::size_t>(part)];
    const double span = leg.b.z() - leg.a.z();
    if (std::abs(span) < 1e-9) continue;
    const double u = (laser.z() - leg.a.z()) / span;
    if (u < 0.0 || u > 1.0) continue;
    const Eigen::Vector3d p = leg.a + u * (leg.b - leg.a);
    discs.push_back({p, p, leg.radius_m});
  }
  std::vector<sim::Capsule> seen;
  for (std::size_t i = 0; i < discs.size(); ++i) {
    bool hidden = false;
    for (std::size_t j = 0; j < discs.size(); ++j) {
      if (i == j) continue;
      // The other disc is nearer the laser and covers the line of sight to this one's centre.
      const Eigen::Vector3d to = discs[i].a - laser, other = discs[j].a - laser;
      const double along = other.dot(to.normalized());
      if (along <= 0.0 || along >= to.norm()) continue;
      hidden = hidden || (other - along * to.normalized()).norm() < discs[j].radius_m;
    }
    if (!hidden) seen.push_back(discs[i]);
  }
  return seen;
}

}  // namespace

bool CellTruth::body_inside(double t_s, double extra_m,
                            const std::optional<Eigen::Vector3d>& laser_at) const {
  if (protective_.empty()) return false;
  const double speed = robot_speed_mps(t_s);
  const sim::JointAngles q = cell_.joint_angles(t_s);
  std::vector<sim::Capsule> body = cell_.person_capsules(t_s);
  if (laser_at) body = legs_seen(body, *laser_at);
  for (std::size_t r = 0; r < protective_.size(); ++r) {
    const safety::RegionSpec& spec = *protective_[r];
    Eigen::Isometry3d T = spec.T_parent_region;
    if (link_[r]) T = cell_.arm().spec().T_world_base * cell_.arm().model().link_pose(q, *link_[r]) * T;
    const double grow = spec.ssm ? safety::protective_separation_m(*spec.ssm, speed) : 0.0;
    for (const sim::Capsule& c : body) {
      // The capsule reaches into the region iff its axis comes within its radius of it: the
      // region grown by the radius holds an axis point (sampled every 5 mm).
      const safety::PlacedRegion placed(spec.shape, T, grow + extra_m + c.radius_m);
      const double length = (c.b - c.a).norm();
      const int steps = std::max(1, static_cast<int>(std::ceil(length / 0.005)));
      for (int k = 0; k <= steps; ++k) {
        if (placed.contains(c.a + (c.b - c.a) * (static_cast<double>(k) / steps))) return true;
      }
    }
  }
  return false;
}

// --- scenarios ---------------------------------------------------------------------------------

namespace {

using Vec2 = Eigen::Vector2d;

constexpr double kRoom = 2.7;         // walks stay this far inside the walls' centre lines
constexpr double kBodyClear = 0.35;   // a walk keeps the body this far from every prop
constexpr double kStandS = 1.0;       // time at the standing spot before the scenario ends
constexpr double kStandInsideS = 3.0;

// What scenarios are drawn around: the room's props, the sensors, the regions.
class Drawing {
 public:
  Drawing(const sim::RobotCell& cell, const safety::Monitor& monitor)
      : cell_(cell), monitor_(monitor), truth_(cell, monitor.regions()) {
    for (const sim::Shape& s : cell.layout().shapes) {
      const std::optional<sim::Aabb> b = sim::bounds(s);
      if (!b || b->hi.z() < 0.05 || b->lo.z() > 1.9) continue;  // the floor; nothing above heads
      const Eigen::Vector3d size = b->hi - b->lo;
      if (size.x() > 4.0 || size.y() > 4.0) continue;  // walls: kRoom keeps walks off them
      props_.push_back(*b);
    }
    // The arm's fastest point over its programme at full speed, for walks that pass by.
    for (double t = 0.0; t < 9.0; t += 0.01) max_speed_ = std::max(max_speed_, truth_.robot_speed_mps(t));
  }

  const sim::RobotCell& cell() const { return cell_; }

  bool in_room(const Vec2& p) const { return std::abs(p.x()) <= kRoom && std::abs(p.y()) <= kRoom; }

  // The walk a -> b keeps the body clear of every prop and inside the room.
  bool clear(const Vec2& a, const Vec2& b) const {
    if (!in_room(a) || !in_room(b)) return false;
    const double length = (b - a).norm();
    const int steps = std::max(1, static_cast<int>(std::ceil(length / 0.02)));
    for (int k = 0; k <= steps; ++k) {
      const Vec2 p = a + (b - a) * (static_cast<double>(k) / steps);
      for (const sim::Aabb& box : props_) {
        const Vec2 lo = box.lo.head<2>(), hi = box.hi.head<2>();
        const Vec2 out = (lo - p).cwiseMax(p - hi).cwiseMax(Vec2::Zero());
        if (out.norm() < kBodyClear) return false;
      }
    }
    return true;
  }

  // Whether a safety sensor sees the point: in its field of view, nothing static in between.
  bool sees(const safety::MonitorSensor& s, const Eigen::Vector3d& p) const {
    const Eigen::Isometry3d T = sensor_pose(s);
    const Eigen::Vector3d local = T.inverse() * p;
    if (s.camera) {
      if (!(local.z() > 0.1)) return false;
      if (std::abs(std::atan2(local.x(), local.z())) > 0.5 * s.camera->hfov_rad ||
          std::abs(std::atan2(local.y(), local.z())) > 0.5 * s.camera->vfov_rad)
        return false;
    } else if (std::abs(std::atan2(local.y(), local.x())) > 0.75 * std::numbers::pi) {
      return false;  // a 270 degree scanner
    }
    const Eigen::Vector3d offset = p - T.translation();
    sim::Ray ray;
    ray.origin = T.translation();
    ray.direction = offset.normalized();
    ray.t_max = offset.norm() - 0.05;
    return !cell_.static_scene().cast(ray).hit();
  }

  // Where a point of the body at this floor position is for each kind of sensor: the torso for
  // a camera, the legs at a laser's height.
  Eigen::Vector3d target(const safety::MonitorSensor& s, const Vec2& xy) const {
    return {xy.x(), xy.y(), s.camera ? 1.2 : sensor_pose(s).translation().z()};
  }

  // The person walking a -> b stays farther than `clearance` from every protective region
  // grown at the arm's fastest (regions on links are judged by the truth as the walk runs).
  bool passes_outside(const Vec2& a, const Vec2& b, double clearance) const {
    const double length = (b - a).norm();
    const int steps = std::max(1, static_cast<int>(std::ceil(length / 0.05)));
    for (const safety::RegionSpec& spec : monitor_.regions()) {
      if (spec.kind != safety::RegionKind::protective || !spec.link.empty()) continue;
      const double grow = spec.ssm ? safety::protective_separation_m(*spec.ssm, max_speed_) : 0.0;
      const safety::PlacedRegion placed(spec.shape, spec.T_parent_region, grow + kBodyClear + clearance);
      for (int k = 0; k <= steps; ++k) {
        const Vec2 p = a + (b - a) * (static_cast<double>(k) / steps);
        for (const double z : {0.1, 0.5, 1.0, 1.5, 1.9}) {
          if (placed.contains({p.x(), p.y(), z})) return false;
        }
      }
    }
    return true;
  }

  Eigen::Isometry3d sensor_pose(const safety::MonitorSensor& s) const {
    if (s.depth_intrinsics) return s.T_world_sensor;
    if (s.device == "rgbd") return cell_.rgbd_camera().T_world_sensor();
    if (s.device == "laser") return cell_.laser_scanner().T_world_sensor();
    if (s.device == "thermal") return cell_.thermal_camera().T_world_sensor();
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = s.position_m;
    return T;
  }

 private:
  const sim::RobotCell& cell_;
  const safety::Monitor& monitor_;
  CellTruth truth_;
  std::vector<sim::Aabb> props_;
  double max_speed_ = 0.0;
};

double uniform(std::mt19937_64& rng, double lo, double hi) {
  return std::uniform_real_distribution<double>(lo, hi)(rng);
}

Vec2 polar(double r, double angle) { return {r * std::cos(angle), r * std::sin(angle)}; }

// A person of random height walking a -> b at `speed`, from `from_s`, then standing.
sim::WalkingPersonSpec walk(std::mt19937_64& rng, const Vec2& a, const Vec2& b, double speed,
                            double from_s, double stand_s) {
  sim::WalkingPersonSpec p;
  p.height_m = uniform(rng, 1.55, 1.95);
  p.path = {a, b};
  p.face_towards = Vec2::Zero();
  p.speed_mps = speed;
  p.accel_mps2 = 2.0;
  p.enter_at_s = from_s;
  p.stand_s = stand_s;
  p.period_s = 1000.0;
  return p;
}

// A radial walk from outside the approach zone to a spot by the arm, clear of the props; with
// `accept`, only one the predicate accepts (nullopt when none is found).
template <class Accept>
std::optional<std::pair<Vec2, Vec2>> radial_walk(std::mt19937_64& rng, const Drawing& d,
                                                 Accept&& accept) {
  for (int attempt = 0; attempt < 400; ++attempt) {
    const double angle = uniform(rng, -std::numbers::pi, std::numbers::pi);
    const Vec2 a = polar(uniform(rng, 2.45, 2.75), angle);
    const Vec2 b = polar(uniform(rng, 0.75, 1.05), angle + uniform(rng, -0.25, 0.25));
    if (d.clear(a, b) && accept(a, b)) return std::pair{a, b};
  }
  return std::nullopt;
}

struct FaultChoice {
  std::string sensor;  // "" for joints
  std::string name;
  std::optional<SensorFault::Kind> kind;
  double period_s = 0.0;
};

std::vector<FaultChoice> fault_choices(const safety::Monitor& m, double joint_period_s) {
  std::vector<FaultChoice> out;
  using K = SensorFault::Kind;
  for (const safety::MonitorSensor& s : m.sensors()) {
    for (const K k : {K::drop, K::freeze, K::repeat, K::reorder, K::delay, K::mask}) {
      if (k == K::mask && !s.depth_intrinsics) continue;  // the rule watches depth cameras
      out.push_back({s.device, std::string(name_of(k)), k, s.period_s});
    }
  }
  if (joint_period_s > 0.0) out.push_back({"", "nan_joints", std::nullopt, joint_period_s});
  return out;
}

}  // namespace

std::vector<Scenario> make_scenarios(const Application& app, const ValidateOptions& options) {
  const safety::Monitor* m = app.monitor();
  const sim::RobotCell* cell = app.robot_cell();
  if (m == nullptr || cell == nullptr)
    throw std::invalid_argument("validate needs the simulated cell and a safety: section");
  const Drawing d(*cell, *m);
  std::vector<Scenario> out;
  const std::size_t total = options.approaches + options.faults;
  for (std::size_t i = 0; i < total; ++i) {
    Scenario s;
    s.index = i;
    s.seed = options.seed * 1000003u + i + 1;
    std::mt19937_64 rng(s.seed * 0x9E3779B97F4A7C15ull + 7);
    s.walk_from_s = uniform(rng, 0.9, 1.5);
    if (i >= options.approaches) {
      // Faults, the person away, each kind in turn.
      s.kind = ScenarioKind::fault;
      s.cell.cell.person_present = false;
      const std::vector<FaultChoice> choices =
          fault_choices(*m, app.robot_cell()->controller().period_s());
      const FaultChoice& f = choices[(i - options.approaches) % choices.size()];
      const double from = uniform(rng, 1.0, 1.6);
      s.sensor = f.sensor;
      s.fault = f.name;
      if (f.kind) {
        s.cell.faults.push_back({f.sensor, *f.kind, from});
        const double rate = 1.0 / f.period_s;
        const double first = std::ceil(from * rate - 1e-9) / rate;  // the first frame hit
        using K = SensorFault::Kind;
        const int later = *f.kind == K::freeze || *f.kind == K::repeat ? 1 : *f.kind == K::reorder ? 2 : 0;
        s.fault_onset_s = first + later * f.period_s;
      } else {
        s.cell.nan_joints_from_s = from;
        s.fault_onset_s = std::ceil(from / f.period_s - 1e-9) * f.period_s;
      }
      s.fault_limit_s = f.kind ? 2.0 * f.period_s : 1e9;
      if (!f.kind) {  // joints: within two of the fastest safety sensor's periods
        for (const safety::MonitorSensor& ms : m->sensors())
          s.fault_limit_s = std::min(s.fault_limit_s, 2.0 * ms.period_s);
      }
      s.duration_s = s.fault_onset_s + 0.6;
      s.note = fmt::format("{} {} from {:.3f} s", f.sensor.empty() ? "joints" : f.sensor, f.name, from);
      out.push_back(std::move(s));
      continue;
    }
    s.kind = static_cast<ScenarioKind>(i % kApproachKinds);
    const double speed = s.kind == ScenarioKind::leg_laser_only ? uniform(rng, 0.5, 1.5)
                                                               : uniform(rng, 0.5, 2.0);
    std::optional<std::pair<Vec2, Vec2>> path;
    double stand = kStandS;
    switch (s.kind) {
      case ScenarioKind::occluded_start: {
        std::string hidden;
        path = radial_walk(rng, d, [&](const Vec2& a, const Vec2&) {
          for (const safety::MonitorSensor& ms : m->sensors()) {
            if (!d.sees(ms, d.target(ms, a))) {
              hidden = ms.device;
              return true;
            }
          }
          return false;
        });
        if (path) s.note = fmt::format("starts unseen by {}", hidden);
        break;
      }
      case ScenarioKind::camera_axis: {
        // Towards the camera along its optical axis on the floor, from the far side.
        for (const safety::MonitorSensor& ms : m->sensors()) {
          if (!ms.camera || path) continue;
          const Eigen::Isometry3d T = d.sensor_pose(ms);
          const Vec2 c = T.translation().head<2>();
          const Vec2 axis = T.linear().col(2).head<2>().normalized();
          const double closest = -c.dot(axis);
          for (int attempt = 0; attempt < 200 && !path; ++attempt) {
            const Vec2 a = c + axis * (closest + uniform(rng, 2.0, 2.7));
            const Vec2 b = c + axis * (closest + uniform(rng, 0.75, 1.0));
            if (d.clear(a, b)) path = std::pair{a, b};
          }
          if (path) s.note = fmt::format("towards {} along its axis", ms.device);
        }
        break;
      }
      case ScenarioKind::leg_laser_only: {
        s.cell.cell.person_hidden_from_rgbd = true;
        s.cell.cell.person.leg_radius_m = 0.035;
        const safety::MonitorSensor* laser = nullptr;
        for (const safety::MonitorSensor& ms : m->sensors())
          if (ms.laser_increment_rad) laser = &ms;
        if (laser == nullptr) break;
        // From the laser's side of the arm: beyond the arm, where the region's far side lies,
        // a 70 mm leg takes fewer beams than a cluster needs (the monitor's detection
        // capability says so at load).
        const Vec2 towards = d.sensor_pose(*laser).translation().head<2>().normalized();
        path = radial_walk(rng, d, [&](const Vec2& a, const Vec2& b) {
          if (b.normalized().dot(towards) < std::cos(60.0 * std::numbers::pi / 180.0)) return false;
          for (int k = 0; k <= 20; ++k)
            if (!d.sees(*laser, d.target(*laser, a + (b - a) * (k / 20.0)))) return false;
          return true;
        });
        if (path) s.note = "legs of 70 mm, hidden from the camera";
        break;
      }
      case ScenarioKind::pass_by: {
        for (int attempt = 0; attempt < 400 && !path; ++attempt) {
          const double angle = uniform(rng, -std::numbers::pi, std::numbers::pi);
          const double offset = uniform(rng, 1.2, 2.4);
          const double clearance = uniform(rng, 0.05, 0.4);
          const Vec2 q = polar(offset, angle), u = polar(1.0, angle + 0.5 * std::numbers::pi);
          const double half = std::sqrt(std::max(0.0, kRoom * kRoom - offset * offset)) * 0.95;
          const Vec2 a = q - u * half, b = q + u * half;
          if (half > 0.8 && d.clear(a, b) && d.passes_outside(a, b, clearance)) {
            path = std::pair{a, b};
            s.note = fmt::format("passes {:.2f} m outside the region at the arm's fastest", clearance);
          }
        }
        stand = 0.2;
        break;
      }
      case ScenarioKind::stand_inside:
        stand = kStandInsideS;
        [[fallthrough]];
      default:
        path = radial_walk(rng, d, [](const Vec2&, const Vec2&) { return true; });
        break;
    }
    if (!path) {  // nothing of that kind fits this cell: a plain walk in
      s.note = fmt::format("no {} walk fits; walks in", name_of(s.kind));
      s.kind = ScenarioKind::walk_in;
      path = radial_walk(rng, d, [](const Vec2&, const Vec2&) { return true; });
      if (!path) throw std::runtime_error("validate: no walk into the cell fits its props");
    }
    const double leg = s.cell.cell.person.leg_radius_m;
    s.cell.cell.person = walk(rng, path->first, path->second, speed, s.walk_from_s, stand);
    s.cell.cell.person.leg_radius_m = leg;
    const sim::WalkingPerson person(s.cell.cell.person);
    s.duration_s = person.arrive_s() + stand;
    if (s.note.empty()) s.note = fmt::format("{:.2f} m/s", speed);
    else s.note = fmt::format("{:.2f} m/s, {}", speed, s.note);
    out.push_back(std::move(s));
  }
  return out;
}

ScenarioResult run_scenario(const AppLoader& load, const Scenario& sc,
                            const std::filesystem::path& world) {
  const auto wall_start = std::chrono::steady_clock::now();
  LoadOptions o;
  o.world = world;
  o.seed = sc.seed;
  o.threads = 1;
  o.scenario = std::make_shared<const CellScenario>(sc.cell);
  const std::unique_ptr<Application> app = load(o);
  safety::Monitor& m = *app->monitor();
  const sim::RobotCell& cell = *app->robot_cell();
  const CellTruth truth(cell, m.regions());
  std::optional<Eigen::Vector3d> laser_at;  // the leg scenario: what the laser can see
  if (sc.kind == ScenarioKind::leg_laser_only) {
    for (const safety::MonitorSensor& s : m.sensors())
      if (s.laser_increment_rad) laser_at = s.position_m;
  }
  const auto inside_at = [&](double t, double extra = 0.0) {
    return truth.body_inside(t, extra, laser_at);
  };
  double slowest = 0.0;
  for (const safety::MonitorSensor& s : m.sensors()) slowest = std::max(slowest, s.period_s);
  const double allowed = slowest + 0.010;
  const double hold = m.params().decision.hold_s;  // a false stop lasts past the hold time
  // A STOP is false when the body is farther from every protective region than the monitor
  // watches beyond it (its detection margin) plus one cluster.
  double cluster = 0.0;
  for (const safety::RegionSpec& spec : m.regions()) cluster = std::max(cluster, spec.density.cluster_m);
  const double margin = m.params().detection_margin_m;
  const double near_m = margin + cluster;
  bool was_watched = false;
  std::optional<double> watched_entry;

  ScenarioResult res;
  res.index = sc.index;
  res.kind = sc.kind;
  const bool persistent = fault_lasts(sc.fault);
  bool was_inside = false, stopped_before = false, fault_stopped = false;
  double prev_t = 0.0, last_near = -1e9;
  std::optional<double> unstopped_since;
  std::optional<double> first_run;  // the first cycle below STOP
  RunOptions r;
  r.stepped = true;
  r.duration_s = sc.duration_s;
  r.on_cycle = [&](const Application& a, const CycleReport& report) {
    const double t = report.stamp_s();
    const bool stop = m.state() == safety::SafetyState::stop;
    const double cycle_s =
        static_cast<double>(a.pipeline().timing(StageId::cycle).last_ns()) * 1e-9;
    if (!first_run && m.state() != safety::SafetyState::stop) first_run = t;
    if (sc.kind == ScenarioKind::fault) {
      if (first_run && t >= sc.fault_onset_s - 1e-9) {
        if (!fault_stopped && stop) {
          fault_stopped = true;
          res.fault_latency_s = t - sc.fault_onset_s;
          res.stop_reason = std::string(m.verdict().reason);
          res.fault_held = true;
        } else if (fault_stopped && !stop && persistent) {
          res.fault_held = false;
        }
      } else if (first_run && stop) {
        ++res.false_stops;  // before the fault
        if (res.false_stop_reason.empty()) res.false_stop_reason = std::string(m.verdict().reason);
      }
      prev_t = t;
      return;
    }
    const bool inside = inside_at(t);
    const bool watched = inside_at(t, margin);
    if (watched && !was_watched && !watched_entry) {
      double lo = prev_t, hi = t;
      for (int k = 0; k < 14; ++k) {
        const double mid = 0.5 * (lo + hi);
        (inside_at(mid, margin) ? hi : lo) = mid;
      }
      watched_entry = hi;
    }
    if (watched_entry && stop && !res.detection_s)
      res.detection_s = std::max(0.0, t - *watched_entry + (stopped_before ? 0.0 : cycle_s));
    was_watched = watched;
    double entry = t;
    if (inside && !was_inside) {
      // The exact moment between the cycles: bisect the truth, a function of time.
      double lo = prev_t, hi = t;
      for (int k = 0; k < 14; ++k) {
        const double mid = 0.5 * (lo + hi);
        (inside_at(mid) ? hi : lo) = mid;
      }
      entry = hi;
      if (!res.entered) {
        res.entered = true;
        res.entered_s = entry;
      }
    }
    // The time the body spends inside below STOP, from the exact entry (or from the cycle the
    // state fell while inside) to the cycle that decided STOP, plus that cycle's compute time.
    if (inside && !stop) {
      if (!unstopped_since) unstopped_since = was_inside ? t : entry;
    } else if (unstopped_since) {
      const double span = t - *unstopped_since + (stop ? cycle_s : 0.0);
      res.longest_unstopped_s = std::max(res.longest_unstopped_s, span);
      if (stop && !res.response_s) res.response_s = span;
      unstopped_since.reset();
    } else if (inside && stop && !res.response_s) {
      // STOP in the cycle the body entered (decided after it), or before it entered.
      const double span = !was_inside && !stopped_before ? t - entry + cycle_s : 0.0;
      res.longest_unstopped_s = std::max(res.longest_unstopped_s, span);
      res.response_s = span;
    }
    if (inside_at(t, near_m)) last_near = t;
    if (first_run && stop && t - last_near > hold + 0.1) {
      ++res.false_stops;
      if (res.false_stop_reason.empty()) res.false_stop_reason = std::string(m.verdict().reason);
    }
    was_inside = inside;
    stopped_before = stop;
    prev_t = t;
  };
  run(*app, r);
  if (unstopped_since)
    res.longest_unstopped_s = std::max(res.longest_unstopped_s, prev_t - *unstopped_since);
  res.ran = first_run.has_value() && *first_run < sc.walk_from_s;
  res.missed = res.longest_unstopped_s > allowed + 1e-9;
  if (sc.kind == ScenarioKind::fault)
    res.fault_in_time = res.fault_latency_s && *res.fault_latency_s <= sc.fault_limit_s + 1e-6;
  res.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  return res;
}

ValidateRun validate(const AppLoader& load, const ValidateOptions& options) {
  if (options.world.empty()) throw std::invalid_argument("validate needs a static world");
  const auto start = std::chrono::steady_clock::now();
  ValidateRun out;
  {
    LoadOptions o;
    o.world = options.world;
    o.threads = 1;
    const std::unique_ptr<Application> app = load(o);
    if (app->monitor() == nullptr || app->robot_cell() == nullptr)
      throw std::invalid_argument("validate needs the simulated cell and a safety: section");
    for (const safety::MonitorSensor& s : app->monitor()->sensors()) {
      if (app->cell_devices() == nullptr || (s.device != "rgbd" && s.device != "laser" && s.device != "thermal"))
        throw std::invalid_argument("validate: safety sensor '" + s.device + "' is not one of the simulated cell's");
      out.slowest_period_s = std::max(out.slowest_period_s, s.period_s);
    }
    out.allowed_s = out.slowest_period_s + 0.010;
    out.scenarios = make_scenarios(*app, options);
  }
  if (options.only) {
    if (*options.only >= out.scenarios.size())
      throw std::invalid_argument(fmt::format("validate: there is no scenario {} (of {})",
                                              *options.only, out.scenarios.size()));
    out.scenarios = {out.scenarios[*options.only]};
  }
  const std::size_t total = out.scenarios.size();
  std::vector<std::optional<ScenarioResult>> results(total);
  std::atomic<std::size_t> next{0}, done{0};
  std::atomic<bool> failed{false};
  std::mutex error_mutex;
  std::exception_ptr error;
  const auto stopped = [&] {
    return failed.load() || (options.stop != nullptr && options.stop->load());
  };
  unsigned jobs = options.jobs != 0 ? options.jobs : std::max(1u, std::thread::hardware_concurrency());
  jobs = static_cast<unsigned>(std::min<std::size_t>(jobs, std::max<std::size_t>(1, total)));
  std::vector<std::thread> workers;
  for (unsigned j = 0; j < jobs; ++j) {
    workers.emplace_back([&] {
      for (;;) {
        const std::size_t i = next.fetch_add(1);
        if (i >= total || stopped()) return;
        try {
          results[i] = run_scenario(load, out.scenarios[i], options.world);
        } catch (...) {
          std::lock_guard lock(error_mutex);
          if (!error) error = std::current_exception();
          failed = true;
          return;
        }
        ++done;
      }
    });
  }
  while (done.load() < total && !stopped()) {
    if (options.on_progress) options.on_progress(done.load(), total);
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  for (std::thread& w : workers) w.join();
  if (error) std::rethrow_exception(error);
  if (options.on_progress) options.on_progress(done.load(), total);
  for (std::optional<ScenarioResult>& r : results) {
    if (r) out.results.push_back(std::move(*r));
  }
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return out;
}

}  // namespace sc::app
