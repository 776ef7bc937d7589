// Point clouds of the simulated cell for registration: the RGB-D camera's valid pixels in its
// optical frame, a world made of the camera's frame at its true pose and the laser's scan, and
// the random directions that registration starts are perturbed along.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <random>
#include <vector>

#include "sensorclouds/sim/cell.hpp"

namespace sc::sim {

/// The RGB-D camera's valid pixels at time t (noise drawn from seed), in its optical frame.
std::vector<Eigen::Vector3f> camera_points(const RobotCell& cell, double t, std::uint64_t seed);

/// The camera's frame at t = 0 (seed 1) at its true pose and the laser's scan at t = 0 (seed 2),
/// in the world frame: the points a scan's world holds before they are thinned.
std::vector<Eigen::Vector3f> start_world_points(const RobotCell& cell);

/// A random unit vector (a direction to perturb a pose along), uniform over the sphere.
Eigen::Vector3d random_unit(std::mt19937_64& rng);

}  // namespace sc::sim
