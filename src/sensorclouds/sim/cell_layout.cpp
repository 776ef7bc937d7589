#include "sensorclouds/sim/cell_layout.hpp"

#include <numbers>

#include "sensorclouds/sim/props.hpp"

namespace sc::sim {
namespace {

using Rgb = std::array<float, 3>;
constexpr Rgb kFloorRgb = {0.45f, 0.45f, 0.48f};
constexpr Rgb kWallRgb = {0.85f, 0.84f, 0.80f};
constexpr Rgb kPedestalRgb = {0.30f, 0.30f, 0.32f};
constexpr Rgb kTableTopRgb = {0.62f, 0.47f, 0.32f};
constexpr Rgb kTableLegRgb = {0.35f, 0.35f, 0.37f};
constexpr Rgb kPalletRgb = {0.76f, 0.62f, 0.42f};
constexpr Rgb kCartonRgb = {0.72f, 0.56f, 0.36f};

}  // namespace

CellLayout make_cell_layout() {
  CellLayout cell;
  const double h = cell.half_size_m;
  const double hz = 0.5 * cell.wall_height_m;
  const Door& door = cell.door;
  const Eigen::Vector3d ex = Eigen::Vector3d::UnitX();
  const Eigen::Vector3d ey = Eigen::Vector3d::UnitY();
  const Eigen::Vector3d ez = Eigen::Vector3d::UnitZ();
  const auto add = [&cell](Shape shape, float temperature_c, const Rgb& rgb) {
    cell.shapes.push_back(std::move(shape));
    cell.surfaces.push_back({temperature_c, rgb});
  };
  const auto rect = [](const Eigen::Vector3d& centre, const Eigen::Vector3d& u,
                       const Eigen::Vector3d& v, double half_u, double half_v, Label label) {
    return Shape{Rectangle{centre, u, v, half_u, half_v}, label};
  };
  // Axis pairs are ordered so that normal = u x v points into the room (as props.hpp's cell).
  add(rect({0, 0, 0}, ex, ey, h, h, Label::floor), 21.6f, kFloorRgb);
  add(rect({h, 0, hz}, ez, ey, hz, h, Label::wall), 22.1f, kWallRgb);   // x = +3
  add(rect({-h, 0, hz}, ey, ez, h, hz, Label::wall), 21.8f, kWallRgb);  // x = -3
  add(rect({0, h, hz}, ex, ez, h, hz, Label::wall), 22.3f, kWallRgb);   // y = +3
  // The wall y = -3 in three pieces around the door: beside it on either side, and above it.
  const double y = door.wall_y_m;
  const double left_half = 0.5 * (door.x_min_m + h);
  const double right_half = 0.5 * (h - door.x_max_m);
  const double door_half = 0.5 * (door.x_max_m - door.x_min_m);
  const double lintel_half = 0.5 * (cell.wall_height_m - door.height_m);
  add(rect({-h + left_half, y, hz}, ez, ex, hz, left_half, Label::wall), 21.9f, kWallRgb);
  add(rect({h - right_half, y, hz}, ez, ex, hz, right_half, Label::wall), 21.9f, kWallRgb);
  add(rect({door.x_min_m + door_half, y, door.height_m + lintel_half}, ez, ex, lintel_half,
           door_half, Label::wall),
      22.0f, kWallRgb);

  const double p = cell.pedestal_half_width_m;
  add({make_aabb_box({-p, -p, 0.0}, {p, p, cell.pedestal_height_m}), Label::other}, 23.0f,
      kPedestalRgb);

  // Table 1.2 x 0.8 m, 0.75 m high, long side along y: x in [0.35, 1.15], y in [-0.85, 0.35].
  Eigen::Isometry3d T_world_table = Eigen::Isometry3d::Identity();
  T_world_table.translation() = Eigen::Vector3d(0.75, -0.25, 0.0);
  T_world_table.linear() =
      Eigen::AngleAxisd(std::numbers::pi / 2.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const std::vector<Shape> table = make_table(T_world_table, TableSpec{});
  for (std::size_t i = 0; i < table.size(); ++i) {
    add(table[i], i == 0 ? 22.4f : 22.2f, i == 0 ? kTableTopRgb : kTableLegRgb);
  }

  // A Euro pallet (1.2 x 0.8 x 0.144 m) with three cartons, each inset from the pallet's edges.
  constexpr double kPalletTop = 0.144;
  add({make_aabb_box({-0.7, 0.5, 0.0}, {0.5, 1.3, kPalletTop}), Label::other}, 21.7f, kPalletRgb);
  add({make_aabb_box({-0.3, 0.55, kPalletTop}, {0.2, 1.15, 0.444}), Label::other}, 22.5f,
      kCartonRgb);
  add({make_aabb_box({-0.65, 0.8, kPalletTop}, {-0.35, 1.2, 0.344}), Label::other}, 22.3f,
      kCartonRgb);
  add({make_aabb_box({0.26, 0.8, kPalletTop}, {0.46, 1.1, 0.494}), Label::other}, 21.9f,
      kCartonRgb);
  return cell;
}

}  // namespace sc::sim
