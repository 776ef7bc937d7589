// MCAP files (mcap.dev, format version 0), the container rosbag2 records into by default since
// ROS 2 Iron: the schemas, channels and messages of a recording, chunks uncompressed or
// compressed with zstd or lz4 (LZ4 frames). The reader walks the data section once when it
// opens the file (the summary is not needed) and keeps an index of every message: where it is
// and when it was logged. Chunks are decompressed when a message in them is read (the last one
// is kept). Anything that does not hold together (a record longer than what is left, a chunk
// whose size or CRC disagrees, a message on a channel never declared) is an McapError naming
// the file and the byte offset.
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <map>
#include <memory>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

namespace sc::io {

class McapError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct McapSchema {
  std::uint16_t id = 0;
  std::string name;      // "sensor_msgs/msg/PointCloud2"
  std::string encoding;  // "ros2msg", "ros2idl", ...
  std::string data;      // the message definition
};

struct McapChannel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;  // 0: none
  std::string topic;
  std::string message_encoding;  // "cdr" for ROS 2
  std::map<std::string, std::string> metadata;
};

struct McapMessageRef {
  std::uint16_t channel = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time_ns = 0;
  std::uint64_t publish_time_ns = 0;
  std::int64_t chunk = -1;   // index into the chunks, or -1: in the file itself
  std::uint64_t offset = 0;  // of the message's data: in the decompressed chunk or the file
  std::uint64_t size = 0;
};

class McapReader {
 public:
  /// Opens and indexes the file. Throws McapError (or io::FileError when it cannot be read).
  explicit McapReader(const std::filesystem::path& file);
  ~McapReader();
  McapReader(const McapReader&) = delete;
  McapReader& operator=(const McapReader&) = delete;

  const std::filesystem::path& path() const { return path_; }
  const std::string& profile() const { return profile_; }  // "ros2" for rosbag2
  const std::map<std::uint16_t, McapSchema>& schemas() const { return schemas_; }
  const std::map<std::uint16_t, McapChannel>& channels() const { return channels_; }
  /// Every message, in file order.
  std::span<const McapMessageRef> messages() const { return messages_; }
  /// The channel of a topic, or null.
  const McapChannel* channel(std::string_view topic) const;
  /// The schema of a channel, or null.
  const McapSchema* schema_of(const McapChannel& c) const;
  /// A message's bytes; valid until the next read() (which may decompress another chunk).
  /// Throws McapError for a chunk that does not decompress to what it declares.
  std::span<const std::byte> read(const McapMessageRef& m);
  /// Where a damaged file stops making sense (a truncated recording: its last record cut off,
  /// no closing magic), or empty. The messages before that point are indexed and readable.
  const std::string& damage() const { return damage_; }

 private:
  struct Chunk {
    std::uint64_t at = 0;              // the chunk record's byte in the file (for messages)
    std::uint64_t records_offset = 0;  // in the file
    std::uint64_t records_size = 0;    // compressed
    std::uint64_t uncompressed_size = 0;
    std::uint32_t uncompressed_crc = 0;
    std::string compression;
  };
  void index();
  void index_records(std::span<const std::byte> records, std::uint64_t base, std::int64_t chunk);
  std::vector<std::byte> decompress(const Chunk& c) const;

  std::filesystem::path path_;
  std::span<const std::byte> file_;  // the whole file, mapped
  std::string damage_;
  std::string profile_;
  std::map<std::uint16_t, McapSchema> schemas_;
  std::map<std::uint16_t, McapChannel> channels_;
  std::vector<McapMessageRef> messages_;
  std::vector<Chunk> chunks_;
  std::int64_t cached_chunk_ = -1;
  std::vector<std::byte> cached_;
};

/// Writes MCAP files (for tests and for recording): the header, then schemas, channels and
/// messages, optionally in chunks of about `chunk_bytes` compressed with "zstd", "lz4" or "",
/// then the data end and footer (no summary: readers that need one rebuild it).
class McapWriter {
 public:
  McapWriter(const std::filesystem::path& file, std::string profile, std::string compression = "",
             std::size_t chunk_bytes = 1 << 20);
  ~McapWriter();
  std::uint16_t add_schema(std::string name, std::string encoding, std::string data);
  std::uint16_t add_channel(std::uint16_t schema, std::string topic, std::string encoding);
  void write(std::uint16_t channel, std::uint64_t log_time_ns, std::span<const std::byte> data);
  /// Finishes the file; the destructor does it too (ignoring errors).
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace sc::io
