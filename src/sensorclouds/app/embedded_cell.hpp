// configs/cell.yaml and configs/monitor.yaml, compiled into the library (the `demo` command's
// applications).
#pragma once

#include <string_view>

namespace sc::app {

std::string_view embedded_cell_yaml();
std::string_view embedded_monitor_yaml();

}  // namespace sc::app
