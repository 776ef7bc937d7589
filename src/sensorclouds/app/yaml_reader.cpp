#include "sensorclouds/app/yaml_reader.hpp"

#include <fmt/core.h>

#include <cmath>
#include <limits>
#include <numbers>

namespace sc::app {
namespace {

std::string child_key(const std::string& parent, std::string_view key) {
  std::string k = parent;
  if (!k.empty()) k.push_back('.');
  k.append(key);
  return k;
}

}  // namespace

YamlValue::YamlValue(YAML::Node node, std::shared_ptr<const std::string> file, std::string key)
    : node_(std::move(node)), file_(std::move(file)), key_(std::move(key)) {}

YamlValue YamlValue::parse(std::string_view text, const std::string& file) {
  auto name = std::make_shared<const std::string>(file);
  try {
    YAML::Node root = YAML::Load(std::string(text));
    return YamlValue(root, name, "");
  } catch (const YAML::ParserException& e) {
    throw ConfigError(file, static_cast<std::size_t>(e.mark.line + 1),
                      static_cast<std::size_t>(e.mark.column + 1), "syntax", e.msg);
  }
}

std::size_t YamlValue::line() const {
  const YAML::Mark m = node_.Mark();
  return m.line < 0 ? 0 : static_cast<std::size_t>(m.line + 1);
}

void YamlValue::fail(const std::string& problem) const {
  const YAML::Mark m = node_.Mark();
  const std::string key = key_.empty() ? std::string("(document)") : key_;
  if (m.line < 0) throw ConfigError(*file_, fmt::format("{}: {}", key, problem));
  throw ConfigError(*file_, static_cast<std::size_t>(m.line + 1),
                    static_cast<std::size_t>(m.column + 1), key, problem);
}

std::string YamlValue::shown() const {
  if (node_.IsMap()) return "a map";
  if (node_.IsSequence()) return "a list";
  if (node_.IsNull()) return "nothing";
  return fmt::format("'{}'", node_.Scalar());
}

std::string YamlValue::as_string() const {
  if (!node_.IsScalar()) fail(fmt::format("expected a text value, got {}", shown()));
  return node_.Scalar();
}

double YamlValue::as_double() const {
  if (!node_.IsScalar()) fail(fmt::format("expected a number, got {}", shown()));
  double v = 0.0;
  try {
    v = node_.as<double>();
  } catch (const YAML::Exception&) {
    fail(fmt::format("expected a number, got {}", shown()));
  }
  if (!std::isfinite(v)) fail(fmt::format("expected a finite number, got {}", shown()));
  return v;
}

float YamlValue::as_float() const {
  const double v = as_double();
  if (std::abs(v) > static_cast<double>(std::numeric_limits<float>::max()))
    fail(fmt::format("{} is out of the range of a 32-bit float", shown()));
  return static_cast<float>(v);
}

bool YamlValue::as_bool() const {
  if (!node_.IsScalar()) fail(fmt::format("expected true or false, got {}", shown()));
  try {
    return node_.as<bool>();
  } catch (const YAML::Exception&) {
    fail(fmt::format("expected true or false, got {}", shown()));
  }
}

std::int64_t YamlValue::as_int(std::int64_t lo, std::int64_t hi) const {
  if (!node_.IsScalar()) fail(fmt::format("expected a whole number, got {}", shown()));
  std::int64_t v = 0;
  try {
    v = node_.as<std::int64_t>();
  } catch (const YAML::Exception&) {
    fail(fmt::format("expected a whole number, got {}", shown()));
  }
  if (v < lo || v > hi) fail(fmt::format("{} is outside [{}, {}]", v, lo, hi));
  return v;
}

std::vector<std::string> YamlValue::as_strings() const {
  if (node_.IsScalar()) return {node_.Scalar()};
  std::vector<std::string> out;
  for (const YamlValue& item : items()) out.push_back(item.as_string());
  return out;
}

std::vector<double> YamlValue::as_doubles(std::size_t count) const {
  if (!node_.IsSequence() || node_.size() != count)
    fail(fmt::format("expected a list of {} numbers, got {}", count, shown()));
  std::vector<double> out;
  for (const YamlValue& item : items()) out.push_back(item.as_double());
  return out;
}

std::vector<YamlValue> YamlValue::items() const {
  if (!node_.IsSequence()) fail(fmt::format("expected a list, got {}", shown()));
  std::vector<YamlValue> out;
  for (std::size_t i = 0; i < node_.size(); ++i)
    out.emplace_back(node_[i], file_, fmt::format("{}[{}]", key_, i));
  return out;
}

YamlMap::YamlMap(const YamlValue& value, const std::vector<std::string>& allowed) : value_(value) {
  if (!value.is_map()) value.fail(fmt::format("expected a map, got {}", value.shown()));
  for (auto it = value.node().begin(); it != value.node().end(); ++it) {
    const YamlValue key(it->first, value.file_ptr(),
                        child_key(value.key(), it->first.IsScalar() ? it->first.Scalar() : "?"));
    if (!it->first.IsScalar()) key.fail("keys must be plain names");
    bool known = false;
    for (const std::string& a : allowed) known = known || a == it->first.Scalar();
    if (!known) {
      std::string names;
      for (const std::string& a : allowed) {
        if (!names.empty()) names.append(", ");
        names.append(a);
      }
      key.fail(fmt::format("unknown key '{}' (expected one of: {})", it->first.Scalar(), names));
    }
  }
}

bool YamlMap::has(std::string_view key) const {
  return static_cast<bool>(value_.node()[std::string(key)]);
}

std::optional<YamlValue> YamlMap::find(std::string_view key) const {
  // Iterate rather than index so the map node is never modified.
  for (auto it = value_.node().begin(); it != value_.node().end(); ++it) {
    if (it->first.Scalar() == key)
      return YamlValue(it->second, value_.file_ptr(), child_key(value_.key(), key));
  }
  return std::nullopt;
}

YamlValue YamlMap::at(std::string_view key) const {
  std::optional<YamlValue> v = find(key);
  if (!v) {
    YamlValue(value_.node(), value_.file_ptr(), child_key(value_.key(), key))
        .fail(fmt::format("missing key '{}'", key));
  }
  return *v;
}

double YamlMap::number(std::string_view key, double fallback) const {
  const auto v = find(key);
  return v ? v->as_double() : fallback;
}
float YamlMap::real(std::string_view key, float fallback) const {
  const auto v = find(key);
  return v ? v->as_float() : fallback;
}
std::string YamlMap::text(std::string_view key, const std::string& fallback) const {
  const auto v = find(key);
  return v ? v->as_string() : fallback;
}
bool YamlMap::flag(std::string_view key, bool fallback) const {
  const auto v = find(key);
  return v ? v->as_bool() : fallback;
}
std::int64_t YamlMap::integer(std::string_view key, std::int64_t fallback, std::int64_t lo,
                              std::int64_t hi) const {
  const auto v = find(key);
  return v ? v->as_int(lo, hi) : fallback;
}
std::vector<std::string> YamlMap::texts(std::string_view key,
                                        const std::vector<std::string>& fallback) const {
  const auto v = find(key);
  return v ? v->as_strings() : fallback;
}

Eigen::Isometry3d parse_offset(const YamlMap& m) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (const auto p = m.find("position")) {
    const std::vector<double> xyz = p->as_doubles(3);
    T.translation() = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]);
  }
  const auto rpy = m.find("rpy_deg");
  const auto q = m.find("quaternion");
  if (rpy && q) q->fail("give rpy_deg or quaternion, not both");
  if (rpy) {
    const std::vector<double> a = rpy->as_doubles(3);
    T.linear() = (Eigen::AngleAxisd(a[2] * (std::numbers::pi / 180.0), Eigen::Vector3d::UnitZ()) *
                  Eigen::AngleAxisd(a[1] * (std::numbers::pi / 180.0), Eigen::Vector3d::UnitY()) *
                  Eigen::AngleAxisd(a[0] * (std::numbers::pi / 180.0), Eigen::Vector3d::UnitX()))
                     .toRotationMatrix();
  }
  if (q) {
    const std::vector<double> w = q->as_doubles(4);
    Eigen::Quaterniond quat(w[0], w[1], w[2], w[3]);
    if (!(quat.norm() > 1e-6)) q->fail("the quaternion has zero length");
    T.linear() = quat.normalized().toRotationMatrix();
  }
  return T;
}

}  // namespace sc::app
