// DATA binary (point after point, fields packed in FIELDS order) and DATA binary_compressed
// (uint32 compressed size, uint32 uncompressed size, then LZF data that decompresses to the
// columns one after the other: all points' values of field 0, then of field 1, ...).
//
// Bytes after the declared data are ignored, as PCL does: its writer pads binary_compressed
// files with zeros (the real files in the test data end with ~3.9 kB of them).
#include <liblzf/lzf.h>

#include <bit>
#include <cstring>
#include <limits>
#include <string>

#include "sensorclouds/io/pcd_detail.hpp"

namespace sc::io::detail {
namespace {

// PCD files store values in the writer's byte order, which is little-endian in practice; this
// code copies bytes as they are, so it only runs where that is the native order.
static_assert(std::endian::native == std::endian::little, "PCD I/O assumes a little-endian host");

// LZF's longest back-reference takes 3 bytes and expands to 264, so no valid stream grows more
// than this; a larger declared ratio is corrupt and must not cost an allocation.
constexpr std::uint64_t kLzfMaxExpansion = 88;
constexpr std::size_t kSizeFieldsBytes = 8;

std::uint32_t read_u32(const char* bytes) {
  std::uint32_t value = 0;
  std::memcpy(&value, bytes, sizeof(value));
  return value;
}

void append_u32(std::string& out, std::uint32_t value) {
  char bytes[sizeof(value)];
  std::memcpy(bytes, &value, sizeof(value));
  out.append(bytes, sizeof(bytes));
}

std::uint64_t point_bytes(const PcdHeader& header) {
  std::uint64_t bytes = 0;
  for (const PcdField& field : header.fields) {
    bytes += field.bytes_per_point();
  }
  return bytes;
}

std::string truncated_message(const PcdHeader& header, std::uint64_t needed, std::size_t found) {
  return cat("data truncated: header declares ", header.points, " points of ", point_bytes(header),
             " bytes (", needed, " bytes) but only ", found, " bytes follow");
}

void resize_columns(PcdHeader& header) {
  for (PcdField& field : header.fields) {
    field.data.resize(static_cast<std::size_t>(header.points * field.bytes_per_point()));
  }
}

// The columns are exactly the uncompressed binary_compressed payload, in order.
void split_columns(const std::byte* payload, PcdHeader& header) {
  resize_columns(header);
  for (PcdField& field : header.fields) {
    if (field.data.empty()) {
      continue;
    }
    std::memcpy(field.data.data(), payload, field.data.size());
    payload += field.data.size();
  }
}

struct CompressedSizes {
  std::uint32_t compressed;
  std::uint32_t uncompressed;
};

// Validates the two size fields against the file and the header before anything is allocated.
CompressedSizes read_compressed_sizes(std::string_view data, const PcdHeader& header,
                                      std::uint64_t needed) {
  if (data.size() < kSizeFieldsBytes) {
    throw FormatError(cat("data truncated: binary_compressed data needs 8 bytes of sizes but only ",
                          data.size(), " bytes follow the header"));
  }
  const CompressedSizes sizes{read_u32(data.data()), read_u32(data.data() + 4)};
  const std::size_t available = data.size() - kSizeFieldsBytes;
  if (sizes.compressed > available) {
    throw FormatError(cat("compressed size ", sizes.compressed, " exceeds the file (only ",
                          available, " bytes follow the size fields)"));
  }
  if (sizes.uncompressed != needed) {
    throw FormatError(cat("uncompressed size ", sizes.uncompressed,
                          " does not match the header: ", header.points, " points of ",
                          point_bytes(header), " bytes need ", needed));
  }
  if (sizes.uncompressed > std::uint64_t{sizes.compressed} * kLzfMaxExpansion) {
    throw FormatError(cat("uncompressed size ", sizes.uncompressed, " is impossible for ",
                          sizes.compressed, " bytes of LZF data"));
  }
  return sizes;
}

std::vector<std::byte> lzf_decode(const char* in, std::uint32_t in_size, std::uint32_t out_size) {
  std::vector<std::byte> out(out_size);
  // liblzf checks every back-reference and length against both buffers and returns 0 on error.
  const unsigned decoded = lzf_decompress(in, in_size, out.data(), out_size);
  if (decoded == 0) {
    throw FormatError(cat("corrupt LZF data: it does not decompress to the ", out_size,
                          " bytes the header needs"));
  }
  if (decoded != out_size) {
    throw FormatError(cat("LZF data decompresses to ", decoded, " bytes, not ", out_size));
  }
  return out;
}

std::string lzf_encode(const std::byte* in, std::uint32_t size) {
  // LZF output can exceed its input by up to ~4%; give it that room plus slack for tiny inputs.
  std::string out(std::size_t{size} + size / 16 + 64, '\0');
  const unsigned written = lzf_compress(in, size, out.data(), static_cast<unsigned>(out.size()));
  if (written == 0) {
    throw FormatError("LZF compression failed");
  }
  out.resize(written);
  return out;
}

}  // namespace

void decode_binary(std::string_view data, PcdHeader& header) {
  const std::uint64_t needed = declared_data_bytes(header);
  if (needed > data.size()) {
    throw FormatError(truncated_message(header, needed, data.size()));
  }
  resize_columns(header);
  const std::size_t stride = static_cast<std::size_t>(point_bytes(header));
  std::size_t offset = 0;
  for (PcdField& field : header.fields) {
    const std::size_t bytes = field.bytes_per_point();
    for (std::size_t point = 0; point < header.points; ++point) {
      std::memcpy(field.data.data() + point * bytes, data.data() + point * stride + offset, bytes);
    }
    offset += bytes;
  }
}

void decode_binary_compressed(std::string_view data, PcdHeader& header) {
  const std::uint64_t needed = declared_data_bytes(header);
  const CompressedSizes sizes = read_compressed_sizes(data, header, needed);
  if (needed == 0) {
    resize_columns(header);
    return;
  }
  const std::vector<std::byte> payload =
      lzf_decode(data.data() + kSizeFieldsBytes, sizes.compressed, sizes.uncompressed);
  split_columns(payload.data(), header);
}

void encode_binary(const PcdCloud& cloud, std::string& out) {
  const std::size_t stride = cloud.bytes_per_point();
  const std::size_t start = out.size();
  out.resize(start + cloud.size() * stride);
  std::size_t offset = start;
  for (const PcdField& field : cloud.fields()) {
    const std::size_t bytes = field.bytes_per_point();
    for (std::size_t point = 0; point < cloud.size(); ++point) {
      std::memcpy(out.data() + offset + point * stride, field.data.data() + point * bytes, bytes);
    }
    offset += bytes;
  }
}

void encode_binary_compressed(const PcdCloud& cloud, std::string& out) {
  const std::uint64_t total = std::uint64_t{cloud.size()} * cloud.bytes_per_point();
  if (total > std::numeric_limits<std::uint32_t>::max()) {
    throw FormatError(
        cat("binary_compressed cannot hold ", total, " bytes of data (its sizes are 32-bit)"));
  }
  std::vector<std::byte> payload;
  payload.reserve(static_cast<std::size_t>(total));
  for (const PcdField& field : cloud.fields()) {
    payload.insert(payload.end(), field.data.begin(), field.data.end());
  }
  const auto size = static_cast<std::uint32_t>(total);
  const std::string compressed = size == 0 ? std::string() : lzf_encode(payload.data(), size);
  if (compressed.size() > std::numeric_limits<std::uint32_t>::max()) {
    throw FormatError(cat("binary_compressed cannot hold ", compressed.size(),
                          " bytes of LZF data (its sizes are 32-bit)"));
  }
  append_u32(out, static_cast<std::uint32_t>(compressed.size()));
  append_u32(out, size);
  out += compressed;
}

}  // namespace sc::io::detail
