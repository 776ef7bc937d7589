#include "sensorclouds/cli/origin_option.hpp"

#include <charconv>
#include <cmath>
#include <stdexcept>
#include <string_view>

namespace sc::cli {

Origin parse_origin(const std::string& text) {
  if (text == "center" || text == "centre") return Origin::center();
  if (text == "corner") return Origin::corner();
  Eigen::Vector3d p;
  std::string_view rest = text;
  for (int a = 0; a < 3; ++a) {
    const std::size_t comma = rest.find(',');
    const std::string_view part = rest.substr(0, comma);
    double v = 0.0;
    const auto [end, ec] = std::from_chars(part.data(), part.data() + part.size(), v);
    if (ec != std::errc() || end != part.data() + part.size() || part.empty() ||
        !std::isfinite(v) || (a < 2) != (comma != std::string_view::npos)) {
      throw std::invalid_argument("--origin: expected center, corner or x,y,z in metres, got '" +
                                  text + "'");
    }
    p[a] = v;
    rest = comma == std::string_view::npos ? std::string_view{} : rest.substr(comma + 1);
  }
  return Origin::at(p);
}

}  // namespace sc::cli
