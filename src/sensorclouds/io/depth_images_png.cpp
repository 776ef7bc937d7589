// PNG through libpng, in memory. libpng reports errors by longjmp; every function that calls into
// it sets its jump point first and keeps no C++ object with a destructor between that point and
// libpng, so a jump skips nothing that needs cleaning up.
#include <png.h>

#include <csetjmp>
#include <cstring>
#include <vector>

#include "sensorclouds/io/depth_images_detail.hpp"

namespace sc::io::detail {
namespace {

struct PngState {
  std::string_view input;
  std::size_t pos = 0;
  std::string* output = nullptr;
  char error[256] = {};
};

void on_error(png_structp png, png_const_charp message) {
  auto* state = static_cast<PngState*>(png_get_error_ptr(png));
  std::snprintf(state->error, sizeof(state->error), "%s", message);
  png_longjmp(png, 1);
}

void on_warning(png_structp, png_const_charp) {}

void read_bytes(png_structp png, png_bytep out, std::size_t size) {
  auto* state = static_cast<PngState*>(png_get_io_ptr(png));
  if (size > state->input.size() - state->pos) {
    png_error(png, "unexpected end of file");
  }
  std::memcpy(out, state->input.data() + state->pos, size);
  state->pos += size;
}

void write_bytes(png_structp png, png_bytep bytes, std::size_t size) {
  auto* state = static_cast<PngState*>(png_get_io_ptr(png));
  bool appended = true;
  try {
    state->output->append(reinterpret_cast<const char*>(bytes), size);
  } catch (...) {
    appended = false;
  }
  if (!appended) {
    png_error(png, "out of memory");
  }
}

void flush_nothing(png_structp) {}

struct Header {
  png_uint_32 width = 0;
  png_uint_32 height = 0;
  int bit_depth = 0;
  int color_type = 0;
};

class PngReader {
 public:
  explicit PngReader(std::string_view input) {
    state_.input = input;
    png_ = png_create_read_struct(PNG_LIBPNG_VER_STRING, &state_, on_error, on_warning);
    if (png_ != nullptr) {
      info_ = png_create_info_struct(png_);
    }
    if (png_ == nullptr || info_ == nullptr) {
      throw std::bad_alloc();
    }
  }
  ~PngReader() { png_destroy_read_struct(&png_, &info_, nullptr); }
  PngReader(const PngReader&) = delete;
  PngReader& operator=(const PngReader&) = delete;

  bool read_header(Header& header) {
    if (setjmp(png_jmpbuf(png_))) {
      return false;
    }
    png_set_read_fn(png_, &state_, read_bytes);
    png_read_info(png_, info_);
    header.width = png_get_image_width(png_, info_);
    header.height = png_get_image_height(png_, info_);
    header.bit_depth = png_get_bit_depth(png_, info_);
    header.color_type = png_get_color_type(png_, info_);
    if (header.bit_depth == 16) {
      png_set_swap(png_);  // PNG stores 16-bit samples big-endian; this host is little-endian
    }
    png_set_interlace_handling(png_);
    png_read_update_info(png_, info_);
    return true;
  }

  bool read_rows(png_bytepp rows) {
    if (setjmp(png_jmpbuf(png_))) {
      return false;
    }
    png_read_image(png_, rows);
    png_read_end(png_, nullptr);
    return true;
  }

  std::size_t row_bytes() const { return png_get_rowbytes(png_, info_); }
  const char* error() const { return state_.error; }

 private:
  PngState state_;
  png_structp png_ = nullptr;
  png_infop info_ = nullptr;
};

class PngWriter {
 public:
  explicit PngWriter(std::string& output) {
    state_.output = &output;
    png_ = png_create_write_struct(PNG_LIBPNG_VER_STRING, &state_, on_error, on_warning);
    if (png_ != nullptr) {
      info_ = png_create_info_struct(png_);
    }
    if (png_ == nullptr || info_ == nullptr) {
      throw std::bad_alloc();
    }
  }
  ~PngWriter() { png_destroy_write_struct(&png_, &info_); }
  PngWriter(const PngWriter&) = delete;
  PngWriter& operator=(const PngWriter&) = delete;

