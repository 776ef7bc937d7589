#include "sensorclouds/app/safety_config.hpp"

#include <fmt/core.h>

#include <stdexcept>

namespace sc::app {
namespace {

double positive(const YamlMap& m, std::string_view key, double fallback) {
  const double v = m.number(key, fallback);
  if (!(v > 0.0)) m.at(key).fail(fmt::format("{} must be positive", key));
  return v;
}

double non_negative(const YamlMap& m, std::string_view key, double fallback) {
  const double v = m.number(key, fallback);
  if (!(v >= 0.0)) m.at(key).fail(fmt::format("{} must not be negative", key));
  return v;
}

Eigen::Vector3d vec3(const YamlValue& v) {
  const std::vector<double> d = v.as_doubles(3);
  return {d[0], d[1], d[2]};
}

safety::RegionShape parse_shape(const YamlMap& m) {
  int shapes = 0;
  for (const char* k : {"box", "cylinder", "capsule"}) shapes += m.has(k) ? 1 : 0;
  if (shapes != 1) m.value().fail("a region needs exactly one of box, cylinder or capsule");
  if (const auto b = m.find("box")) {
    const YamlMap box(*b, {"min", "max"});
    return safety::Box{vec3(box.at("min")), vec3(box.at("max"))};
  }
  if (const auto c = m.find("cylinder")) {
    const YamlMap cyl(*c, {"centre", "center", "radius", "z"});
    safety::Cylinder out;
    const auto centre = cyl.find("centre") ? cyl.find("centre") : cyl.find("center");
    if (centre) {
      const std::vector<double> xy = centre->as_doubles(2);
      out.centre_m = {xy[0], xy[1]};
    }
    out.radius_m = cyl.at("radius").as_double();
    const std::vector<double> z = cyl.at("z").as_doubles(2);
    out.z_min_m = z[0];
    out.z_max_m = z[1];
    return out;
  }
  const YamlMap cap(*m.find("capsule"), {"a", "b", "radius"});
  return safety::Capsule{vec3(cap.at("a")), vec3(cap.at("b")), cap.at("radius").as_double()};
}

safety::SsmParams parse_ssm(const YamlValue& v) {
  safety::SsmParams p;
  if (v.is_scalar()) {
    if (!v.as_bool()) v.fail("ssm: give true (the defaults) or its parameters");
    return p;
  }
  const YamlMap m(v, {"human_speed", "reaction", "stop_time", "stop_distance", "intrusion",
                      "sensor_uncertainty", "robot_uncertainty"});
  p.human_speed_mps = non_negative(m, "human_speed", p.human_speed_mps);
  p.reaction_s = non_negative(m, "reaction", p.reaction_s);
  p.stop_time_s = non_negative(m, "stop_time", p.stop_time_s);
  if (m.has("stop_distance")) p.stop_distance_m = non_negative(m, "stop_distance", 0.0);
  p.intrusion_m = non_negative(m, "intrusion", p.intrusion_m);
  p.sensor_uncertainty_m = non_negative(m, "sensor_uncertainty", p.sensor_uncertainty_m);
  p.robot_uncertainty_m = non_negative(m, "robot_uncertainty", p.robot_uncertainty_m);
  return p;
}

}  // namespace

safety::RegionSpec parse_region(const YamlValue& value) {
  const YamlMap m(value, {"name", "kind", "box", "cylinder", "capsule", "link", "position",
                          "rpy_deg", "quaternion", "ssm", "density", "detect", "k", "n"});
  safety::RegionSpec r;
  r.name = m.at("name").as_string();
  const std::string kind = m.at("kind").as_string();
  if (kind == "protective") {
    r.kind = safety::RegionKind::protective;
  } else if (kind == "warning") {
    r.kind = safety::RegionKind::warning;
  } else {
    m.at("kind").fail(fmt::format("unknown region kind '{}' (expected protective or warning)", kind));
  }
  r.shape = parse_shape(m);
  r.link = m.text("link", "");
  r.T_parent_region = parse_offset(m);
  if (const auto s = m.find("ssm")) r.ssm = parse_ssm(*s);
  if (const auto d = m.find("density")) {
    const YamlMap dm(*d, {"points", "cluster"});
    r.density.min_points =
        static_cast<std::uint32_t>(dm.integer("points", r.density.min_points, 1, 1 << 30));
    r.density.cluster_m = positive(dm, "cluster", r.density.cluster_m);
  }
  if (m.has("detect")) r.detect_m = positive(m, "detect", 0.0);
  r.k = static_cast<int>(m.integer("k", r.k, 1, 64));
  r.n = static_cast<int>(m.integer("n", std::max(r.n, r.k), 1, 64));
  try {
    safety::validate(r);
  } catch (const std::invalid_argument& e) {
    value.fail(e.what());
  }
  return r;
}

RobotConfig parse_robot(const YamlValue& value,
                        const std::function<std::filesystem::path(const std::string&)>& input_path) {
  const YamlMap m(value, {"connection", "urdf", "link_radius", "tool_length", "margin",
                          "max_speed"});
  RobotConfig c;
  c.connection = m.text("connection", c.connection);
  if (c.connection != "sim" && c.connection != "none") {
    m.at("connection").fail(fmt::format(
        "unknown robot connection '{}' (expected sim, the simulated cell's controller, or none)",
        c.connection));
  }
  if (const auto u = m.find("urdf")) {
    c.urdf = input_path(u->as_string());
    c.urdf_value.emplace(*u);
  }
  c.link_radius_m = positive(m, "link_radius", c.link_radius_m);
  c.tool_length_m = non_negative(m, "tool_length", c.tool_length_m);
  c.margin_m = non_negative(m, "margin", c.margin_m);
  c.max_speed_mps = positive(m, "max_speed", c.max_speed_mps);
  return c;
}

SafetyConfig parse_safety(const YamlValue& value,
                          const std::function<std::filesystem::path(const std::string&)>& input_path) {
  const YamlMap m(value, {"world", "tolerance", "hold", "slow_fraction", "deadline",
                          "detection_margin", "unseen_is_occupied", "sensors",
                          "regions"});
  SafetyConfig c;
  if (const auto w = m.find("world")) c.world = input_path(w->as_string());
  c.tolerance_m = non_negative(m, "tolerance", c.tolerance_m);
  c.params.decision.hold_s = non_negative(m, "hold", c.params.decision.hold_s);
  c.params.slow_fraction = m.number("slow_fraction", c.params.slow_fraction);
  if (!(c.params.slow_fraction > 0.0 && c.params.slow_fraction < 1.0))
    m.at("slow_fraction").fail("slow_fraction must lie in (0, 1)");
  c.params.deadline_s = non_negative(m, "deadline", c.params.deadline_s);
  c.params.detection_margin_m = non_negative(m, "detection_margin", c.params.detection_margin_m);
  if (const auto u = m.find("unseen_is_occupied")) c.params.unseen_is_occupied = u->as_bool();
  const YamlValue sensors = m.at("sensors");
  for (const YamlValue& item : sensors.items()) {
    if (item.is_scalar()) {
      const std::string name = item.as_string();
      c.sensors.push_back({name, "points_" + name, std::nullopt, item});
      continue;
    }
    const YamlMap s(item, {"device", "points", "period"});
    SafetySensorConfig sc{s.at("device").as_string(), "", std::nullopt, item};
    sc.points_field = s.text("points", "points_" + sc.device);
    if (s.has("period")) sc.period_s = positive(s, "period", 0.0);
    c.sensors.push_back(std::move(sc));
  }
  if (c.sensors.empty()) sensors.fail("the monitor needs at least one sensor");
  const YamlValue regions = m.at("regions");
  for (const YamlValue& item : regions.items()) {
    c.regions.push_back(parse_region(item));
    c.region_values.push_back(item);
    c.density_given.push_back(item.is_map() && item.node()["density"].IsDefined());
    for (std::size_t i = 0; i + 1 < c.regions.size(); ++i) {
      if (c.regions[i].name == c.regions.back().name)
        item.fail(fmt::format("two regions are named '{}'", c.regions.back().name));
    }
  }
  if (c.regions.empty()) regions.fail("the monitor needs at least one region");
  return c;
}

}  // namespace sc::app
