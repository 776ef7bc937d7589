// TIFF through libtiff: decoding from memory (strips or tiles, any codec libtiff has) and writing
// uncompressed 16-bit strips. libtiff's messages go to per-file handlers, never to stderr.
#include <tiffio.h>

#include <algorithm>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <memory>
#include <system_error>
#include <vector>

#include "sensorclouds/io/depth_images_detail.hpp"

namespace sc::io::detail {
namespace {

// libtiff may allocate this much at once for its own buffers, whatever a header declares.
constexpr tmsize_t kMaxLibtiffAllocation = tmsize_t{256} << 20;

// The first error libtiff reports for one file.
struct Messages {
  std::string first_error;
};

int on_error(TIFF*, void* user_data, const char* module, const char* format, va_list args) {
  auto* messages = static_cast<Messages*>(user_data);
  if (messages != nullptr && messages->first_error.empty()) {
    char text[512];
    std::vsnprintf(text, sizeof(text), format, args);
    messages->first_error = cat(module != nullptr ? module : "libtiff", ": ", text);
  }
  return 1;  // handled: the process-wide handler (stderr) stays silent
}

int on_warning(TIFF*, void*, const char*, const char*, va_list) {
  return 1;
}

struct OptionsDeleter {
  void operator()(TIFFOpenOptions* options) const { TIFFOpenOptionsFree(options); }
};
struct TiffCloser {
  void operator()(TIFF* tiff) const { TIFFClose(tiff); }
};
using TiffPtr = std::unique_ptr<TIFF, TiffCloser>;

std::unique_ptr<TIFFOpenOptions, OptionsDeleter> make_options(Messages& messages) {
  std::unique_ptr<TIFFOpenOptions, OptionsDeleter> options(TIFFOpenOptionsAlloc());
  if (!options) {
    throw std::bad_alloc();
  }
  TIFFOpenOptionsSetMaxSingleMemAlloc(options.get(), kMaxLibtiffAllocation);
  TIFFOpenOptionsSetErrorHandlerExtR(options.get(), on_error, &messages);
  TIFFOpenOptionsSetWarningHandlerExtR(options.get(), on_warning, nullptr);
  return options;
}

// A read-only file in memory for TIFFClientOpen.
struct MemoryFile {
  std::string_view bytes;
  std::uint64_t pos = 0;
};

tmsize_t memory_read(thandle_t handle, void* out, tmsize_t size) {
  auto* file = static_cast<MemoryFile*>(handle);
  if (size <= 0 || file->pos >= file->bytes.size()) {
    return 0;
  }
  const std::uint64_t n =
      std::min<std::uint64_t>(static_cast<std::uint64_t>(size), file->bytes.size() - file->pos);
  std::memcpy(out, file->bytes.data() + file->pos, static_cast<std::size_t>(n));
  file->pos += n;
  return static_cast<tmsize_t>(n);
}

tmsize_t memory_write(thandle_t, void*, tmsize_t) {
  return 0;
}

toff_t memory_seek(thandle_t handle, toff_t offset, int whence) {
  auto* file = static_cast<MemoryFile*>(handle);
  std::uint64_t base = 0;
  if (whence == SEEK_CUR) {
    base = file->pos;
  } else if (whence == SEEK_END) {
    base = file->bytes.size();
  }
  // toff_t is unsigned; libtiff passes negative relative offsets as wrapped values.
  file->pos = base + offset;
  return file->pos;
}

int memory_close(thandle_t) {
  return 0;
}

toff_t memory_size(thandle_t handle) {
  return static_cast<MemoryFile*>(handle)->bytes.size();
}

int memory_map(thandle_t, void**, toff_t*) {
  return 0;
}

void memory_unmap(thandle_t, void*, toff_t) {}

[[noreturn]] void fail(const Messages& messages, std::string_view problem) {
  if (messages.first_error.empty()) {
    throw FormatError(std::string(problem));
  }
  throw FormatError(cat(problem, ": ", messages.first_error));
}

template <class T>
T tag_or_fail(TIFF* tiff, ttag_t tag, std::string_view name, const Messages& messages) {
  T value{};
  if (TIFFGetFieldDefaulted(tiff, tag, &value) != 1) {
    fail(messages, cat("TIFF has no ", name, " tag"));
  }
  return value;
}

// Copies a decoded block (strip or tile) of block_width x block_rows pixels whose top-left pixel
// is (x0, y0), clipped to the image.
void copy_block(const std::byte* block, std::uint32_t block_width, std::uint32_t block_rows,
                std::uint32_t x0, std::uint32_t y0, std::size_t pixel_bytes, std::uint32_t width,
                std::uint32_t height, std::byte* image) {
  const std::uint32_t columns = std::min(block_width, width - x0);
  const std::uint32_t rows = std::min(block_rows, height - y0);
  for (std::uint32_t r = 0; r < rows; ++r) {
    std::memcpy(image + (std::size_t{y0 + r} * width + x0) * pixel_bytes,
                block + std::size_t{r} * block_width * pixel_bytes, columns * pixel_bytes);
  }
}

}  // namespace

bool has_tiff_signature(std::string_view file) noexcept {
  return file.starts_with(std::string_view("II*\0", 4)) ||
         file.starts_with(std::string_view("MM\0*", 4)) ||
         file.starts_with(std::string_view("II+\0", 4)) ||
         file.starts_with(std::string_view("MM\0+", 4));
}

template <class Image>
Image decode_tiff(std::string_view bytes) {
  using Layout = PixelLayout<Image>;
  Messages messages;
  const auto options = make_options(messages);
  MemoryFile file{bytes};
  // "m": no memory mapping; the data is already in memory.
  const TiffPtr tiff(TIFFClientOpenExt("image", "rm", &file, memory_read, memory_write, memory_seek,
                                       memory_close, memory_size, memory_map, memory_unmap,
                                       options.get()));
  if (!tiff) {
    fail(messages, "not a readable TIFF");
  }
  const auto width = tag_or_fail<std::uint32_t>(tiff.get(), TIFFTAG_IMAGEWIDTH, "width", messages);
  const auto height =
      tag_or_fail<std::uint32_t>(tiff.get(), TIFFTAG_IMAGELENGTH, "height", messages);
  const auto bits =
      tag_or_fail<std::uint16_t>(tiff.get(), TIFFTAG_BITSPERSAMPLE, "bits per sample", messages);
  const auto samples = tag_or_fail<std::uint16_t>(tiff.get(), TIFFTAG_SAMPLESPERPIXEL,
                                                  "samples per pixel", messages);
  const auto format =
      tag_or_fail<std::uint16_t>(tiff.get(), TIFFTAG_SAMPLEFORMAT, "sample format", messages);
  const auto planar = tag_or_fail<std::uint16_t>(tiff.get(), TIFFTAG_PLANARCONFIG,
                                                 "planar configuration", messages);
  if (bits != Layout::kBits || samples != Layout::kSamples || format != SAMPLEFORMAT_UINT) {
    throw FormatError(cat("TIFF has ", samples, " sample(s) of ", bits, "-bit ",
                          format == SAMPLEFORMAT_UINT ? "unsigned" : "non-unsigned",
                          " values per pixel, not a ", Layout::kWhat));
  }
  if (samples > 1 && planar != PLANARCONFIG_CONTIG) {
    throw FormatError("TIFF stores colour planes separately, which is not supported");
  }
  if constexpr (Layout::kSamples == 3) {
    const auto photometric =
        tag_or_fail<std::uint16_t>(tiff.get(), TIFFTAG_PHOTOMETRIC, "photometric", messages);
    if (photometric != PHOTOMETRIC_RGB) {
      throw FormatError(cat("TIFF photometric interpretation is ", photometric, ", not RGB"));
    }
  }
  constexpr std::size_t kPixelBytes = Layout::kSamples * Layout::kBits / 8;
  check_image_size(width, height, kPixelBytes, bytes.size());

  Image image;
  image.width = width;
  image.height = height;
  auto& values = Layout::values(image);
  values.resize(std::size_t{width} * height * Layout::kSamples);
  auto* out = reinterpret_cast<std::byte*>(values.data());
  if (TIFFIsTiled(tiff.get())) {
    const auto tile_width =
        tag_or_fail<std::uint32_t>(tiff.get(), TIFFTAG_TILEWIDTH, "tile width", messages);
    const auto tile_rows =
        tag_or_fail<std::uint32_t>(tiff.get(), TIFFTAG_TILELENGTH, "tile length", messages);
    const tmsize_t tile_bytes = TIFFTileSize(tiff.get());
    if (tile_bytes <= 0 || tile_width == 0 || tile_rows == 0 ||
        static_cast<std::uint64_t>(tile_bytes) !=
            std::uint64_t{tile_width} * tile_rows * kPixelBytes) {
      fail(messages, "TIFF tile size is inconsistent");
    }
    std::vector<std::byte> block(static_cast<std::size_t>(tile_bytes));
    for (std::uint32_t y = 0; y < height; y += tile_rows) {
      for (std::uint32_t x = 0; x < width; x += tile_width) {
        if (TIFFReadTile(tiff.get(), block.data(), x, y, 0, 0) < 0) {
          fail(messages, cat("cannot decode the TIFF tile at (", x, ", ", y, ")"));
        }
        copy_block(block.data(), tile_width, tile_rows, x, y, kPixelBytes, width, height, out);
      }
    }
  } else {
    const auto rows_per_strip = std::min(
        height,
        tag_or_fail<std::uint32_t>(tiff.get(), TIFFTAG_ROWSPERSTRIP, "rows per strip", messages));
    if (rows_per_strip == 0) {
      throw FormatError("TIFF declares 0 rows per strip");
    }
    for (std::uint32_t y = 0, strip = 0; y < height; y += rows_per_strip, ++strip) {
      const std::uint32_t rows = std::min(rows_per_strip, height - y);
      // Strips are decoded straight into the image: strip `strip` covers rows y .. y + rows.
      const tmsize_t want = static_cast<tmsize_t>(std::uint64_t{rows} * width * kPixelBytes);
      const tmsize_t got =
          TIFFReadEncodedStrip(tiff.get(), strip, out + std::size_t{y} * width * kPixelBytes, want);
      if (got != want) {
        fail(messages, cat("cannot decode TIFF strip ", strip, " (rows ", y, " to ", y + rows - 1,
                           got < 0 ? ")" : cat("): got ", got, " of ", want, " bytes")));
      }
    }
  }
  return image;
}

template DepthImage16 decode_tiff<DepthImage16>(std::string_view);
template RgbImage8 decode_tiff<RgbImage8>(std::string_view);

void write_tiff_file(const std::filesystem::path& path, const DepthImage16& image) {
  Messages messages;
  const auto options = make_options(messages);
  const auto fail_write = [&](std::string_view problem) {
    std::error_code ignored;
    std::filesystem::remove(path, ignored);
    throw FileError(path, messages.first_error.empty() ? std::string(problem)
                                                       : cat(problem, ": ", messages.first_error));
  };
  TiffPtr tiff(TIFFOpenExt(path.c_str(), "w", options.get()));
  if (!tiff) {
    throw FileError(path, messages.first_error.empty()
                              ? std::string("cannot open for writing")
                              : cat("cannot open for writing: ", messages.first_error));
  }
  const bool tagged =
      TIFFSetField(tiff.get(), TIFFTAG_IMAGEWIDTH, image.width) == 1 &&
      TIFFSetField(tiff.get(), TIFFTAG_IMAGELENGTH, image.height) == 1 &&
      TIFFSetField(tiff.get(), TIFFTAG_BITSPERSAMPLE, 16) == 1 &&
      TIFFSetField(tiff.get(), TIFFTAG_SAMPLESPERPIXEL, 1) == 1 &&
      TIFFSetField(tiff.get(), TIFFTAG_SAMPLEFORMAT, SAMPLEFORMAT_UINT) == 1 &&
      TIFFSetField(tiff.get(), TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK) == 1 &&
      TIFFSetField(tiff.get(), TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG) == 1 &&
      TIFFSetField(tiff.get(), TIFFTAG_ORIENTATION, ORIENTATION_TOPLEFT) == 1 &&
      TIFFSetField(tiff.get(), TIFFTAG_COMPRESSION, COMPRESSION_NONE) == 1 &&
      TIFFSetField(tiff.get(), TIFFTAG_ROWSPERSTRIP, TIFFDefaultStripSize(tiff.get(), 0)) == 1;
  if (!tagged) {
    tiff.reset();
    fail_write("cannot set the TIFF tags");
  }
  std::vector<std::uint16_t> row(image.width);
  for (std::uint32_t v = 0; v < image.height; ++v) {
    std::copy_n(image.depth.begin() + std::size_t{v} * image.width, image.width, row.begin());
    if (TIFFWriteScanline(tiff.get(), row.data(), v, 0) != 1) {
      tiff.reset();
      fail_write(cat("cannot write TIFF row ", v));
    }
  }
  if (TIFFWriteDirectory(tiff.get()) != 1) {
    tiff.reset();
    fail_write("cannot write the TIFF directory");
  }
  tiff.reset();
  if (!messages.first_error.empty()) {
    fail_write("write failed");
  }
}

}  // namespace sc::io::detail
