// The registry knows every built-in module by the name its type declares, and refuses names and
// parameters it does not know.
#include "sensorclouds/app/registry.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include "sensorclouds/modules/count.hpp"
#include "sensorclouds/modules/depth_inserter.hpp"
#include "sensorclouds/modules/export.hpp"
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

std::vector<std::string> sorted(std::vector<std::string> v) {
  std::sort(v.begin(), v.end());
  return v;
}

TEST(ModuleRegistry, ListsEveryBuiltInInserterByItsTypesName) {
  const std::vector<std::string> expected =
      sorted({std::string(PointsInserter::name), std::string(HitsInserter::name),
              std::string(DepthImageInserter::name), std::string(RgbdInserter::name),
              std::string(LaserScanInserter::name), std::string(OccupancyRays::name),
              std::string(ThermalProjection::name)});
  EXPECT_EQ(ModuleRegistry::builtin().names(ModuleKind::inserter), expected);
}

TEST(ModuleRegistry, ListsEveryBuiltInAggregatorByItsTypesName) {
  const std::vector<std::string> expected =
      sorted({std::string(Mean::name), std::string(TrustMean::name), std::string(Count::name),
              std::string(Min::name), std::string(Max::name), std::string(Latest::name),
              std::string(LogOddsOccupancy::name)});
  EXPECT_EQ(ModuleRegistry::builtin().names(ModuleKind::aggregator), expected);
}

TEST(ModuleRegistry, ListsEveryBuiltInProcessor) {
  const std::vector<std::string> expected =
      sorted({std::string(RangeFilter::name), "thermal_filter", std::string(DenseRangeFilter::name),
              "dense_thermal_filter", std::string(Export::name), std::string(ExportActive::name)});
  EXPECT_EQ(ModuleRegistry::builtin().names(ModuleKind::processor), expected);
}

TEST(ModuleRegistry, KnowsEachModulesParameters) {
  const ModuleRegistry& r = ModuleRegistry::builtin();
  EXPECT_EQ(r.params(ModuleKind::processor, "range_filter"),
            (std::vector<std::string>{"field", "lo", "hi", "mask"}));
  EXPECT_EQ(r.params(ModuleKind::processor, "thermal_filter"),
            (std::vector<std::string>{"lo", "hi"}));
  EXPECT_EQ(r.params(ModuleKind::inserter, "depth_image"),
            (std::vector<std::string>{"min_depth", "max_depth", "points"}));
  EXPECT_EQ(r.params(ModuleKind::inserter, "laser_scan"),
            (std::vector<std::string>{"range_min", "range_max", "points"}));
  EXPECT_EQ(r.params(ModuleKind::inserter, "occupancy_rays"),
            (std::vector<std::string>{"max_range", "occupancy", "stop_after_cleared"}));
  EXPECT_TRUE(r.params(ModuleKind::inserter, "no_such").empty());
}

TEST(ModuleRegistry, AnUnknownNameListsTheRegisteredOnes) {
  const YamlValue entry = YamlValue::parse("pionts\n", "x.yaml");
  Device d("cam", xyz_fields());
  try {
    ModuleRegistry::builtin().make_inserter(entry, d);
    FAIL();
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("unknown inserter 'pionts'"), std::string::npos) << what;
    for (const std::string& n : ModuleRegistry::builtin().names(ModuleKind::inserter))
      EXPECT_NE(what.find(n), std::string::npos) << n;
    EXPECT_EQ(e.line(), 1u);
  }
}

TEST(ModuleRegistry, AnUnknownParameterIsAnError) {
  const YamlValue entry = YamlValue::parse("{module: occupancy_rays, max_rnage: 3}\n", "x.yaml");
  Device d("cam", xyz_fields());
  try {
    ModuleRegistry::builtin().make_inserter(entry, d);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("unknown key 'max_rnage'"), std::string::npos);
    EXPECT_EQ(e.key(), "max_rnage");
  }
}

TEST(ModuleRegistry, AParameterOutOfItsRangeNamesTheKey) {
  const YamlValue entry =
      YamlValue::parse("{module: occupancy_rays, stop_after_cleared: -1}\n", "x.yaml");
  Device d("cam", xyz_fields());
  try {
    ModuleRegistry::builtin().make_inserter(entry, d);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.key(), "stop_after_cleared") << e.what();
    EXPECT_EQ(e.line(), 1u);
  }
}

TEST(ModuleRegistry, AFactoryRegistersTheModuleWithItsParameters) {
  const YamlValue entry =
      YamlValue::parse("{module: occupancy_rays, max_range: 3.5, occupancy: occ}\n", "x.yaml");
  Device d("cam", xyz_fields());
  ModuleRegistry::builtin().make_inserter(entry, d);
  ASSERT_EQ(d.inserters().size(), 1u);
  EXPECT_EQ(d.inserters()[0]->module(), "occupancy_rays");
  bool bound = false;
  for (const BoundSlot& s : d.inserters()[0]->slots()) bound = bound || s.field == "occ";
  EXPECT_TRUE(bound);
}

TEST(ModuleRegistry, ApplicationsCanAddModules) {
  ModuleRegistry r;
  r.add_processor("mine", {"k"}, [](const ModuleEntry&, ProcessorContext&) {});
  EXPECT_EQ(r.names(ModuleKind::processor), std::vector<std::string>{"mine"});
}

}  // namespace
}  // namespace sc::app
