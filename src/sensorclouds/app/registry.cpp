#include "sensorclouds/app/registry.hpp"

#include <fmt/core.h>

#include "sensorclouds/modules/count.hpp"
#include "sensorclouds/modules/depth_inserter.hpp"
#include "sensorclouds/modules/extremum.hpp"
#include "sensorclouds/modules/laser_inserter.hpp"
#include "sensorclouds/modules/log_odds.hpp"
#include "sensorclouds/modules/mean.hpp"
#include "sensorclouds/modules/occupancy_rays.hpp"
#include "sensorclouds/modules/points_inserter.hpp"
#include "sensorclouds/modules/range_filter.hpp"
#include "sensorclouds/modules/thermal_projection.hpp"

namespace sc::app {
namespace {

std::string joined(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& n : names) {
    if (!out.empty()) out.append(", ");
    out.append(n);
  }
  return out;
}

const PinholeIntrinsics& intrinsics_of(const ModuleEntry& e, const Device& device,
                                       std::string_view module) {
  if (!device.intrinsics() || !device.intrinsics()->valid()) {
    e.entry.fail(fmt::format("inserter '{}' needs the intrinsics of device '{}', which has none",
                             module, device.name()));
  }
  return *device.intrinsics();
}

// Depth range parameters shared by the image inserters.
template <class I>
I depth_inserter(const ModuleEntry& e, const Device& device, std::string_view module) {
  I inserter(intrinsics_of(e, device, module), e.params.real("min_depth", 0.0f),
             e.params.real("max_depth", 1e9f));
  inserter.points_field = e.params.text("points", inserter.points_field);
  if (!(inserter.max_depth_m > inserter.min_depth_m))
    e.params.at("max_depth").fail("max_depth must be greater than min_depth");
  return inserter;
}

template <class A>
void plain_aggregator(ModuleRegistry& r) {
  r.add_aggregator(std::string(A::name), {},
                   [](const ModuleEntry&, std::vector<std::string> fields, SensorCloud& cloud) {
                     cloud.register_aggregator<A>(std::move(fields));
                   });
}

float probability_param(const ModuleEntry& e, std::string_view key, double fallback) {
  const double p = e.params.number(key, fallback);
  if (!(p > 0.0 && p < 1.0)) e.params.at(key).fail(fmt::format("{} must lie in (0, 1)", p));
  return static_cast<float>(p);
}

std::size_t capacity_param(const ModuleEntry& e, std::size_t fallback) {
  return static_cast<std::size_t>(
      e.params.integer("capacity", static_cast<std::int64_t>(fallback), 1, 1 << 30));
}

std::string export_name(const ModuleEntry& e, const ProcessorContext& c, std::string_view module) {
  std::string name = e.params.text("name", fmt::format("{}{}", module, c.exports.size()));
  for (const NamedExport& x : c.exports) {
    if (x.name == name) e.params.at("name").fail(fmt::format("two exports are named '{}'", name));
  }
  return name;
}

ModuleRegistry make_builtin() {
  ModuleRegistry r;
  // --- inserters ---------------------------------------------------------------------------
  r.add_inserter("points", {"points"}, [](const ModuleEntry& e, Device& d) {
    // With `points: FIELD`, a 1 per point there too (a Count of this device's points).
    if (e.params.has("points")) {
      d.register_inserter(CountedPointsInserter{.points_field = e.params.text("points", "")});
    } else {
      d.register_inserter<PointsInserter>();
    }
  });
  r.add_inserter("hits", {"occupancy"}, [](const ModuleEntry& e, Device& d) {
    d.register_inserter(HitsInserter{.occupancy_field = e.params.text("occupancy", "occupancy")});
  });
  r.add_inserter("depth_image", {"min_depth", "max_depth", "points"}, [](const ModuleEntry& e, Device& d) {
    d.register_inserter(depth_inserter<DepthImageInserter>(e, d, "depth_image"));
  });
  r.add_inserter("rgbd", {"min_depth", "max_depth", "points"}, [](const ModuleEntry& e, Device& d) {
    d.register_inserter(depth_inserter<RgbdInserter>(e, d, "rgbd"));
  });
  r.add_inserter("laser_scan", {"range_min", "range_max", "points"}, [](const ModuleEntry& e, Device& d) {
    if (!d.laser()) {
      e.entry.fail(fmt::format(
          "inserter 'laser_scan' needs the laser geometry of device '{}', which has none",
          d.name()));
    }
    LaserScanInserter inserter(*d.laser());
    inserter.range_min_m = e.params.real("range_min", inserter.range_min_m);
    inserter.range_max_m = e.params.real("range_max", inserter.range_max_m);
    inserter.points_field = e.params.text("points", inserter.points_field);
    if (!(inserter.range_max_m > inserter.range_min_m))
      e.entry.fail("range_max must be greater than range_min");
    d.register_inserter(inserter);
  });
  r.add_inserter("occupancy_rays", {"max_range", "occupancy", "stop_after_cleared"},
                 [](const ModuleEntry& e, Device& d) {
    OccupancyRays rays;
    rays.max_range_m = e.params.number("max_range", -1.0);
    rays.occupancy_field = e.params.text("occupancy", "occupancy");
    rays.stop_after_cleared =
        static_cast<int>(e.params.integer("stop_after_cleared", 0, 0, 1 << 20));
    d.register_inserter(rays);
  });
  r.add_inserter("thermal_projection", {"occlusion_margin"}, [](const ModuleEntry& e, Device& d) {
    ThermalProjection p{.intrinsics = intrinsics_of(e, d, "thermal_projection")};
    p.occlusion_margin_m = e.params.real("occlusion_margin", p.occlusion_margin_m);
    if (!(p.occlusion_margin_m >= 0.0f))
      e.params.at("occlusion_margin").fail("occlusion_margin must not be negative");
    d.register_inserter(p);
  });

  // --- aggregators -------------------------------------------------------------------------
  plain_aggregator<Mean>(r);
  plain_aggregator<TrustMean>(r);
  plain_aggregator<Count>(r);
  plain_aggregator<Min>(r);
  plain_aggregator<Max>(r);
  plain_aggregator<Latest>(r);
  r.add_aggregator("log_odds", {"prob_hit", "prob_miss", "clamp_min", "clamp_max"},
                   [](const ModuleEntry& e, std::vector<std::string> fields, SensorCloud& cloud) {
                     LogOddsOccupancy a;
                     a.prob_hit = probability_param(e, "prob_hit", a.prob_hit);
                     a.prob_miss = probability_param(e, "prob_miss", a.prob_miss);
                     a.clamp_min = probability_param(e, "clamp_min", a.clamp_min);
                     a.clamp_max = probability_param(e, "clamp_max", a.clamp_max);
                     if (!(a.clamp_min < a.clamp_max))
                       e.entry.fail("clamp_min must be less than clamp_max");
                     cloud.register_aggregator<LogOddsOccupancy>(std::move(fields), a);
                   });

  // --- processors --------------------------------------------------------------------------
  r.add_processor("range_filter", {"field", "lo", "hi", "mask"},
                  [](const ModuleEntry& e, ProcessorContext& c) {
                    RangeFilter f;
                    f.field = e.params.text("field", f.field);
                    f.lo = e.params.real("lo", f.lo);
                    f.hi = e.params.real("hi", f.hi);
                    f.mask = e.params.text("mask", f.mask);
                    if (f.lo > f.hi) e.params.at("lo").fail("lo must not exceed hi");
                    c.cloud.register_processor(f);
                  });
  r.add_processor("thermal_filter", {"lo", "hi"}, [](const ModuleEntry& e, ProcessorContext& c) {
    const RangeFilter f = thermal_filter(e.params.real("lo", 36.1f), e.params.real("hi", 37.2f));
    if (f.lo > f.hi) e.params.at("lo").fail("lo must not exceed hi");
    c.cloud.register_processor(f);
  });
  r.add_processor("dense_range_filter", {"field", "points", "lo", "hi", "min_points", "mask"},
                  [](const ModuleEntry& e, ProcessorContext& c) {
                    DenseRangeFilter f;
                    f.field = e.params.text("field", f.field);
                    f.points = e.params.text("points", f.points);
                    f.lo = e.params.real("lo", f.lo);
                    f.hi = e.params.real("hi", f.hi);
                    f.min_points = static_cast<std::uint32_t>(
                        e.params.integer("min_points", f.min_points, 0, UINT32_MAX));
                    f.mask = e.params.text("mask", f.mask);
                    if (f.lo > f.hi) e.params.at("lo").fail("lo must not exceed hi");
                    c.cloud.register_processor(f);
                  });
  r.add_processor(
      "dense_thermal_filter", {"lo", "hi", "min_points"},
      [](const ModuleEntry& e, ProcessorContext& c) {
        const DenseRangeFilter f = dense_thermal_filter(
            e.params.real("lo", 36.1f), e.params.real("hi", 37.2f),
            static_cast<std::uint32_t>(e.params.integer("min_points", 8, 0, UINT32_MAX)));
        if (f.lo > f.hi) e.params.at("lo").fail("lo must not exceed hi");
        c.cloud.register_processor(f);
      });
  r.add_processor(
      "export", {"mask", "fields", "capacity", "name"},
      [](const ModuleEntry& e, ProcessorContext& c) {
        NamedExport x{export_name(e, c, "export"), "export", e.params.texts("fields", {}),
                      std::make_unique<ExportBuffer>(capacity_param(e, c.default_export_capacity))};
        c.cloud.register_processor(Export{
            .mask = e.params.text("mask", "mask"), .fields = x.fields, .out = x.buffer.get()});
        c.exports.push_back(std::move(x));
      });
  r.add_processor(
      "export_active", {"fields", "capacity", "name"},
      [](const ModuleEntry& e, ProcessorContext& c) {
        NamedExport x{export_name(e, c, "export_active"), "export_active",
                      e.params.texts("fields", {}),
                      std::make_unique<ExportBuffer>(capacity_param(e, c.default_export_capacity))};
        c.cloud.register_processor(ExportActive{.fields = x.fields, .out = x.buffer.get()});
        c.exports.push_back(std::move(x));
      });
  return r;
}

}  // namespace

