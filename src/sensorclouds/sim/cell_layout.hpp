#pragma once
// The static part of the simulated robot cell: room, door, pedestal, table, pallet and cartons.
//
// World frame: z up, floor at z = 0, the 6 x 6 m room centred at the origin (x, y in [-3, 3]),
// walls 3 m high and open at the top. The door is an opening in the wall y = -3. The robot's
// pedestal stands at the origin; the table it picks from is on its +x side, the pallet it places
// on is on its +y side, and the person's path runs from the door over the -x, -y quadrant.

#include <vector>

#include "sensorclouds/sim/cell_surface.hpp"
#include "sensorclouds/sim/shapes.hpp"

namespace sc::sim {

// The opening x in [x_min_m, x_max_m], z in [0, height_m] of the wall y = wall_y_m.
struct Door {
  double x_min_m = -2.25;
  double x_max_m = -1.35;
  double wall_y_m = -3.0;
  double height_m = 2.1;
};

struct CellLayout {
  double half_size_m = 3.0;  // the room spans [-half_size_m, half_size_m] in x and y
  double wall_height_m = 3.0;
  Door door;
  double pedestal_height_m = 0.5;  // the arm's base frame sits on its top, at the origin
  double pedestal_half_width_m = 0.15;
  std::vector<Shape> shapes;      // floor first, then walls, pedestal, table, pallet, cartons
  std::vector<Surface> surfaces;  // parallel to shapes: about 22 C, each a little different
};

// Every shape of the layout is a rectangle or a box; no two overlap on a visible face.
CellLayout make_cell_layout();

}  // namespace sc::sim
