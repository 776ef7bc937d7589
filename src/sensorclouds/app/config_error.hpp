// Errors in an application file: one line naming the file, the line and the key at fault.
#pragma once

#include <cstddef>
#include <stdexcept>
#include <string>

namespace sc::app {

/// A problem with an application file. what() is "<file>:<line>:<column>: <key>: <problem>"
/// (line and column 1-based), or "<file>: <problem>" when no place in the file is at fault.
/// An invalid_argument, so the CLI reports it as bad input.
class ConfigError : public std::invalid_argument {
 public:
  ConfigError(std::string file, std::size_t line, std::size_t column, std::string key,
              const std::string& problem);
  ConfigError(std::string file, const std::string& problem);

  const std::string& file() const noexcept { return file_; }
  std::size_t line() const noexcept { return line_; }  // 0 when not about one place
  std::size_t column() const noexcept { return column_; }
  const std::string& key() const noexcept { return key_; }

 private:
  std::string file_;
  std::size_t line_ = 0;
  std::size_t column_ = 0;
  std::string key_;
};

}  // namespace sc::app
