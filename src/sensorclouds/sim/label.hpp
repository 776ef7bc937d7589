#pragma once
// Surface labels: the ground-truth class of whatever a simulated ray hit.

#include <cstdint>
#include <string_view>

namespace sc::sim {

// Stored per pixel and per point, hence one byte. Values are stable: they may be written to files.
enum class Label : std::uint8_t {
  none = 0,  // the ray hit nothing
  floor = 1,
  wall = 2,
  ceiling = 3,
  table = 4,
  person = 5,
  robot = 6,
  other = 7,
};

inline constexpr int kLabelCount = 8;

constexpr std::string_view to_string(Label label) {
  switch (label) {
    case Label::none:
      return "none";
    case Label::floor:
      return "floor";
    case Label::wall:
      return "wall";
    case Label::ceiling:
      return "ceiling";
    case Label::table:
      return "table";
    case Label::person:
      return "person";
    case Label::robot:
      return "robot";
    case Label::other:
      return "other";
  }
  return "invalid";
}

}  // namespace sc::sim
