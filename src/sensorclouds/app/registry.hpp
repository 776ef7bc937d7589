// The module registry: module names -> factories that build a module from its YAML parameters
// and register it, so an application file can name every built-in inserter, aggregator and
// processor. An unknown name is an error listing the registered names; so is an unknown
// parameter key.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "sensorclouds/app/yaml_reader.hpp"
#include "sensorclouds/core/sensor_cloud.hpp"
#include "sensorclouds/modules/export.hpp"

namespace sc::app {

enum class ModuleKind { inserter, aggregator, processor };
std::string_view name_of(ModuleKind kind);

/// An export processor's buffer, owned by the application.
struct NamedExport {
  std::string name;                 // the `name` parameter, or the module name and its position
  std::string module;               // "export" or "export_active"
  std::vector<std::string> fields;  // the buffer's fields, in order
  std::unique_ptr<ExportBuffer> buffer;
};

/// What a processor factory may use besides its parameters.
struct ProcessorContext {
  SensorCloud& cloud;
  std::vector<NamedExport>& exports;
  std::size_t default_export_capacity;
};

/// One module entry of the file: `name` or `{module: name, param: value, ...}`.
struct ModuleEntry {
  const YamlValue& entry;  // the whole entry, for errors that concern no single parameter
  const YamlMap& params;   // its keys already checked against the factory's parameter names
};

using InserterFactory = std::function<void(const ModuleEntry&, Device&)>;
using AggregatorFactory =
    std::function<void(const ModuleEntry&, std::vector<std::string> fields, SensorCloud&)>;
using ProcessorFactory = std::function<void(const ModuleEntry&, ProcessorContext&)>;

class ModuleRegistry {
 public:
  /// Every built-in module (see registry.cpp for each one's parameters).
  static const ModuleRegistry& builtin();

  void add_inserter(std::string name, std::vector<std::string> params, InserterFactory f);
  void add_aggregator(std::string name, std::vector<std::string> params, AggregatorFactory f);
  void add_processor(std::string name, std::vector<std::string> params, ProcessorFactory f);

  /// Registered names of one kind, sorted.
  std::vector<std::string> names(ModuleKind kind) const;
  /// A module's parameter keys (empty for an unknown name).
  std::vector<std::string> params(ModuleKind kind, const std::string& name) const;

  /// Build the module an entry names and register it; throw ConfigError naming the entry's
  /// line for an unknown module (listing the registered ones), unknown or bad parameters.
  void make_inserter(const YamlValue& entry, Device& device) const;
  /// Aggregator entries are maps with `module`, `fields` and the module's parameters.
  void make_aggregator(const YamlValue& entry, SensorCloud& cloud) const;
  void make_processor(const YamlValue& entry, ProcessorContext& context) const;

 private:
  template <class F>
  struct Factory {
    std::vector<std::string> params;
    F make;
  };
  // Resolves an entry's module name (failing with the registered names).
  template <class F>
  const Factory<F>& lookup(const std::map<std::string, Factory<F>>& table, ModuleKind kind,
                           const YamlValue& entry, std::string& name) const;

  std::map<std::string, Factory<InserterFactory>> inserters_;
  std::map<std::string, Factory<AggregatorFactory>> aggregators_;
  std::map<std::string, Factory<ProcessorFactory>> processors_;
};

}  // namespace sc::app
