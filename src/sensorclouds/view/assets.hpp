// The viewer's page, compiled in from web/ as built (assets.cpp.in).
#pragma once

#include <map>
#include <string>

#include "sensorclouds/view/server.hpp"

namespace sc::view {

/// index.html and app.js, by the path the server serves them at.
std::map<std::string, Asset> page_assets();

}  // namespace sc::view
