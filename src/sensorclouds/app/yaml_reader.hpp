// Reading an application file: yaml-cpp nodes wrapped with the file and the key path they came
// from, so that every error names the file, the line and the key ("devices[1].mount.link").
#pragma once

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "sensorclouds/app/config_error.hpp"

namespace sc::app {

/// One node of the file and where it sits.
class YamlValue {
 public:
  YamlValue(YAML::Node node, std::shared_ptr<const std::string> file, std::string key);
  YamlValue(const YamlValue&) = default;
  // Assigning a yaml-cpp node writes into the document it belongs to: never assign.
  YamlValue& operator=(const YamlValue&) = delete;

  /// Parses a whole document; syntax errors become ConfigError with the parser's line.
  static YamlValue parse(std::string_view text, const std::string& file);

  const std::string& key() const { return key_; }
  const std::string& file() const { return *file_; }
  const std::shared_ptr<const std::string>& file_ptr() const { return file_; }
  const YAML::Node& node() const { return node_; }
  bool is_map() const { return node_.IsMap(); }
  bool is_sequence() const { return node_.IsSequence(); }
  bool is_scalar() const { return node_.IsScalar(); }
  std::size_t line() const;  // 1-based, 0 when unknown

  /// Throws ConfigError at this node: "<file>:<line>:<col>: <key>: <problem>".
  [[noreturn]] void fail(const std::string& problem) const;

  std::string as_string() const;
  double as_double() const;  // any finite number
  float as_float() const;
  bool as_bool() const;
  std::int64_t as_int(std::int64_t lo, std::int64_t hi) const;
  std::vector<std::string> as_strings() const;  // a sequence of scalars, or one scalar
  std::vector<double> as_doubles(std::size_t count) const;
  /// The elements of a sequence (fails for anything else).
  std::vector<YamlValue> items() const;
  /// Describes the node for messages: "a map", "'abc'".
  std::string shown() const;

 private:
  YAML::Node node_;
  std::shared_ptr<const std::string> file_;
  std::string key_;
};

/// A map whose keys are checked against the allowed ones at construction.
class YamlMap {
 public:
  /// Fails unless `value` is a map whose keys are all in `allowed`.
  YamlMap(const YamlValue& value, const std::vector<std::string>& allowed);

  const YamlValue& value() const { return value_; }
  bool has(std::string_view key) const;
  std::optional<YamlValue> find(std::string_view key) const;
  /// Fails with "missing key" when absent.
  YamlValue at(std::string_view key) const;

  double number(std::string_view key, double fallback) const;
  float real(std::string_view key, float fallback) const;
  std::string text(std::string_view key, const std::string& fallback) const;
  bool flag(std::string_view key, bool fallback) const;
  std::int64_t integer(std::string_view key, std::int64_t fallback, std::int64_t lo,
                       std::int64_t hi) const;
  std::vector<std::string> texts(std::string_view key,
                                 const std::vector<std::string>& fallback) const;

 private:
  YamlValue value_;
};

/// A pose from `position: [x, y, z]` and `rpy_deg: [roll, pitch, yaw]` (about fixed x, y, z) or
/// `quaternion: [w, x, y, z]`; identity where absent.
Eigen::Isometry3d parse_offset(const YamlMap& m);

}  // namespace sc::app
