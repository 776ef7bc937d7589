#include "sensorclouds/sim/props.hpp"

namespace sc::sim {
namespace {

Shape rectangle(const Eigen::Vector3d& centre, const Eigen::Vector3d& axis_u,
                const Eigen::Vector3d& axis_v, double half_u_m, double half_v_m, Label label) {
  return {Rectangle{centre, axis_u, axis_v, half_u_m, half_v_m}, label};
}

// Box given by its centre and half extents in the object frame T_world_object.
Shape box_in(const Eigen::Isometry3d& T_world_object, const Eigen::Vector3d& centre_object,
             const Eigen::Vector3d& half_extents_m, Label label) {
  Box box;
  box.T_world_box = T_world_object * Eigen::Translation3d(centre_object);
  box.half_extents_m = half_extents_m;
  return {box, label};
}

Shape capsule_in(const Eigen::Isometry3d& T_world_object, const Eigen::Vector3d& a_object,
                 const Eigen::Vector3d& b_object, double radius_m, Label label) {
  return {Capsule{T_world_object * a_object, T_world_object * b_object, radius_m}, label};
}

Shape sphere_in(const Eigen::Isometry3d& T_world_object, const Eigen::Vector3d& centre_object,
                double radius_m, Label label) {
  return {Sphere{T_world_object * centre_object, radius_m}, label};
}

}  // namespace

std::vector<Shape> make_cell(const CellSpec& spec) {
  const double hx = spec.half_x_m;
  const double hy = spec.half_y_m;
  const double hz = 0.5 * spec.height_m;
  const Eigen::Vector3d ex = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d ey = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d ez = Eigen::Vector3d::UnitZ();
  // Axis pairs are ordered so that normal = u x v points into the room.
  return {
      rectangle({0, 0, 0}, ex, ey, hx, hy, Label::floor),
      rectangle({0, 0, spec.height_m}, ey, ex, hy, hx, Label::ceiling),
      rectangle({hx, 0, hz}, ez, ey, hz, hy, Label::wall),   // normal -x
      rectangle({-hx, 0, hz}, ey, ez, hy, hz, Label::wall),  // normal +x
      rectangle({0, hy, hz}, ex, ez, hx, hz, Label::wall),   // normal -y
      rectangle({0, -hy, hz}, ez, ex, hz, hx, Label::wall),  // normal +y
  };
}

std::vector<Shape> make_table(const Eigen::Isometry3d& T_world_table, const TableSpec& spec) {
  const double top_z = spec.height_m - 0.5 * spec.top_thickness_m;
  const double leg_top_m = spec.height_m - spec.top_thickness_m;
  const double leg_half = 0.5 * spec.leg_width_m;
  const double leg_x = 0.5 * spec.length_m - spec.leg_inset_m - leg_half;
  const double leg_y = 0.5 * spec.width_m - spec.leg_inset_m - leg_half;
  std::vector<Shape> shapes;
  shapes.push_back(box_in(T_world_table, {0, 0, top_z},
                          {0.5 * spec.length_m, 0.5 * spec.width_m, 0.5 * spec.top_thickness_m},
                          Label::table));
  for (const double sx : {-1.0, 1.0}) {
    for (const double sy : {-1.0, 1.0}) {
      shapes.push_back(box_in(T_world_table, {sx * leg_x, sy * leg_y, 0.5 * leg_top_m},
                              {leg_half, leg_half, 0.5 * leg_top_m}, Label::table));
    }
  }
  return shapes;
}

std::vector<Shape> make_standing_person(const Eigen::Isometry3d& T_world_person,
                                        const PersonSpec& spec) {
  // Dimensions below are for a 1.75 m person and scale linearly with height.
  const double s = spec.height_m / 1.75;
  // The explicit return type matters: `auto` would return an Eigen expression that refers to a
  // destroyed temporary.
  const auto p = [s](double x, double y, double z) -> Eigen::Vector3d {
    return Eigen::Vector3d(x, y, z) * s;
  };
  const Eigen::Isometry3d& T = T_world_person;
  constexpr Label kL = Label::person;
  std::vector<Shape> shapes;
  for (const double side : {-1.0, 1.0}) {  // right (-y) then left (+y)
    const double y_hip = 0.09 * side;
    shapes.push_back(capsule_in(T, p(0.0, y_hip, 0.07), p(0.0, y_hip, 0.90), 0.07 * s, kL));
    shapes.push_back(capsule_in(T, p(-0.03, y_hip, 0.04), p(0.16, y_hip, 0.04), 0.04 * s, kL));
    const double y_torso = 0.07 * side;  // two side-by-side capsules: ~0.40 m wide, 0.26 m deep
    shapes.push_back(capsule_in(T, p(0.0, y_torso, 1.00), p(0.0, y_torso, 1.31), 0.13 * s, kL));
    const double y_arm = 0.23 * side;
    shapes.push_back(
        capsule_in(T, p(0.0, y_arm, 1.40), p(0.0, y_arm + 0.01 * side, 1.10), 0.045 * s, kL));
    shapes.push_back(capsule_in(T, p(0.0, y_arm + 0.01 * side, 1.10),
                                p(0.06, y_arm + 0.02 * side, 0.85), 0.04 * s, kL));
    shapes.push_back(sphere_in(T, p(0.07, y_arm + 0.02 * side, 0.78), 0.045 * s, kL));
  }
  shapes.push_back(capsule_in(T, p(0.0, 0.0, 1.44), p(0.0, 0.0, 1.55), 0.05 * s, kL));  // neck
  shapes.push_back(sphere_in(T, p(0.0, 0.0, 1.64), 0.11 * s, kL));  // head, top at 1.75
  return shapes;
}

}  // namespace sc::sim
