#pragma once
// From a depth image back to 3-D points in the sensor (optical) frame.

#include <vector>

#include "sensorclouds/sim/depth_image.hpp"
#include "sensorclouds/sim/points.hpp"

namespace sc::sim {

// Inverse pinhole projection of every valid pixel, in raster order:
// x = (u - cx) z / fx, y = (v - cy) z / fy, z = depth (optical frame: x right, y down, z forward).
// Replaces the contents of out_sensor.
void back_project(const DepthImage& image, const PinholeIntrinsics& intrinsics,
                  PointsSoA& out_sensor);

// As above, and also out_labels[i] = the label of the pixel point i came from.
void back_project(const DepthImage& image, const PinholeIntrinsics& intrinsics,
                  PointsSoA& out_sensor, std::vector<Label>& out_labels);

}  // namespace sc::sim
