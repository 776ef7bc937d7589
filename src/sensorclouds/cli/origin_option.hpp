// Parsing of the --origin option: center, corner, or x,y,z.
#pragma once

#include <string>

#include "sensorclouds/core/grid.hpp"

namespace sc::cli {

/// Throws std::invalid_argument with a message naming the bad text.
Origin parse_origin(const std::string& text);

}  // namespace sc::cli
