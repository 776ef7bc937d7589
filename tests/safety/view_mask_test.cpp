// The masked-sensor rule against an analytic scene: a camera 2 m above a floor of world voxels,
// looking straight down, so that the floor fills its whole image at depth 2 m.
#include "sensorclouds/safety/view_mask.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace sc::safety {
namespace {

class ViewMaskFloor : public ::testing::Test {
 protected:
  ViewMaskFloor() : grid_(config()) {
    // Every voxel of the layer whose centre is nearest z = 0 (the grid is centred on 0).
    const int n = grid_.n();
    const int k = n / 2 - 1;
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) floor_.push_back({x, y, k});
    floor_z_ = grid_.center_of({0, 0, k}).z();
    T_world_camera_.setIdentity();
    T_world_camera_.translation() = Eigen::Vector3d(0.0, 0.0, floor_z_ + 2.0);
    // Optical z along world -z: half a turn about x.
    T_world_camera_.linear() = Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()).toRotationMatrix();
    k_ = {64, 48, 40.0, 40.0, 31.5, 23.5};  // 77 x 62 degrees: 3.2 x 2.4 m of floor at 2 m
  }
  static GridConfig config() {
    GridConfig c;
    c.voxels_per_axis = 256;  // 6.4 m: the floor fills the view
    c.resolution_m = 0.025;
    return c;
  }
  std::vector<float> image(float depth) const {
    return std::vector<float>(k_.pixel_count(), depth);
  }
  // Sets depth over the central fraction `area` of the image (a rectangle of the image's shape).
  void cover(std::vector<float>& img, double area, float depth) const {
    const double side = std::sqrt(area);
    const auto w0 = static_cast<std::uint32_t>(std::lround(0.5 * (1.0 - side) * k_.width));
    const auto h0 = static_cast<std::uint32_t>(std::lround(0.5 * (1.0 - side) * k_.height));
    for (std::uint32_t v = h0; v < k_.height - h0; ++v)
      for (std::uint32_t u = w0; u < k_.width - w0; ++u) img[v * k_.width + u] = depth;
  }

  Grid grid_;
  std::vector<VoxelIndex> floor_;
  double floor_z_ = 0.0;
  Eigen::Isometry3d T_world_camera_;
  PinholeIntrinsics k_;
};

TEST_F(ViewMaskFloor, TheWorldFillsTheViewAndAClearImageIsNotMasked) {
  const ViewMask mask(k_, T_world_camera_, grid_, floor_);
  // Every sample sees the floor: 16 x 12 samples at a 4 px step.
  EXPECT_EQ(mask.expected_samples(), 16u * 12u);
  const std::vector<float> clear = image(2.0f);
  EXPECT_EQ(mask.masked_fraction(clear, k_.width, k_.height), 0.0);
  // Noise and a few dropouts stay far below the limit.
  std::vector<float> dropouts = clear;
  for (std::size_t i = 0; i < dropouts.size(); i += 37) dropouts[i] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_LT(mask.masked_fraction(dropouts, k_.width, k_.height), 0.1);
  EXPECT_FALSE(mask.masked(dropouts, k_.width, k_.height));
}

TEST_F(ViewMaskFloor, ASheetOverTheLensIsMaskedAPersonIsNot) {
  const ViewMask mask(k_, T_world_camera_, grid_, floor_);
  // 80 % of the image at 0.4 m: about 80 % of the samples (the rectangle's edges fall between
  // samples), above the 60 % limit.
  std::vector<float> sheet = image(2.0f);
  cover(sheet, 0.8, 0.4f);
  EXPECT_NEAR(mask.masked_fraction(sheet, k_.width, k_.height), 0.8, 0.06);
  EXPECT_TRUE(mask.masked(sheet, k_.width, k_.height));
  // The same sheet too near to measure (no depth at all) is as masked.
  std::vector<float> blind = image(2.0f);
  cover(blind, 0.8, std::numeric_limits<float>::quiet_NaN());
  EXPECT_TRUE(mask.masked(blind, k_.width, k_.height));
  // A person 0.9 m below the lens over 25 % of the image: nearer than half the floor's depth
  // there, but over too little of the view.
  std::vector<float> person = image(2.0f);
  cover(person, 0.25, 0.9f);
  EXPECT_NEAR(mask.masked_fraction(person, k_.width, k_.height), 0.25, 0.06);
  EXPECT_FALSE(mask.masked(person, k_.width, k_.height));
  // Something over the whole view but only a little nearer (1.2 m of 2 m) is not a mask.
  EXPECT_EQ(mask.masked_fraction(image(1.2f), k_.width, k_.height), 0.0);
}

