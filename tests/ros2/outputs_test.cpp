// An application's DDS outputs, read back by a reader on another participant: the voxel cloud
// is the model after its cycle (every active voxel's centre and every scalar field's value, as
// the pipeline holds them), the ROI cloud the voxels a safety sensor's deviation marks, the
// safety state the monitor's, cycle for cycle.
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <map>
#include <mutex>
#include <thread>

#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/cycle_report.hpp"
#include "sensorclouds/app/embedded_cell.hpp"
#include "sensorclouds/app/ros2_outputs.hpp"
#include "sensorclouds/app/runner.hpp"
#include "sensorclouds/ros2/cdr.hpp"
#include "sensorclouds/ros2/point_cloud2.hpp"
#include "tests/ros2/ros2_test_support.hpp"

namespace sc::app {
namespace {

using namespace std::chrono_literals;

// A field's value at a voxel as the pipeline holds it, as bytes.
bool model_bytes(const Pipeline& p, const std::string& name, FieldType t, VoxelIndex v,
                 std::byte* out) {
  const auto put = [&](auto x) {
    if (!x) return false;
    std::memcpy(out, &*x, sizeof(*x));
    return true;
  };
  switch (t) {
    case FieldType::f32:
      return put(p.value<float>(name, v));
    case FieldType::f64:
      return put(p.value<double>(name, v));
    case FieldType::i32:
      return put(p.value<std::int32_t>(name, v));
    case FieldType::u8:
      return put(p.value<std::uint8_t>(name, v));
    case FieldType::u16:
      return put(p.value<std::uint16_t>(name, v));
    case FieldType::u32:
      return put(p.value<std::uint32_t>(name, v));
    case FieldType::vec3f:
      return false;
  }
  return false;
}

// Runs `cycles` stepped cycles of the application, each cycle's messages sent before the next.
void run_cycles(Application& app, Ros2Outputs& outputs, std::uint64_t cycles) {
  RunOptions r;
  r.stepped = true;
  r.max_cycles = cycles;
  std::uint64_t sent = 0;
  r.on_cycle = [&](const Application& a, const CycleReport& report) {
    outputs.on_cycle(a, report);
    test::eventually([&] { return outputs.stats().states > sent; });
    sent = outputs.stats().states;
  };
  run(app, r);
}

// The active voxels some safety sensor's ROI field marks, counted one by one.
std::uint32_t deviating_by_brute_force(const Application& app) {
  const Pipeline& pl = app.pipeline();
  std::uint32_t roi = 0;
  pl.for_each_active([&](VoxelIndex v) {
    bool any = false;
    for (const safety::MonitorSensor& s : app.monitor()->sensors())
      any = any || pl.value<std::uint8_t>(s.roi_field, v).value_or(0) != 0;
    roi += any ? 1 : 0;
  });
  return roi;
}

TEST(Ros2Outputs, TheVoxelCloudIsTheModelAndTheStateIsTheMonitors) {
  LoadOptions l;
  const auto app =
      Application::load_text(std::string(embedded_monitor_yaml()), "monitor.yaml", ".", l);
  ros2::Participant ours({test::test_domain(), {}});
  ros2::Participant theirs({test::test_domain(), {}});
  std::mutex mutex;
  std::map<std::uint64_t, std::vector<std::byte>> clouds;  // by stamp in ns: the raw message
  std::vector<std::pair<double, std::uint8_t>> states;
  std::string last_reason;
  std::uint32_t last_deviating = 0;
  ros2::Reader<ros2::PointCloud2> voxels(
      theirs, "/sensorclouds/voxels", ros2::sensor_data_qos(),  // as offered: best effort
      [&](const ros2::PointCloud2& m, double) {
        std::lock_guard lock(mutex);
        clouds[static_cast<std::uint64_t>(m.header.stamp.sec) * 1000000000ull +
               m.header.stamp.nanosec] = ros2::encode(m);
      });
  ros2::Reader<ros2::SafetyState> safety(
      theirs, "/sensorclouds/safety", ros2::default_qos(), [&](const ros2::SafetyState& m, double) {
        std::lock_guard lock(mutex);
        states.emplace_back(ros2::seconds(m.header.stamp), m.state);
        last_reason = m.reason != nullptr ? m.reason : "";
        last_deviating = m.deviating_voxels;
      });
  Ros2OutputOptions o;
  o.cloud_rate_hz = 1000.0;  // every cycle
  o.epoch_s = 1000.0;
  Ros2Outputs outputs(*app, ours, o);
  // Let discovery finish (sensor-data QoS: what goes out before it is not kept).
  ASSERT_TRUE(test::eventually([&] { return voxels.matched() > 0 && safety.matched() > 0; }));
  std::this_thread::sleep_for(300ms);
  run_cycles(*app, outputs, 12);
  ASSERT_EQ(outputs.stats().skipped, 0u);
  ASSERT_TRUE(test::eventually([&] {
    std::lock_guard lock(mutex);
    return states.size() == 12u && clouds.size() == 12u;
  }));
  // The last cloud against the model as the pipeline holds it now.
  std::vector<std::byte> last;
  {
    std::lock_guard lock(mutex);
    last = clouds.rbegin()->second;
    EXPECT_NEAR(states.back().first, 1000.0 + 11.0 / 30.0, 1e-6);
    EXPECT_EQ(states.back().second, static_cast<std::uint8_t>(app->monitor()->state()));
    EXPECT_EQ(last_reason, app->monitor()->verdict().reason);
  }
  // The deviating voxels: every active voxel some ROI field marks, counted by brute force.
  {
    const std::uint32_t roi = deviating_by_brute_force(*app);
    std::lock_guard lock(mutex);
    EXPECT_GT(roi, 0u);  // no static world given: every voxel with points deviates
    EXPECT_EQ(last_deviating, roi);
  }
  ros2::Owned<ros2::PointCloud2> cloud;
  cloud.decode(last);
  const ros2::CloudLayout layout = ros2::check_layout(*cloud);
  const Pipeline& p = app->pipeline();
  ASSERT_EQ(layout.points(), p.active_voxels());
  ASSERT_GT(layout.points(), 1000u);
  std::vector<FieldDecl> want = {
      {"x", FieldType::f32}, {"y", FieldType::f32}, {"z", FieldType::f32}};
  for (const std::string& f : outputs.fields()) want.push_back({f, p.field(f)->type});
  EXPECT_THAT(outputs.fields(), ::testing::Contains("temperature"));
  OwnedFrame f;
  ros2::to_frame(*cloud, layout, want, f);
  // Every voxel: its centre, and each field's value bit for bit.
  const Grid& grid = p.grid();
  std::size_t checked = 0;
  for (std::size_t i = 0; i < f.count(); ++i) {
    const Eigen::Vector3f c(f.column<float>("x")[i], f.column<float>("y")[i],
                            f.column<float>("z")[i]);
    VoxelIndex v;
    ASSERT_TRUE(grid.voxel_of(c, v));
    const Eigen::Vector3d centre = grid.center_of(v);
    ASSERT_LT((centre - c.cast<double>()).norm(), 1e-5);
    for (std::size_t k = 3; k < want.size(); ++k) {
      const FieldInfo* fi = p.field(want[k].name);
      const std::size_t bytes = size_of(fi->type);
      std::array<std::byte, 8> model{};
      ASSERT_TRUE(model_bytes(p, want[k].name, fi->type, v, model.data())) << want[k].name;
      ASSERT_EQ(std::memcmp(f.data(want[k].name) + i * bytes, model.data(), bytes), 0)
          << want[k].name << " at voxel " << i;
      ++checked;
    }
  }
  EXPECT_GT(checked, 1000u);
}

// Between clouds (here one a second) the state still counts every deviating voxel.
TEST(Ros2Outputs, EveryStateCountsTheDeviatingVoxels) {
  const auto app = Application::load_text(std::string(embedded_monitor_yaml()), "monitor.yaml", ".",
                                          LoadOptions{});
  ros2::Participant ours({test::test_domain(), {}});
  ros2::Participant theirs({test::test_domain(), {}});
  std::mutex mutex;
  std::vector<std::uint32_t> deviating;
  ros2::Reader<ros2::SafetyState> safety(theirs, "/sensorclouds/safety", ros2::default_qos(),
                                         [&](const ros2::SafetyState& m, double) {
                                           std::lock_guard lock(mutex);
                                           deviating.push_back(m.deviating_voxels);
                                         });
  Ros2OutputOptions o;
  o.cloud_rate_hz = 1.0;
  Ros2Outputs outputs(*app, ours, o);
  ASSERT_TRUE(test::eventually([&] { return safety.matched() > 0; }));
  run_cycles(*app, outputs, 6);
  EXPECT_EQ(outputs.stats().clouds, 1u);
  ASSERT_TRUE(test::eventually([&] {
    std::lock_guard lock(mutex);
    return deviating.size() == 6u;
  }));
  const std::uint32_t roi = deviating_by_brute_force(*app);
  std::lock_guard lock(mutex);
  EXPECT_GT(roi, 0u);
  EXPECT_EQ(deviating.back(), roi);  // the sixth cycle's, with no cloud
}

}  // namespace
}  // namespace sc::app