std::string_view name_of(ModuleKind kind) {
  switch (kind) {
    case ModuleKind::inserter:
      return "inserter";
    case ModuleKind::aggregator:
      return "aggregator";
    case ModuleKind::processor:
      return "processor";
  }
  return "module";
}

const ModuleRegistry& ModuleRegistry::builtin() {
  static const ModuleRegistry registry = make_builtin();
  return registry;
}

void ModuleRegistry::add_inserter(std::string name, std::vector<std::string> params,
                                  InserterFactory f) {
  inserters_[std::move(name)] = {std::move(params), std::move(f)};
}
void ModuleRegistry::add_aggregator(std::string name, std::vector<std::string> params,
                                    AggregatorFactory f) {
  aggregators_[std::move(name)] = {std::move(params), std::move(f)};
}
void ModuleRegistry::add_processor(std::string name, std::vector<std::string> params,
                                   ProcessorFactory f) {
  processors_[std::move(name)] = {std::move(params), std::move(f)};
}

std::vector<std::string> ModuleRegistry::names(ModuleKind kind) const {
  std::vector<std::string> out;
  const auto collect = [&](const auto& table) {
    for (const auto& [name, factory] : table) out.push_back(name);
  };
  switch (kind) {
    case ModuleKind::inserter:
      collect(inserters_);
      break;
    case ModuleKind::aggregator:
      collect(aggregators_);
      break;
    case ModuleKind::processor:
      collect(processors_);
      break;
  }
  return out;
}

