#pragma once
// Reusable scene furniture built from primitives: a closed room, a table, a standing person.
//
// Each builder returns shapes in the world frame, given the pose of the object's own frame, so the
// same object can be placed (or moved between frames with Scene::set) anywhere.

#include <Eigen/Geometry>
#include <vector>

#include "sensorclouds/sim/shapes.hpp"

namespace sc::sim {

// A room spanning x in [-half_x_m, half_x_m], y in [-half_y_m, half_y_m], z in [0, height_m]:
// floor, four walls and a ceiling, all rectangles with normals facing inwards, so every ray from
// inside hits something.
struct CellSpec {
  double half_x_m = 3.0;
  double half_y_m = 3.0;
  double height_m = 3.0;
};
std::vector<Shape> make_cell(const CellSpec& spec);

// Table frame: origin on the floor under the centre of the top, x along the length, z up.
struct TableSpec {
  double length_m = 1.2;
  double width_m = 0.8;
  double height_m = 0.75;  // floor to top surface
  double top_thickness_m = 0.04;
  double leg_width_m = 0.06;
  double leg_inset_m = 0.05;  // leg outer faces this far in from the top's edges
};
std::vector<Shape> make_table(const Eigen::Isometry3d& T_world_table, const TableSpec& spec);

// Person frame: origin on the floor between the feet, x forward (the way they face), y to their
// left, z up. Capsules and spheres with proportions from segment-length tables (Drillis &
// Contini 1966, as fractions of height: hip 0.53, shoulder 0.82, chin 0.87), scaled to height_m.
struct PersonSpec {
  double height_m = 1.75;
};
std::vector<Shape> make_standing_person(const Eigen::Isometry3d& T_world_person,
                                        const PersonSpec& spec);

}  // namespace sc::sim
