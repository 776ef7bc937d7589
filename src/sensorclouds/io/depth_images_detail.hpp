// Internals of the depth image code shared by its .cpp files; not part of the public API.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <type_traits>

#include "sensorclouds/io/depth_images.hpp"
#include "sensorclouds/io/ply_detail.hpp"  // FormatError, cat, read_regular_file

namespace sc::io::detail {

// What an image type needs from a file: samples per pixel and bits per sample.
template <class Image>
struct PixelLayout;
template <>
struct PixelLayout<DepthImage16> {
  static constexpr std::uint32_t kSamples = 1;
  static constexpr std::uint32_t kBits = 16;
  static constexpr std::string_view kWhat = "16-bit single-channel depth image";
  static auto& values(DepthImage16& image) { return image.depth; }
};
template <>
struct PixelLayout<RgbImage8> {
  static constexpr std::uint32_t kSamples = 3;
  static constexpr std::uint32_t kBits = 8;
  static constexpr std::string_view kWhat = "8-bit RGB image";
  static auto& values(RgbImage8& image) { return image.rgb; }
};

// Compressed image data never expands more than this (deflate's limit is about 1032, LZW's
// about 1300); a header declaring more pixels than the file could hold is refused before
// anything is allocated.
inline constexpr std::uint64_t kMaxImageExpansion = 4096;
// At most 2^30 pixels (2 GiB of 16-bit depth), whatever the file size.
inline constexpr std::uint64_t kMaxImagePixels = std::uint64_t{1} << 30;

// Throws FormatError unless width x height images of `bytes_per_pixel` could come from a file of
// `file_size` bytes.
void check_image_size(std::uint64_t width, std::uint64_t height, std::uint64_t bytes_per_pixel,
                      std::size_t file_size);

// Decoders of whole files in memory; throw FormatError.
template <class Image>
Image decode_tiff(std::string_view file);
template <class Image>
Image decode_png(std::string_view file);

bool has_tiff_signature(std::string_view file) noexcept;
bool has_png_signature(std::string_view file) noexcept;

// Encoders; throw FormatError.
std::string encode_png(const DepthImage16& image);
void write_tiff_file(const std::filesystem::path& path, const DepthImage16& image);

// Throws std::invalid_argument unless image.depth holds width * height values.
void check_image(const DepthImage16& image);

}  // namespace sc::io::detail