std::vector<std::string> ModuleRegistry::params(ModuleKind kind, const std::string& name) const {
  const auto get = [&](const auto& table) -> std::vector<std::string> {
    const auto it = table.find(name);
    return it == table.end() ? std::vector<std::string>{} : it->second.params;
  };
  switch (kind) {
    case ModuleKind::inserter:
      return get(inserters_);
    case ModuleKind::aggregator:
      return get(aggregators_);
    case ModuleKind::processor:
      return get(processors_);
  }
  return {};
}

template <class F>
const ModuleRegistry::Factory<F>& ModuleRegistry::lookup(
    const std::map<std::string, Factory<F>>& table, ModuleKind kind, const YamlValue& entry,
    std::string& name) const {
  std::optional<YamlValue> module_value;
  if (entry.is_map()) {
    for (auto it = entry.node().begin(); it != entry.node().end(); ++it) {
      if (it->first.IsScalar() && it->first.Scalar() == "module" && !module_value)
        module_value.emplace(it->second, entry.file_ptr(), entry.key() + ".module");
    }
    if (!module_value) {
      YamlValue(entry.node(), entry.file_ptr(), entry.key() + ".module")
          .fail(fmt::format("missing key 'module' (the {}'s name)", name_of(kind)));
    }
  } else if (!entry.is_scalar()) {
    entry.fail(fmt::format("expected a {} name or a map with 'module', got {}", name_of(kind),
                           entry.shown()));
  }
  const YamlValue& name_value = module_value ? *module_value : entry;
  name = name_value.as_string();
  const auto it = table.find(name);
  if (it == table.end()) {
    std::vector<std::string> names;
    for (const auto& [n, f] : table) names.push_back(n);
    name_value.fail(
        fmt::format("unknown {} '{}' (registered: {})", name_of(kind), name, joined(names)));
  }
  return it->second;
}

