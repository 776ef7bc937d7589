// Depth-image sequences: 16-bit depth images (TIFF or PNG, millimetres), 8-bit RGB images, the
// pinhole intrinsics of PCL's image grabber XML files, listing a sequence folder's frames, and
// back-projecting a depth image to an organized xyz cloud.
//
// Images are row-major, top row first: pixel (u, v) is value v * width + u.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "sensorclouds/io/pcd.hpp"  // FileError, PcdCloud

namespace sc::io {

// One 16-bit channel per pixel; 0 means "no measurement".
struct DepthImage16 {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::vector<std::uint16_t> depth;  // width * height values, millimetres unless stated otherwise

  std::uint16_t at(std::uint32_t u, std::uint32_t v) const { return depth[v * width + u]; }
  friend bool operator==(const DepthImage16&, const DepthImage16&) = default;
};

// Three 8-bit channels per pixel, r g b interleaved.
struct RgbImage8 {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::vector<std::uint8_t> rgb;  // 3 * width * height values

  friend bool operator==(const RgbImage8&, const RgbImage8&) = default;
};

// Pinhole camera: pixel (u, v) with depth d sees p_camera = ((u - cx) z / fx, (v - cy) z / fy, z)
// with z = d * depth_scale_m (camera frame: x right, y down, z forward).
struct PinholeIntrinsics {
  std::uint32_t width = 0;   // 0: not stated (PCL's XML files do not); taken from the image
  std::uint32_t height = 0;  // 0: not stated
  double fx = 0;
  double fy = 0;
  double cx = 0;
  double cy = 0;
  double depth_scale_m = 0.001;  // metres per depth unit

  friend bool operator==(const PinholeIntrinsics&, const PinholeIntrinsics&) = default;
};

// Reads a 16-bit single-channel TIFF (uncompressed or any codec libtiff decodes, strips or tiles)
// or PNG, told apart by their signatures. Throws FileError for anything else (8-bit or colour
// images included) and for broken files, without allocating more than the file's size justifies.
DepthImage16 read_depth_image(const std::filesystem::path& path);
// Reads an 8-bit RGB TIFF or PNG (no alpha, no palette).
RgbImage8 read_rgb_image(const std::filesystem::path& path);

// Lossless writers (PNG: deflate; TIFF: uncompressed strips). Throw FileError if the file cannot
// be written, and std::invalid_argument if the image's size and data disagree.
void write_depth_png(const std::filesystem::path& path, const DepthImage16& image);
void write_depth_tiff(const std::filesystem::path& path, const DepthImage16& image);

// Which camera of an intrinsics file to read.
enum class IntrinsicsSection { kDepth, kRgb };

// Reads PCL's image grabber XML: sections <depth> and <rgb>, each with <focal_length_x>,
// <focal_length_y>, <principal_point_x>, <principal_point_y> and, for depth, an optional
// <z_multiplication_factor> (default 0.001); optional <width>/<height> are read when present.
// Throws FileError naming the line for malformed XML, missing or duplicate values and values that
// are not positive finite numbers (principal points: finite).
PinholeIntrinsics read_intrinsics_xml(const std::filesystem::path& path,
                                      IntrinsicsSection section = IntrinsicsSection::kDepth);

// One frame of a sequence folder; paths are empty where the frame has no such file.
struct SequenceFrame {
  std::string name;                  // e.g. "frame_20121214T142255.814212"
  std::optional<double> stamp_s;     // from a YYYYMMDDTHHMMSS[.ffffff] name, seconds since the
                                     // Unix epoch, read as UTC
  std::filesystem::path depth;       // <name>_depth.{tiff,tif,png}
  std::filesystem::path rgb;         // <name>_rgb.{tiff,tif,png}
  std::filesystem::path intrinsics;  // <name>.xml
  std::filesystem::path cloud;       // <name>.pcd
};

// The frames of a sequence folder, found by their depth images in `dir` or its tiff/ or png/
// subfolder, with the matching files from `dir` and its tiff/, png/, pclzf/ and pcd/ subfolders.
// Ordered by stamp, then name (frames without a stamp sort by name, after the stamped ones).
// Throws FileError if `dir` is not a readable folder.
std::vector<SequenceFrame> list_sequence_frames(const std::filesystem::path& dir);

// An organized cloud of width x height points in camera frame; NaN where the depth is 0.
struct OrganizedXyz {
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  std::vector<float> x, y, z;

  // A PcdCloud of F4 fields x, y, z, organized width x height.
  PcdCloud to_pcd() const;
};

// Back-projects every pixel with the pinhole model (computed in double, rounded to float).
// Throws std::invalid_argument if the intrinsics state a size other than the image's, or if fx,
// fy or depth_scale_m is not positive and finite.
OrganizedXyz back_project(const DepthImage16& image, const PinholeIntrinsics& intrinsics);

}  // namespace sc::io
