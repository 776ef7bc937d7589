// configs/cell.yaml, compiled into the library (the `demo` command's application).
#pragma once

#include <string_view>

namespace sc::app {

std::string_view embedded_cell_yaml();

}  // namespace sc::app