  bool write(png_uint_32 width, png_uint_32 height, png_bytepp rows) {
    if (setjmp(png_jmpbuf(png_))) {
      return false;
    }
    png_set_write_fn(png_, &state_, write_bytes, flush_nothing);
    png_set_IHDR(png_, info_, width, height, 16, PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
                 PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png_, info_);
    png_set_swap(png_);
    png_write_image(png_, rows);
    png_write_end(png_, nullptr);
    return true;
  }

  const char* error() const { return state_.error; }

 private:
  PngState state_;
  png_structp png_ = nullptr;
  png_infop info_ = nullptr;
};

std::string_view color_name(int color_type) {
  switch (color_type) {
    case PNG_COLOR_TYPE_GRAY:
      return "grey";
    case PNG_COLOR_TYPE_GRAY_ALPHA:
      return "grey+alpha";
    case PNG_COLOR_TYPE_RGB:
      return "RGB";
    case PNG_COLOR_TYPE_RGB_ALPHA:
      return "RGBA";
    case PNG_COLOR_TYPE_PALETTE:
      return "palette";
    default:
      return "unknown colour type";
  }
}

}  // namespace

bool has_png_signature(std::string_view file) noexcept {
  return file.starts_with("\x89PNG\r\n\x1a\n");
}

template <class Image>
Image decode_png(std::string_view file) {
  using Layout = PixelLayout<Image>;
  constexpr int kWantedColor = Layout::kSamples == 1 ? PNG_COLOR_TYPE_GRAY : PNG_COLOR_TYPE_RGB;
  PngReader reader(file);
  Header header;
  if (!reader.read_header(header)) {
    throw FormatError(cat("not a readable PNG: ", reader.error()));
  }
  if (header.color_type != kWantedColor || header.bit_depth != static_cast<int>(Layout::kBits)) {
    throw FormatError(cat("PNG is ", header.bit_depth, "-bit ", color_name(header.color_type),
                          ", not a ", Layout::kWhat));
  }
  constexpr std::size_t kPixelBytes = Layout::kSamples * Layout::kBits / 8;
  check_image_size(header.width, header.height, kPixelBytes, file.size());
  if (reader.row_bytes() != std::size_t{header.width} * kPixelBytes) {
    throw FormatError("PNG row size is inconsistent");
  }
  Image image;
  image.width = header.width;
  image.height = header.height;
  auto& values = Layout::values(image);
  values.resize(std::size_t{header.width} * header.height * Layout::kSamples);
  std::vector<png_bytep> rows(header.height);
  for (std::size_t v = 0; v < rows.size(); ++v) {
    rows[v] = reinterpret_cast<png_bytep>(values.data()) + v * header.width * kPixelBytes;
  }
  if (!reader.read_rows(rows.data())) {
    throw FormatError(cat("cannot decode the PNG image data: ", reader.error()));
  }
  return image;
}

template DepthImage16 decode_png<DepthImage16>(std::string_view);
template RgbImage8 decode_png<RgbImage8>(std::string_view);

std::string encode_png(const DepthImage16& image) {
  std::string output;
  std::vector<std::uint16_t> copy = image.depth;  // libpng wants non-const rows
  std::vector<png_bytep> rows(image.height);
  for (std::size_t v = 0; v < rows.size(); ++v) {
    rows[v] = reinterpret_cast<png_bytep>(copy.data() + v * image.width);
  }
  PngWriter writer(output);
  if (!writer.write(image.width, image.height, rows.data())) {
    throw FormatError(cat("cannot encode PNG: ", writer.error()));
  }
  return output;
}

}  // namespace sc::io::detail
