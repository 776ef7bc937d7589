#include "sensorclouds/safety/detection_capability.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

namespace sc::safety {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

TEST(DetectionCapability, TheThesisKinectOneGivesAboutAHundredPointsPerSquareDecimetreAt3_7m) {
  // Kinect One depth: 512 x 424, 70.6 x 60 degrees. Eq. 3.1 by hand: 217,088 px over
  // 4 * 3.7^2 * tan(35.3 deg) * tan(30 deg) = 22.37 m^2 -> 9,703 points/m^2 = 97 per dm^2.
  const double d = camera_point_density_per_m2(512.0 * 424.0, 70.6 * kDeg, 60.0 * kDeg, 3.7);
  EXPECT_NEAR(d / 100.0, 97.0, 0.5);
  const CameraGeometry kinect{512, 424, 70.6 * kDeg, 60.0 * kDeg};
  EXPECT_NEAR(camera_points_on_object(kinect, 0.2, 0.1, 3.7), d * 0.01, 1e-9);
  // Points fall with the square of the distance.
  EXPECT_NEAR(camera_points_on_object(kinect, 0.07, 0.1, 1.85),
              4.0 * camera_points_on_object(kinect, 0.07, 0.1, 3.7), 1e-9);
}

TEST(DetectionCapability, ALaserScannerPutsWidthOverArcBeamsOnAnObject) {
  // 0.5 degree beams on a 70 mm leg at 2 m: 0.07 / (2 * 0.008727) = 4.01 beams.
  EXPECT_NEAR(laser_points_on_object(0.5 * kDeg, 0.07, 0.1, 2.0), 4.0107, 1e-3);
  EXPECT_EQ(min_points_for(4.0107, 0.5, 2), 2u);
  EXPECT_EQ(min_points_for(200.0, 0.5, 3), 100u);
  EXPECT_EQ(min_points_for(0.0, 0.5, 3), 3u);
  EXPECT_EQ(min_points_for(std::nan(""), 0.5, 3), 3u);
}

}  // namespace
}  // namespace sc::safety
