#include "sensorclouds/app/config_error.hpp"

#include <fmt/core.h>

namespace sc::app {

ConfigError::ConfigError(std::string file, std::size_t line, std::size_t column, std::string key,
                         const std::string& problem)
    : std::invalid_argument(fmt::format("{}:{}:{}: {}: {}", file, line, column, key, problem)),
      file_(std::move(file)),
      line_(line),
      column_(column),
      key_(std::move(key)) {}

ConfigError::ConfigError(std::string file, const std::string& problem)
    : std::invalid_argument(fmt::format("{}: {}", file, problem)), file_(std::move(file)) {}

}  // namespace sc::app