TEST_F(ViewMaskFloor, AnImageOfAnotherSizeOrNoWorldIsDefined) {
  const ViewMask mask(k_, T_world_camera_, grid_, floor_);
  const std::vector<float> small(32 * 24, 2.0f);
  EXPECT_EQ(mask.masked_fraction(small, 32, 24), 1.0);  // doubt: masked
  // A camera that sees none of the world (looking up) has nothing to compare: never masked.
  Eigen::Isometry3d up = T_world_camera_;
  up.linear().setIdentity();
  const ViewMask blind_to_world(k_, up, grid_, floor_);
  EXPECT_EQ(blind_to_world.expected_samples(), 0u);
  EXPECT_FALSE(blind_to_world.masked(image(0.4f), k_.width, k_.height));
}

// What the camera shows of one world point, against the scene's geometry: a point 0.5 m above
// the floor, on the axis, is seen over a clear floor; hidden behind a box top at 1 m (whose
// position the view reports); in the world's view either way; a dropped pixel does not hide
// it; a point below the floor is out of the world's view; one beside the image is not in it.
TEST_F(ViewMaskFloor, APointIsSeenHiddenOrOutOfView) {
  const ViewMask mask(k_, T_world_camera_, grid_, floor_);
  const Eigen::Vector3d above(0.0, 0.0, floor_z_ + 0.5);  // 1.5 m from the camera
  std::vector<float> img = image(2.0f);
  ViewMask::PointView v = mask.view_of(above, img, k_.width, k_.height, 0.05);
  EXPECT_TRUE(v.in_image);
  EXPECT_TRUE(v.seen_now);
  EXPECT_TRUE(v.seen_in_world);
  EXPECT_FALSE(v.hidden_by_valid);

  img[23 * k_.width + 31] = std::numeric_limits<float>::quiet_NaN();  // the point's own pixel
  EXPECT_TRUE(mask.view_of(above, img, k_.width, k_.height, 0.05).seen_now);

  cover(img, 0.25, 1.0f);  // a box top 1 m below the camera over the middle of the view
  v = mask.view_of(above, img, k_.width, k_.height, 0.05);
  EXPECT_TRUE(v.in_image);
  EXPECT_FALSE(v.seen_now);
  EXPECT_TRUE(v.seen_in_world);
  ASSERT_TRUE(v.hidden_by_valid);
  EXPECT_NEAR(v.hidden_by_world_m.z(), floor_z_ + 1.0, 1e-6);
  EXPECT_LT(v.hidden_by_world_m.head<2>().norm(), 4.0 * 2.0 / 40.0 * 1.0 + 1e-6);  // a sample away
  // Within the slack of the box top: seen.
  EXPECT_TRUE(mask.view_of({0.0, 0.0, floor_z_ + 1.03}, img, k_.width, k_.height, 0.05).seen_now);

  std::vector<float> none(k_.pixel_count(), std::numeric_limits<float>::quiet_NaN());
  v = mask.view_of(above, none, k_.width, k_.height, 0.05);
  EXPECT_FALSE(v.seen_now);
  EXPECT_FALSE(v.hidden_by_valid) << "no depth says nothing of what is in front";

  v = mask.view_of({0.0, 0.0, floor_z_ - 0.5}, img, k_.width, k_.height, 0.05);
  EXPECT_FALSE(v.seen_in_world) << "below the floor";
  EXPECT_FALSE(mask.view_of({3.0, 0.0, floor_z_ + 0.5}, img, k_.width, k_.height, 0.05).in_image);
}

}  // namespace
}  // namespace sc::safety
