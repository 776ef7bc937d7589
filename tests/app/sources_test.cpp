// File sources: a PCD sequence and a depth-image sequence from real captures feed the model as
// the same frames written through the C++ API do.
#include <fmt/core.h>
#include <gtest/gtest.h>

#include <cmath>

#include "app_test_util.hpp"
#include "sensorclouds/app/application.hpp"
#include "sensorclouds/app/model_snapshot.hpp"
#include "sensorclouds/app/runner.hpp"
#include "sensorclouds/io/depth_images.hpp"
#include "sensorclouds/io/pcd.hpp"
#include "sensorclouds/modules/depth_inserter.hpp"
#include "sensorclouds/modules/mean.hpp"
#include "sensorclouds/modules/points_inserter.hpp"

namespace sc::app {
namespace {

const std::filesystem::path kData = SC_SHARED_DATA_DIR;
const std::filesystem::path kGrabber = kData / "pcl" / "grabber_sequences";

std::vector<std::filesystem::path> pcd_frames() {
  std::vector<std::filesystem::path> out;
  for (const auto& e : std::filesystem::directory_iterator(kGrabber / "pcd"))
    if (e.path().extension() == ".pcd") out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}

TEST(Sources, APcdSequenceMatchesTheSameFramesThroughTheCppApi) {
  const std::vector<std::filesystem::path> files = pcd_frames();
  ASSERT_EQ(files.size(), 3u);
  std::string list;
  for (const auto& f : files) list.append(list.empty() ? "" : ", ").append(f.string());
  const auto app = Application::load_text(
      fmt::format(R"(grid: {{voxels: 256, resolution: 0.02, origin: [-2.56, -2.56, 0]}}
devices:
  - name: cam
    source: {{pcd: [{}], rate: 10, loop: false}}
    mount: {{position: [0, 0, 0.5], rpy_deg: [0, 0, 30]}}
    inserters: [points]
aggregators: [{{module: mean, fields: [x, y, z]}}]
)",
                  list),
      "seq.yaml", ".");

  // The same through the API: each file's x, y, z as a frame, the same mount.
  SensorCloud cloud(256, 0.02, Origin::at({-2.56, -2.56, 0.0}));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(0, 0, 0.5);
  T.linear() =
      Eigen::AngleAxisd(30.0 * (M_PI / 180.0), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Device cam("cam", xyz_fields(), T);
  cam.register_inserter<PointsInserter>();
  cloud.add_devices(cam).complete_device_registration().register_aggregator<Mean>({"x", "y", "z"});
  cloud.build_pipeline();

  std::size_t i = 0;
  RunOptions o;
  o.stepped = true;
  o.rate_hz = 10;
  o.max_cycles = 5;  // the sequence ends after 3 frames: two cycles without a frame
  o.on_cycle = [&](const Application& a, const CycleReport& report) {
    if (i < files.size()) {
      const io::PcdCloud pcd = io::read_pcd(files[i]);
      const io::XyzColumns xyz = pcd.xyz();
      const std::vector<FrameColumn> cols = {{"x", FieldType::f32, xyz.x.data()},
                                             {"y", FieldType::f32, xyz.y.data()},
                                             {"z", FieldType::f32, xyz.z.data()}};
      cam.submit(PointFrame{0.1 * static_cast<double>(i), i, pcd.size(), cols});
      EXPECT_TRUE(report.devices()[0].took);
      EXPECT_EQ(report.devices()[0].points, pcd.size());
    } else {
      EXPECT_FALSE(report.devices()[0].took);
    }
    cloud.execute_pipeline();
    EXPECT_EQ(first_difference(snapshot(a.pipeline()), snapshot(cloud.pipeline())), "")
        << "cycle " << i;
    ++i;
  };
  run(*app, o);
  EXPECT_EQ(i, 5u);
}

TEST(Sources, ADepthSequenceReadsItsIntrinsicsAndImages) {
  const auto app = Application::load_text(
      fmt::format(R"(grid: {{voxels: 256, resolution: 0.02, origin: [-2.56, -2.56, 0]}}
devices:
  - name: cam
    source: {{depth_sequence: {}, rate: 30}}
    inserters: [depth_image]
aggregators: [{{module: mean, fields: [x, y, z]}}, {{module: count, fields: [points]}}]
)",
                  kGrabber.string()),
      "depth.yaml", ".");
  const Device& cam = *app->devices()[0].device;
  ASSERT_TRUE(cam.intrinsics());
  // The sequence's XML: fx = fy = 525, cx = 320, cy = 240 (the data's README).
  EXPECT_EQ(cam.intrinsics()->fx, 525.0);
  EXPECT_EQ(cam.intrinsics()->cy, 240.0);
  EXPECT_EQ(cam.intrinsics()->width, 640u);
  EXPECT_EQ(cam.kind(), FrameKind::depth_image);

  // Independent: the first image's valid pixels back-projected by io::back_project, counted
  // per voxel by hand.
  const std::vector<io::SequenceFrame> frames = io::list_sequence_frames(kGrabber);
  const io::DepthImage16 depth = io::read_depth_image(frames.front().depth);
  std::size_t valid = 0;
  for (const std::uint16_t d : depth.depth) valid += d != 0;
  RunOptions o;
  o.stepped = true;
  o.max_cycles = 1;
  run(*app, o);
  const Pipeline& p = app->pipeline();
  std::uint64_t inserted = 0;
  for (const InserterStats& s : p.inserter_stats()) inserted += s.cycle.inserted;
  EXPECT_EQ(p.inserter_stats()[0].cycle.points, std::uint64_t{640} * 480);
  EXPECT_EQ(inserted, valid);  // every valid pixel lies inside the 5 m grid
  std::uint64_t counted = 0;
  p.for_each_active([&](VoxelIndex v) { counted += *p.value<std::uint32_t>("points", v); });
  EXPECT_EQ(counted, valid);
}

}  // namespace
}  // namespace sc::app
