// Whole-file access shared by the PCD, PLY, depth image and frame log code.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>

namespace sc::io::detail {

// Refuses directories, FIFOs and devices (reading them could block or never end) and reads until
// EOF; `kind` names the expected file in the message for a directory ("a PLY file").
std::string read_regular_file(const std::filesystem::path& path, std::string_view kind);
// Writes `contents`, removing a partial file on failure; throws FileError.
void write_regular_file(const std::filesystem::path& path, std::string_view contents);

}  // namespace sc::io::detail
