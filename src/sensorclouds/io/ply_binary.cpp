// format binary_little_endian / binary_big_endian: element items one after the other, properties
// packed in header order; a list is its count followed by that many values. Nothing may follow
// the last element.
#include <algorithm>
#include <bit>
#include <cstring>
#include <string>

#include "sensorclouds/io/ply_detail.hpp"

namespace sc::io::detail {
namespace {

static_assert(std::endian::native == std::endian::little,
              "PLY columns are kept in host order, and this code assumes a little-endian host");

void reverse_bytes(std::byte* bytes, std::size_t size) {
  std::reverse(bytes, bytes + size);
}

class BinaryDecoder {
 public:
  BinaryDecoder(std::string_view data, const PlyHeader& header)
      : data_(data), header_(header), swap_(header.format == PlyFormat::kBinaryBigEndian) {}

  PlyCloud run() {
    check_size();
    PlyCloud cloud = make_vertex_cloud(header_);
    for (std::size_t e = 0; e < header_.elements.size(); ++e) {
      const PlyElement& element = header_.elements[e];
      const std::vector<std::byte*> targets = element_targets(header_, e, cloud);
      if (element.has_lists()) {
        decode_items_with_lists(element, targets);
      } else {
        decode_fixed_items(element, targets);
      }
    }
    if (pos_ != data_.size()) {
      throw FormatError(cat(data_.size() - pos_,
                            " bytes follow the last element (do the element counts match the "
                            "data?)"));
    }
    return cloud;
  }

 private:
  // The least the declared elements can take (lists empty) must fit in the file before any
  // column is allocated.
  void check_size() const {
    std::optional<std::uint64_t> needed = 0;
    for (const PlyElement& element : header_.elements) {
      const auto bytes = checked_mul(element.count, element.min_item_bytes());
      needed = needed && bytes ? checked_add(*needed, *bytes) : std::nullopt;
    }
    if (!needed || *needed > data_.size()) {
      throw FormatError(cat("data truncated: the header's elements need at least ",
                            needed ? cat(*needed) : std::string("2^64"), " bytes but only ",
                            data_.size(), " bytes follow it"));
    }
  }

  void decode_fixed_items(const PlyElement& element, const std::vector<std::byte*>& targets) {
    const std::uint64_t item_bytes = element.min_item_bytes();
    const std::uint64_t total = element.count * item_bytes;  // bounded by check_size
    if (total > data_.size() - pos_) {
      throw FormatError(cat("data truncated: element ", in_quotes(element.name), " declares ",
                            element.count, " items of ", item_bytes, " bytes but only ",
                            data_.size() - pos_, " bytes are left"));
    }
    const auto* base = reinterpret_cast<const std::byte*>(data_.data() + pos_);
    std::size_t offset = 0;
    for (std::size_t p = 0; p < element.properties.size(); ++p) {
      const std::size_t size = ply_type_size(element.properties[p].type);
      if (std::byte* out = targets[p]; out != nullptr) {
        for (std::size_t item = 0; item < element.count; ++item) {
          std::memcpy(out + item * size, base + item * item_bytes + offset, size);
          if (swap_) {
            reverse_bytes(out + item * size, size);
          }
        }
      }
      offset += size;
    }
    pos_ += static_cast<std::size_t>(total);
  }

  void decode_items_with_lists(const PlyElement& element, const std::vector<std::byte*>& targets) {
    for (std::uint64_t item = 0; item < element.count; ++item) {
      for (std::size_t p = 0; p < element.properties.size(); ++p) {
        const PlyProperty& property = element.properties[p];
        if (!property.is_list) {
          const std::size_t size = ply_type_size(property.type);
          const std::byte* in = take(size, element, item);
          if (std::byte* out = targets[p]; out != nullptr) {
            std::memcpy(out + item * size, in, size);
            if (swap_) {
              reverse_bytes(out + item * size, size);
            }
          }
          continue;
        }
        const std::size_t count_size = ply_type_size(property.count_type);
        std::byte count_bytes[8] = {};
        std::memcpy(count_bytes, take(count_size, element, item), count_size);
        if (swap_) {
          reverse_bytes(count_bytes, count_size);
        }
        const std::int64_t count = visit_ply_type(property.count_type, [&](auto zero) {
          std::memcpy(&zero, count_bytes, sizeof(zero));
          return static_cast<std::int64_t>(zero);
        });
        if (count < 0) {
          throw FormatError(cat("negative list count ", count, " for property ",
                                in_quotes(property.name), " of element ", in_quotes(element.name),
                                " item ", item));
        }
        const auto bytes =
            checked_mul(static_cast<std::uint64_t>(count), ply_type_size(property.type));
        if (!bytes || *bytes > data_.size() - pos_) {
          throw FormatError(cat("data truncated: list ", in_quotes(property.name), " of element ",
                                in_quotes(element.name), " item ", item, " declares ", count,
                                " values but only ", data_.size() - pos_, " bytes are left"));
        }
        pos_ += static_cast<std::size_t>(*bytes);
      }
    }
  }

  // `size` bytes at the current position, or a truncation error naming the item.
  const std::byte* take(std::size_t size, const PlyElement& element, std::uint64_t item) {
    if (size > data_.size() - pos_) {
      throw FormatError(cat("data truncated in element ", in_quotes(element.name), " item ", item,
                            " of ", element.count));
    }
    const auto* at = reinterpret_cast<const std::byte*>(data_.data() + pos_);
    pos_ += size;
    return at;
  }

  std::string_view data_;
  const PlyHeader& header_;
  bool swap_;
  std::size_t pos_ = 0;
};

}  // namespace

PlyCloud decode_ply_binary(std::string_view data, const PlyHeader& header) {
  return BinaryDecoder(data, header).run();
}

void encode_ply_binary(const PlyCloud& cloud, bool big_endian, std::string& out) {
  const auto columns = cloud.columns();
  std::size_t vertex_bytes = 0;
  for (const PlyColumn& column : columns) {
    vertex_bytes += ply_type_size(column.type);
  }
  const std::size_t start = out.size();
  out.resize(start + cloud.size() * vertex_bytes);
  auto* base = reinterpret_cast<std::byte*>(out.data() + start);
  std::size_t offset = 0;
  for (const PlyColumn& column : columns) {
    const std::size_t size = ply_type_size(column.type);
    for (std::size_t vertex = 0; vertex < cloud.size(); ++vertex) {
      std::byte* to = base + vertex * vertex_bytes + offset;
      std::memcpy(to, column.data.data() + vertex * size, size);
      if (big_endian) {
        reverse_bytes(to, size);
      }
    }
    offset += size;
  }
}

}  // namespace sc::io::detail
