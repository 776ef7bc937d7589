// Reading and writing depth/RGB images by signature, sequence folders, and back-projection.
#include "sensorclouds/io/depth_images.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <limits>
#include <new>
#include <stdexcept>
#include <system_error>

#include "sensorclouds/io/depth_images_detail.hpp"

namespace sc::io {
namespace {

namespace fs = std::filesystem;
using detail::cat;

template <class Image>
Image read_image(const fs::path& path) {
  const std::string file = detail::read_regular_file(path, "an image");
  try {
    if (file.empty()) {
      throw detail::FormatError("empty file");
    }
    if (detail::has_tiff_signature(file)) {
      return detail::decode_tiff<Image>(file);
    }
    if (detail::has_png_signature(file)) {
      return detail::decode_png<Image>(file);
    }
    throw detail::FormatError("neither a TIFF nor a PNG file (unknown signature)");
  } catch (const detail::FormatError& error) {
    throw FileError(path, error.what());
  } catch (const std::bad_alloc&) {
    throw FileError(path, "not enough memory to hold the image");
  }
}

// Seconds since the Unix epoch of a civil UTC date (days_from_civil, Howard Hinnant's algorithm).
std::int64_t days_from_civil(std::int64_t year, unsigned month, unsigned day) {
  year -= month <= 2 ? 1 : 0;
  const std::int64_t era = (year >= 0 ? year : year - 399) / 400;
  const auto year_of_era = static_cast<unsigned>(year - era * 400);
  const unsigned day_of_year = (153 * (month > 2 ? month - 3 : month + 9) + 2) / 5 + day - 1;
  const unsigned day_of_era = year_of_era * 365 + year_of_era / 4 - year_of_era / 100 + day_of_year;
  return era * 146097 + static_cast<std::int64_t>(day_of_era) - 719468;
}

bool all_digits(std::string_view text) {
  return !text.empty() &&
         std::all_of(text.begin(), text.end(), [](char c) { return c >= '0' && c <= '9'; });
}

unsigned digits_value(std::string_view text) {
  unsigned value = 0;
  for (const char c : text) {
    value = value * 10 + static_cast<unsigned>(c - '0');
  }
  return value;
}

// The stamp in a name holding YYYYMMDDTHHMMSS with an optional .fraction, as PCL's grabbers
// name their frames; nullopt when there is none or it is not a valid date and time.
std::optional<double> stamp_from_name(std::string_view name) {
  for (std::size_t t = name.find('T'); t != std::string_view::npos; t = name.find('T', t + 1)) {
    if (t < 8 || t + 7 > name.size()) {
      continue;
    }
    const std::string_view date = name.substr(t - 8, 8);
    const std::string_view time = name.substr(t + 1, 6);
    if (!all_digits(date) || !all_digits(time) ||
        (t > 8 && std::isdigit(static_cast<unsigned char>(name[t - 9])))) {
      continue;
    }
    const unsigned year = digits_value(date.substr(0, 4));
    const unsigned month = digits_value(date.substr(4, 2));
    const unsigned day = digits_value(date.substr(6, 2));
    const unsigned hour = digits_value(time.substr(0, 2));
    const unsigned minute = digits_value(time.substr(2, 2));
    const unsigned second = digits_value(time.substr(4, 2));
    static constexpr unsigned kDaysInMonth[] = {31, 29, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
    if (month < 1 || month > 12 || day < 1 || day > kDaysInMonth[month - 1] || hour > 23 ||
        minute > 59 || second > 60) {
      continue;
    }
    double stamp = static_cast<double>(days_from_civil(year, month, day) * 86400 + hour * 3600 +
                                       minute * 60 + second);
    std::size_t end = t + 7;
    if (end < name.size() && name[end] == '.') {
      std::size_t digits = end + 1;
      while (digits < name.size() && std::isdigit(static_cast<unsigned char>(name[digits]))) {
        ++digits;
      }
      const std::string_view fraction =
          name.substr(end + 1, std::min<std::size_t>(digits - end - 1, 9));
      if (!fraction.empty()) {
        stamp += digits_value(fraction) / std::pow(10.0, static_cast<double>(fraction.size()));
      }
    }
    return stamp;
  }
  return std::nullopt;
}

// The first existing file among `dirs` x `names`, or an empty path.
fs::path first_existing(const std::vector<fs::path>& dirs, const std::vector<std::string>& names) {
  for (const fs::path& dir : dirs) {
    for (const std::string& name : names) {
      std::error_code ec;
      if (fs::is_regular_file(dir / name, ec)) {
        return dir / name;
      }
    }
  }
  return {};
}

}  // namespace

DepthImage16 read_depth_image(const fs::path& path) {
  return read_image<DepthImage16>(path);
}

RgbImage8 read_rgb_image(const fs::path& path) {
  return read_image<RgbImage8>(path);
}

void write_depth_png(const fs::path& path, const DepthImage16& image) {
  detail::check_image(image);
  std::string contents;
  try {
    contents = detail::encode_png(image);
  } catch (const detail::FormatError& error) {
    throw FileError(path, error.what());
  }
  detail::write_regular_file(path, contents);
}

void write_depth_tiff(const fs::path& path, const DepthImage16& image) {
  detail::check_image(image);
  detail::write_tiff_file(path, image);
}

std::vector<SequenceFrame> list_sequence_frames(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) {
    throw FileError(dir, ec ? cat("cannot open: ", ec.message()) : "is not a folder");
  }
  const std::vector<fs::path> image_dirs = {dir, dir / "tiff", dir / "png"};
  const std::vector<std::string> depth_suffixes = {"_depth.tiff", "_depth.tif", "_depth.png"};
  std::vector<SequenceFrame> frames;
  for (const fs::path& image_dir : image_dirs) {
    if (!fs::is_directory(image_dir, ec)) {
      continue;
    }
    std::vector<fs::path> files;
    for (fs::directory_iterator it(image_dir, ec), end; !ec && it != end; it.increment(ec)) {
      files.push_back(it->path());
    }
    if (ec) {
      throw FileError(image_dir, cat("cannot list: ", ec.message()));
    }
    std::sort(files.begin(), files.end());
    for (const fs::path& file : files) {
      const std::string filename = file.filename().string();
      for (const std::string& suffix : depth_suffixes) {
        if (filename.size() <= suffix.size() || !filename.ends_with(suffix)) {
          continue;
        }
        const std::string name = filename.substr(0, filename.size() - suffix.size());
        const bool known = std::any_of(frames.begin(), frames.end(),
                                       [&](const SequenceFrame& f) { return f.name == name; });
        if (known) {
          break;  // the same frame in another format or folder: the first one found wins
        }
        SequenceFrame frame;
        frame.name = name;
        frame.stamp_s = stamp_from_name(name);
        frame.depth = file;
        frame.rgb = first_existing({file.parent_path(), dir, dir / "tiff", dir / "png"},
                                   {name + "_rgb.tiff", name + "_rgb.tif", name + "_rgb.png"});
        frame.intrinsics = first_existing({dir, dir / "pclzf"}, {name + ".xml"});
        frame.cloud = first_existing({dir, dir / "pcd"}, {name + ".pcd"});
        frames.push_back(std::move(frame));
        break;
      }
    }
  }
  std::sort(frames.begin(), frames.end(), [](const SequenceFrame& a, const SequenceFrame& b) {
    if (a.stamp_s.has_value() != b.stamp_s.has_value()) {
      return a.stamp_s.has_value();
    }
    if (a.stamp_s && *a.stamp_s != *b.stamp_s) {
      return *a.stamp_s < *b.stamp_s;
    }
    return a.name < b.name;
  });
  return frames;
}

PcdCloud OrganizedXyz::to_pcd() const {
  PcdCloud cloud = PcdCloud::from_xyz(x, y, z);
  cloud.reshape(width, height);
  return cloud;
}

OrganizedXyz back_project(const DepthImage16& image, const PinholeIntrinsics& intrinsics) {
  detail::check_image(image);
  if ((intrinsics.width != 0 || intrinsics.height != 0) &&
      (intrinsics.width != image.width || intrinsics.height != image.height)) {
    throw std::invalid_argument(cat("back_project: intrinsics are for ", intrinsics.width, " x ",
                                    intrinsics.height, " images, the image is ", image.width, " x ",
                                    image.height));
  }
  const auto positive = [](double value) { return std::isfinite(value) && value > 0; };
  if (!positive(intrinsics.fx) || !positive(intrinsics.fy) || !positive(intrinsics.depth_scale_m) ||
      !std::isfinite(intrinsics.cx) || !std::isfinite(intrinsics.cy)) {
    throw std::invalid_argument(
        "back_project: fx, fy and depth_scale_m must be positive and finite, cx and cy finite");
  }
  const std::size_t n = std::size_t{image.width} * image.height;
  OrganizedXyz out{image.width, image.height, std::vector<float>(n), std::vector<float>(n),
                   std::vector<float>(n)};
  constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
  for (std::uint32_t v = 0; v < image.height; ++v) {
    const double y_per_z = (v - intrinsics.cy) / intrinsics.fy;
    for (std::uint32_t u = 0; u < image.width; ++u) {
      const std::size_t i = std::size_t{v} * image.width + u;
      const std::uint16_t d = image.depth[i];
      if (d == 0) {
        out.x[i] = out.y[i] = out.z[i] = kNan;
        continue;
      }
      const double z = d * intrinsics.depth_scale_m;
      out.x[i] = static_cast<float>((u - intrinsics.cx) / intrinsics.fx * z);
      out.y[i] = static_cast<float>(y_per_z * z);
      out.z[i] = static_cast<float>(z);
    }
  }
  return out;
}

}  // namespace sc::io

namespace sc::io::detail {

void check_image_size(std::uint64_t width, std::uint64_t height, std::uint64_t bytes_per_pixel,
                      std::size_t file_size) {
  if (width == 0 || height == 0) {
    throw FormatError(cat("image is ", width, " x ", height, " pixels"));
  }
  const std::uint64_t pixels = width * height;  // both are 32-bit
  if (pixels > kMaxImagePixels) {
    throw FormatError(cat("image of ", width, " x ", height, " pixels exceeds the limit of ",
                          kMaxImagePixels, " pixels"));
  }
  if (pixels * bytes_per_pixel > file_size * kMaxImageExpansion) {
    throw FormatError(cat("image of ", width, " x ", height, " pixels (", pixels * bytes_per_pixel,
                          " bytes) cannot come from a file of ", file_size, " bytes"));
  }
}

void check_image(const DepthImage16& image) {
  if (image.width == 0 || image.height == 0 ||
      image.depth.size() != std::size_t{image.width} * image.height) {
    throw std::invalid_argument(cat("depth image of ", image.width, " x ", image.height,
                                    " pixels has ", image.depth.size(),
                                    " values; it needs width * height > 0"));
  }
}

}  // namespace sc::io::detail
