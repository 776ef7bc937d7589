#include "sensorclouds/ros2/cdr.hpp"

#include <dds/ddsi/ddsi_cdrstream.h>
#include <fmt/format.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

namespace sc::ros2 {

namespace {
constexpr std::uint32_t kXcdr1 = 1;  // CDR_ENC_VERSION_1
constexpr std::size_t kHeader = 4;
}  // namespace

Time to_time(double seconds) {
  double whole = std::floor(seconds);
  auto ns = static_cast<std::int64_t>(std::llround((seconds - whole) * 1e9));
  if (ns >= 1'000'000'000) {
    ns -= 1'000'000'000;
    whole += 1.0;
  }
  return {static_cast<std::int32_t>(whole), static_cast<std::uint32_t>(ns)};
}

namespace detail {

void validate(std::span<const std::byte> bytes, const dds_topic_descriptor_t& type,
              std::string_view ros_name, std::vector<std::byte>& scratch);

void free_sample(void* sample, const dds_topic_descriptor_t& type) {
  dds_stream_free_sample(sample, type.m_ops);
  std::memset(sample, 0, type.m_size);
}

void decode(std::span<const std::byte> bytes, const dds_topic_descriptor_t& type,
            std::string_view ros_name, void* sample, std::vector<std::byte>& scratch) {
  try {
    validate(bytes, type, ros_name, scratch);
  } catch (const CdrError&) {
    free_sample(sample, type);  // what it held is gone: it is empty
    throw;
  }
  dds_istream_t is;
  dds_istream_init(&is, static_cast<std::uint32_t>(scratch.size()), scratch.data(), kXcdr1);
  dds_stream_read(&is, static_cast<char*>(sample), type.m_ops);
  dds_istream_fini(&is);
}

// Copies the message's CDR into `scratch` (in this machine's byte order) and checks it against
// its type; `scratch` then holds the message without padding.
void validate(std::span<const std::byte> bytes, const dds_topic_descriptor_t& type,
              std::string_view ros_name, std::vector<std::byte>& scratch) {
  if (bytes.size() < kHeader)
    throw CdrError(fmt::format("{}: {} bytes, shorter than the 4-byte encapsulation header",
                               ros_name, bytes.size()));
  if (bytes.size() - kHeader > std::numeric_limits<std::uint32_t>::max())
    throw CdrError(fmt::format("{}: {} bytes, more than CDR can hold", ros_name, bytes.size()));
  const auto id = static_cast<unsigned>((std::to_integer<unsigned>(bytes[0]) << 8) |
                                        std::to_integer<unsigned>(bytes[1]));
  bool big_endian = false;
  if (id == 0x0000) {
    big_endian = true;
  } else if (id != 0x0001) {
    throw CdrError(fmt::format(
        "{}: encapsulation {:#06x} is not plain CDR (00 00 big-endian or 00 01 little-endian)",
        ros_name, id));
  }
  if (bytes.size() == kHeader)
    throw CdrError(fmt::format("{}: the encapsulation header and no message", ros_name));
  // Cyclone validates (and byte-swaps, for the other endianness) in place: on a copy.
  scratch.assign(bytes.begin() + kHeader, bytes.end());
  const auto size = static_cast<std::uint32_t>(scratch.size());
  std::uint32_t used = 0;
  constexpr bool kLittleHost = std::endian::native == std::endian::little;
  const bool swap = big_endian == kLittleHost;
  if (dds_stream_normalize_data(reinterpret_cast<char*>(scratch.data()), &used, size, swap, kXcdr1,
                                type.m_ops) == nullptr) {
    throw CdrError(fmt::format(
        "{}: {} bytes of CDR that do not hold a {} (a length or count past the end, or a "
        "boolean other than 0 or 1)",
        ros_name, size, type.m_typename));
  }
  // What follows the message may only be the padding to a multiple of 4.
  if (size - used >= 4)
    throw CdrError(
        fmt::format("{}: {} bytes after the message's {} (expected at most 3 of "
                    "padding)",
                    ros_name, size - used, used));
  scratch.resize(used);
}

void encode(const void* sample, const dds_topic_descriptor_t& type, std::vector<std::byte>& out) {
  dds_ostreamLE_t os;
  dds_ostreamLE_init(&os, 0, kXcdr1);
  dds_stream_writeLE(&os, static_cast<const char*>(sample), type.m_ops);
  const std::size_t n = os.x.m_index;
  out.resize(kHeader + ((n + 3) & ~std::size_t{3}));
  std::fill(out.begin(), out.end(), std::byte{0});
  out[1] = std::byte{1};
  if (n > 0) std::memcpy(out.data() + kHeader, os.x.m_buffer, n);
  dds_ostreamLE_fini(&os);
}

}  // namespace detail
}  // namespace sc::ros2
