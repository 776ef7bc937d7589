#pragma once
// What the cell's sensors read off a surface besides its geometry: temperature and colour.

#include <array>

namespace sc::sim {

// One value per shape: every point of a shape has the same temperature and albedo.
struct Surface {
  float temperature_c = 22.0f;                    // surface temperature, degrees Celsius
  std::array<float, 3> rgb = {0.5f, 0.5f, 0.5f};  // albedo, linear RGB in [0, 1]
};

}  // namespace sc::sim
