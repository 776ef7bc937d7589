// A recording's files and their times: file patterns expanded in name order, and a stamps CSV
// that puts the files in time order.
//
//   file,stamp_s
//   frame_0000.pcd,12.000
//   frame_0001.pcd,12.0334
//
// The header line is exactly `file,stamp_s`; then one row per file, its path relative to the
// CSV's folder and its time in seconds. Stamps are finite and increase strictly from row to row.
#pragma once

#include <filesystem>
#include <span>
#include <string>
#include <vector>

namespace sc::app {

/// The files a pattern matches (wildcards in any part of the path), in name order; a path
/// without wildcards is itself. Throws std::invalid_argument when nothing matches.
std::vector<std::filesystem::path> match_files(const std::filesystem::path& pattern);

struct StampedFiles {
  std::vector<std::filesystem::path> files;  // in the CSV's (time) order
  std::vector<double> stamps_s;              // one per file, strictly increasing
};

/// Reads `csv` and checks it against the `files` a pattern matched: every row names an existing
/// file among them, each of them has exactly one row, the stamps are finite numbers that
/// increase strictly. Throws io::FileError, one line: "<csv>:<line>: <problem>", or
/// "<csv>: <problem>" for a file without a row.
StampedFiles read_stamps_csv(const std::filesystem::path& csv,
                             std::span<const std::filesystem::path> files);

}  // namespace sc::app