namespace {

// The parameter map of an entry: the entry itself, or an empty map for a bare name.
YamlValue params_node(const YamlValue& entry) {
  if (entry.is_map()) return entry;
  YAML::Node empty(YAML::NodeType::Map);
  return YamlValue(empty, entry.file_ptr(), entry.key());
}

std::vector<std::string> allowed_keys(std::vector<std::string> params,
                                      const std::vector<std::string>& extra) {
  params.insert(params.begin(), extra.begin(), extra.end());
  params.insert(params.begin(), "module");
  return params;
}

}  // namespace

void ModuleRegistry::make_inserter(const YamlValue& entry, Device& device) const {
  std::string name;
  const auto& f = lookup(inserters_, ModuleKind::inserter, entry, name);
  const YamlMap params(params_node(entry), allowed_keys(f.params, {}));
  f.make(ModuleEntry{entry, params}, device);
}

void ModuleRegistry::make_aggregator(const YamlValue& entry, SensorCloud& cloud) const {
  if (!entry.is_map()) {
    entry.fail(fmt::format("expected a map with 'module' and 'fields', got {}", entry.shown()));
  }
  std::string name;
  const auto& f = lookup(aggregators_, ModuleKind::aggregator, entry, name);
  const YamlMap params(entry, allowed_keys(f.params, {"fields"}));
  const YamlValue fields_value = params.at("fields");
  std::vector<std::string> fields = fields_value.as_strings();
  if (fields.empty()) fields_value.fail("an aggregator governs at least one field");
  f.make(ModuleEntry{entry, params}, std::move(fields), cloud);
}

void ModuleRegistry::make_processor(const YamlValue& entry, ProcessorContext& context) const {
  std::string name;
  const auto& f = lookup(processors_, ModuleKind::processor, entry, name);
  const YamlMap params(params_node(entry), allowed_keys(f.params, {}));
  f.make(ModuleEntry{entry, params}, context);
}

}  // namespace sc::app
