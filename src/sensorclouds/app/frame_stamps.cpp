#include "sensorclouds/app/frame_stamps.hpp"

#include <fmt/core.h>
#include <glob.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <fstream>
#include <map>
#include <set>
#include <stdexcept>
#include <string_view>

#include "sensorclouds/io/pcd.hpp"

namespace sc::app {
namespace {

namespace fs = std::filesystem;

constexpr std::string_view kHeader = "file,stamp_s";

std::string_view trimmed(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r'))
    s.remove_suffix(1);
  return s;
}

// The same file whichever way a path names it (the CSV's rows and the pattern's matches).
fs::path identity_of(const fs::path& p) {
  std::error_code ec;
  const fs::path c = fs::canonical(p, ec);
  return ec ? fs::absolute(p).lexically_normal() : c;
}

bool has_wildcard(const std::string& pattern) {
  return pattern.find_first_of("*?[") != std::string::npos;
}

}  // namespace

std::vector<fs::path> match_files(const fs::path& pattern) {
  const std::string text = pattern.string();
  if (!has_wildcard(text)) {
    if (!fs::exists(pattern)) throw std::invalid_argument(fmt::format("{}: no such file", text));
    return {pattern};
  }
  glob_t g{};
  const int rc = ::glob(text.c_str(), 0, nullptr, &g);
  std::vector<fs::path> out;
  if (rc == 0) {
    for (std::size_t i = 0; i < g.gl_pathc; ++i) {
      const fs::path p(g.gl_pathv[i]);
      if (!fs::is_directory(p)) out.push_back(p);
    }
  }
  ::globfree(&g);
  if (rc != 0 && rc != GLOB_NOMATCH)
    throw std::invalid_argument(fmt::format("{}: cannot list the files this pattern names", text));
  if (out.empty()) throw std::invalid_argument(fmt::format("{}: no file matches", text));
  // Name order whatever the locale's collation.
  std::sort(out.begin(), out.end(),
            [](const fs::path& a, const fs::path& b) { return a.string() < b.string(); });
  return out;
}

StampedFiles read_stamps_csv(const fs::path& csv, std::span<const fs::path> files) {
  std::ifstream in(csv, std::ios::binary);
  if (!in) throw io::FileError(csv, "cannot open the file");
  std::set<fs::path> matched;
  for (const fs::path& f : files) matched.insert(identity_of(f));
  std::map<fs::path, std::size_t> row_of;  // identity -> line
  StampedFiles out;
  const fs::path folder = csv.parent_path();
  std::string raw;
  std::size_t line = 0;
  bool header = false;
  while (std::getline(in, raw)) {
    ++line;
    const std::string_view text = trimmed(raw);
    if (!header) {
      if (text != kHeader) {
        throw io::FileError(
            csv, line,
            fmt::format("the first line must be the header '{}', not '{}'", kHeader, text));
      }
      header = true;
      continue;
    }
    if (text.empty()) continue;
    const std::size_t comma = text.rfind(',');
    if (comma == std::string_view::npos) {
      throw io::FileError(csv, line, fmt::format("expected 'file,stamp_s', got '{}'", text));
    }
    const std::string_view name = trimmed(text.substr(0, comma));
    const std::string_view number = trimmed(text.substr(comma + 1));
    if (name.empty()) throw io::FileError(csv, line, "the row names no file");
    double stamp = 0.0;
    const auto [end, ec] = std::from_chars(number.data(), number.data() + number.size(), stamp);
    if (number.empty() || ec != std::errc{} || end != number.data() + number.size()) {
      throw io::FileError(csv, line, fmt::format("stamp '{}' is not a number", number));
    }
    if (!std::isfinite(stamp)) {
      throw io::FileError(csv, line, fmt::format("stamp '{}' is not finite", number));
    }
    if (!out.stamps_s.empty() && !(stamp > out.stamps_s.back())) {
      throw io::FileError(csv, line,
                          fmt::format("stamp {} is not after the previous row's {} (stamps "
                                      "increase strictly, in time order)",
                                      number, out.stamps_s.back()));
    }
    const fs::path relative{std::string(name)};
    const fs::path file = relative.is_absolute() ? relative : folder / relative;
    if (!fs::is_regular_file(file)) {
      throw io::FileError(csv, line, fmt::format("'{}' does not exist ({})", name, file.string()));
    }
    const fs::path id = identity_of(file);
    if (const auto seen = row_of.find(id); seen != row_of.end()) {
      throw io::FileError(csv, line,
                          fmt::format("'{}' is listed twice (line {} too)", name, seen->second));
    }
    if (!matched.contains(id)) {
      throw io::FileError(csv, line,
                          fmt::format("'{}' is not among the recording's files (the files "
                                      "pattern does not match it)",
                                      name));
    }
    row_of.emplace(id, line);
    out.files.push_back(file);
    out.stamps_s.push_back(stamp);
  }
  if (in.bad()) throw io::FileError(csv, "cannot read the file");
  if (!header) throw io::FileError(csv, 1, fmt::format("empty: expected the header '{}'", kHeader));
  for (const fs::path& f : files) {
    if (!row_of.contains(identity_of(f)))
      throw io::FileError(csv,
                          fmt::format("no row for {} (the files pattern matches it)", f.string()));
  }
  if (out.files.empty()) throw io::FileError(csv, "no rows after the header");
  return out;
}

}  // namespace sc::app
