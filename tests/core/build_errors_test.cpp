// build_pipeline() rejects every contract violation with a message naming the module and field.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "fixtures/test_modules.hpp"
#include "sensorclouds/core/sensor_cloud.hpp"
#include "sensorclouds/modules/extremum.hpp"
#include "sensorclouds/modules/log_odds.hpp"
#include "sensorclouds/modules/mean.hpp"
#include "sensorclouds/modules/points_inserter.hpp"
#include "sensorclouds/modules/range_filter.hpp"

namespace sc {
namespace {

using ::testing::HasSubstr;

class BuildErrors : public ::testing::Test {
 protected:
  BuildErrors()
      : cloud(64, 0.05, Origin::center()),
        camera("camera", xyz_fields()),
        laser("laser", xyz_fields()) {}

  /// The message of the BuildError that build_pipeline() throws (fails the test if none).
  std::string build_error() {
    try {
      cloud.build_pipeline();
    } catch (const BuildError& e) {
      return e.what();
    }
    ADD_FAILURE() << "build_pipeline() accepted an invalid pipeline";
    return {};
  }

  SensorCloud cloud;
  Device camera, laser;
};

TEST_F(BuildErrors, FieldReadButNeverWrittenNamesModuleAndField) {
  camera.register_inserter<PointsInserter>();
  cloud.add_devices(camera)
      .register_aggregator<Mean>({"x", "y", "z"})
      .register_processor(thermal_filter());
  EXPECT_EQ(build_error(),
            "module 'range_filter' reads field 'temperature', which no module writes");
}

TEST_F(BuildErrors, TypeMismatchBetweenWriterAndReader) {
  camera.register_inserter<PointsInserter>();
  cloud.add_devices(camera)
      .register_aggregator<Mean>({"x", "y", "z"})
      .register_processor(test::ReadsDouble{});
  EXPECT_EQ(build_error(),
            "type mismatch on field 'x': module 'reads_double' reads it as f64 but it holds f32 "
            "(the output of mean)");
}

TEST_F(BuildErrors, TypeMismatchBetweenTwoWriters) {
  camera.register_inserter<PointsInserter>();
  laser.register_inserter<test::DoublePoints>();
  cloud.add_devices(camera, laser).register_aggregator<Mean>({"x", "y", "z"});
  EXPECT_EQ(build_error(),
            "type mismatch on field 'x': 'camera/points' writes f32 but 'laser/double_points' "
            "writes f64");
}

TEST_F(BuildErrors, FieldWrittenByTwoInsertersWithoutAggregator) {
  camera.register_inserter<PointsInserter>();
  laser.register_inserter<PointsInserter>();
  cloud.add_devices(camera, laser);
  EXPECT_EQ(
      build_error(),
      "field 'x' is written by 'camera/points' and 'laser/points' but no aggregator governs it");
}

TEST_F(BuildErrors, FieldWrittenByTwoProcessors) {
  camera.register_inserter<PointsInserter>();
  cloud.add_devices(camera)
      .register_aggregator<Mean>({"x", "y", "z"})
      .register_processor(RangeFilter{.field = "x", .mask = "m"})
      .register_processor(RangeFilter{.field = "y", .mask = "m"});
  EXPECT_EQ(
      build_error(),
      "field 'm' is written by 'range_filter' and 'range_filter' but no aggregator governs it");
}

TEST_F(BuildErrors, DependencyCycleNamesTheModulesAndFields) {
  camera.register_inserter<PointsInserter>();
  cloud.add_devices(camera)
      .register_aggregator<Mean>({"x", "y", "z"})
      .register_processor(test::FlagToFloat{.flag = "flag", .value = "level"})
      .register_processor(RangeFilter{.field = "level", .mask = "flag"});
  EXPECT_EQ(build_error(),
            "dependency cycle: 'flag_to_float' reads 'flag' written by 'range_filter', "
            "'range_filter' reads 'level' written by 'flag_to_float'");
}

TEST_F(BuildErrors, ProcessorReadingItsOwnOutputIsACycle) {
  camera.register_inserter<PointsInserter>();
  cloud.add_devices(camera)
      .register_aggregator<Mean>({"x", "y", "z"})
      .register_processor(test::Scale{.in = "s", .out = "s"});
  EXPECT_EQ(build_error(), "dependency cycle: 'scale' reads field 's', which it writes");
}

TEST_F(BuildErrors, AggregatorThatCannotTakeTheWritersType) {
  camera.register_inserter<HitsInserter>();
  cloud.add_devices(camera).register_aggregator<Mean>({"occupancy"});
  EXPECT_EQ(build_error(), "aggregator 'mean' cannot aggregate field 'occupancy' of type u8");
}

TEST_F(BuildErrors, AggregatorOverAFieldNobodyWrites) {
  camera.register_inserter<PointsInserter>();
  cloud.add_devices(camera).register_aggregator<Mean>({"x", "y", "z", "temperature"});
  EXPECT_EQ(build_error(),
            "aggregator 'mean' governs field 'temperature', which no inserter writes");
}

TEST_F(BuildErrors, TwoAggregatorsOnOneField) {
  camera.register_inserter<PointsInserter>();
  cloud.add_devices(camera)
      .register_aggregator<Mean>({"x", "y", "z"})
      .register_aggregator<Max>({"z"});
  EXPECT_EQ(build_error(), "field 'z' is governed by two aggregators: 'mean' and 'max'");
}

TEST_F(BuildErrors, InserterReadingAFrameFieldTheDeviceLacks) {
  Device thermal("thermal", {{"x", FieldType::f32}, {"y", FieldType::f32}});
  thermal.register_inserter<PointsInserter>();
  cloud.add_devices(thermal);
  EXPECT_EQ(
      build_error(),
      "inserter 'thermal/points' reads frame field 'z' but device 'thermal' provides only: x, y");
}

TEST_F(BuildErrors, InserterReadingAFrameFieldOfAnotherType) {
  Device odd("odd", {{"x", FieldType::f32}, {"y", FieldType::f64}, {"z", FieldType::f32}});
  odd.register_inserter<PointsInserter>();
  cloud.add_devices(odd);
  EXPECT_EQ(
      build_error(),
      "inserter 'odd/points' reads frame field 'y' as f32 but device 'odd' provides it as f64");
}

TEST_F(BuildErrors, BindingToASlotTheContractLacks) {
  struct Misbound : RangeFilter {
    Bindings bindings() const { return {{"valu", "temperature"}}; }
  };
  try {
    cloud.register_processor(Misbound{});
    FAIL() << "registration accepted a binding to an unknown slot";
  } catch (const BuildError& e) {
    EXPECT_STREQ(
        e.what(),
        "module 'range_filter': binding names no slot 'valu' (its contract has: value, mask)");
  }
}

TEST_F(BuildErrors, DeviceWithoutInserterAndDuplicateDeviceNames) {
  cloud.add_devices(camera);
  EXPECT_EQ(build_error(), "device 'camera' has no inserter registered");

  SensorCloud twice(64, 0.05, Origin::center());
  Device a("cam", xyz_fields()), b("cam", xyz_fields());
  a.register_inserter<PointsInserter>();
  b.register_inserter<PointsInserter>();
  twice.add_devices(a, b).register_aggregator<Mean>({"x", "y", "z"});
  EXPECT_THAT([&] { twice.build_pipeline(); },
              ::testing::ThrowsMessage<BuildError>(HasSubstr("two devices are named 'cam'")));
}

TEST_F(BuildErrors, AValidPipelineBuildsAndSingleWritersGetAnImplicitLatest) {
  camera.register_inserter<PointsInserter>();
  cloud.add_devices(camera).register_processor(test::Scale{.in = "z", .out = "z2"});
  cloud.build_pipeline();
  const FieldInfo* z = cloud.pipeline().field("z");
  ASSERT_NE(z, nullptr);
  EXPECT_EQ(z->aggregator, "latest (implicit)");
  EXPECT_EQ(cloud.pipeline().field("z2")->type, FieldType::f32);
}

TEST(Grid, RejectsBadConfigurations) {
  EXPECT_THROW(Grid(GridConfig{7, 0.1, Origin::center()}), std::invalid_argument);
  EXPECT_THROW(Grid(GridConfig{4097, 0.1, Origin::center()}), std::invalid_argument);
  EXPECT_THROW(Grid(GridConfig{64, 0.0, Origin::center()}), std::invalid_argument);
  EXPECT_THROW(Grid(GridConfig{64, std::nan(""), Origin::center()}), std::invalid_argument);
  EXPECT_NO_THROW(Grid(GridConfig{8, 0.1, Origin::corner()}));
  EXPECT_NO_THROW(Grid(GridConfig{4096, 0.01, Origin::center()}));
}

}  // namespace
}  // namespace sc
