#include "sensorclouds/io/mcap.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <lz4frame.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include <cstring>
#include <fstream>

#include "sensorclouds/io/pcd.hpp"

namespace sc::io {

namespace {

constexpr char kMagic[] = "\x89MCAP0\r\n";
constexpr std::size_t kMagicSize = 8;

enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kDataEnd = 0x0f,
};

// Reads the fields of one record's content; every read checks what is left.
class Fields {
 public:
  Fields(std::span<const std::byte> b, const McapReader& r, std::uint64_t at, const char* record)
      : b_(b), reader_(r), at_(at), record_(record) {}
  template <class T>
  T num() {
    need(sizeof(T));
    T v;
    std::memcpy(&v, b_.data() + pos_, sizeof(T));  // MCAP is little-endian, as are we
    pos_ += sizeof(T);
    return v;
  }
  std::string str() {
    const auto n = num<std::uint32_t>();
    need(n);
    std::string s(reinterpret_cast<const char*>(b_.data() + pos_), n);
    pos_ += n;
    return s;
  }
  std::span<const std::byte> bytes(std::uint64_t n) {
    need(n);
    const auto s = b_.subspan(pos_, n);
    pos_ += n;
    return s;
  }
  std::size_t pos() const { return pos_; }
  std::size_t left() const { return b_.size() - pos_; }

 private:
  void need(std::uint64_t n) const {
    if (n > b_.size() - pos_)
      throw McapError(
          fmt::format("{}: the {} record at byte {} ends inside a field ({} bytes "
                      "needed at its byte {}, {} left)",
                      reader_.path().string(), record_, at_, n, pos_, b_.size() - pos_));
  }
  std::span<const std::byte> b_;
  const McapReader& reader_;
  std::uint64_t at_;
  const char* record_;
  std::size_t pos_ = 0;
};

}  // namespace

McapReader::McapReader(const std::filesystem::path& file) : path_(file) {
  const int fd = ::open(file.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw FileError(file, fmt::format("cannot open: {}", std::strerror(errno)));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw FileError(file, "not a regular file");
  }
  const auto size = static_cast<std::size_t>(st.st_size);
  if (size > 0) {
    void* p = ::mmap(nullptr, size, PROT_READ, MAP_PRIVATE, fd, 0);
    if (p == MAP_FAILED) {
      ::close(fd);
      throw FileError(file, fmt::format("cannot map: {}", std::strerror(errno)));
    }
    file_ = {static_cast<const std::byte*>(p), size};
  }
  ::close(fd);
  try {
    index();
  } catch (...) {
    if (!file_.empty()) ::munmap(const_cast<std::byte*>(file_.data()), file_.size());
    throw;
  }
}

McapReader::~McapReader() {
  if (!file_.empty()) ::munmap(const_cast<std::byte*>(file_.data()), file_.size());
}

const McapChannel* McapReader::channel(std::string_view topic) const {
  for (const auto& [id, c] : channels_) {
    if (c.topic == topic) return &c;
  }
  return nullptr;
}

const McapSchema* McapReader::schema_of(const McapChannel& c) const {
  const auto it = schemas_.find(c.schema_id);
  return it == schemas_.end() ? nullptr : &it->second;
}

void McapReader::index() {
  if (file_.size() < kMagicSize || std::memcmp(file_.data(), kMagic, kMagicSize) != 0)
    throw McapError(
        fmt::format("{}: not an MCAP file (it does not start with MCAP's magic "
                    "bytes 89 4D 43 41 50 30 0D 0A)",
                    path_.string()));
  const bool closed =
      file_.size() >= 2 * kMagicSize &&
      std::memcmp(file_.data() + file_.size() - kMagicSize, kMagic, kMagicSize) == 0;
  std::uint64_t at = kMagicSize;
  const std::uint64_t end = closed ? file_.size() - kMagicSize : file_.size();
  bool data_end = false;
  while (at < end && !data_end) {
    if (end - at < 9) {
      damage_ = fmt::format(
          "{}: truncated: {} bytes at byte {} are less than a record's opcode "
          "and length",
          path_.string(), end - at, at);
      break;
    }
    const auto op = std::to_integer<std::uint8_t>(file_[at]);
    std::uint64_t len;
    std::memcpy(&len, file_.data() + at + 1, 8);
    if (len > end - at - 9) {
      damage_ = fmt::format(
          "{}: truncated: the record at byte {} (opcode {:#04x}) declares {} "
          "bytes, {} are left",
          path_.string(), at, op, len, end - at - 9);
      break;
    }
    const std::span<const std::byte> content = file_.subspan(at + 9, len);
    if (op == kChunk) {
      Fields f(content, *this, at, "chunk");
      f.num<std::uint64_t>();  // message start time
      f.num<std::uint64_t>();  // message end time
      Chunk c;
      c.at = at;
      c.uncompressed_size = f.num<std::uint64_t>();
      c.uncompressed_crc = f.num<std::uint32_t>();
      c.compression = f.str();
      c.records_size = f.num<std::uint64_t>();
      c.records_offset = at + 9 + f.pos();
      f.bytes(c.records_size);
      if (c.compression != "" && c.compression != "zstd" && c.compression != "lz4")
        throw McapError(
            fmt::format("{}: the chunk at byte {} is compressed with '{}' (this "
                        "reader knows zstd and lz4)",
                        path_.string(), at, c.compression));
      chunks_.push_back(c);
      const auto chunk = static_cast<std::int64_t>(chunks_.size() - 1);
      const std::vector<std::byte> records = decompress(c);
      index_records(records, 0, chunk);
    } else if (op == kDataEnd) {
      data_end = true;
    } else {
      index_records(file_.subspan(at, 9 + len), at, -1);
    }
    at += 9 + len;
  }
  if (damage_.empty() && !closed)
    damage_ = fmt::format(
        "{}: truncated: no closing magic bytes (the recording did not end "
        "cleanly); read up to byte {}",
        path_.string(), at);
}

void McapReader::index_records(std::span<const std::byte> records, std::uint64_t base,
                               std::int64_t chunk) {
  std::uint64_t at = 0;
  while (at < records.size()) {
    if (records.size() - at < 9)
      throw McapError(fmt::format("{}: {} stray bytes at the end of {} at byte {}", path_.string(),
                                  records.size() - at, chunk >= 0 ? "a chunk" : "the file",
                                  base + at));
    const auto op = std::to_integer<std::uint8_t>(records[at]);
    std::uint64_t len;
    std::memcpy(&len, records.data() + at + 1, 8);
    if (len > records.size() - at - 9)
      throw McapError(
          fmt::format("{}: the record at byte {} of {} declares {} bytes, {} are "
                      "left",
                      path_.string(), base + at, chunk >= 0 ? "a chunk" : "the file", len,
                      records.size() - at - 9));
    const std::span<const std::byte> content = records.subspan(at + 9, len);
    switch (op) {
      case kHeader: {
        Fields f(content, *this, base + at, "header");
        profile_ = f.str();
        break;
      }
      case kSchema: {
        Fields f(content, *this, base + at, "schema");
        McapSchema s;
        s.id = f.num<std::uint16_t>();
        s.name = f.str();
        s.encoding = f.str();
        const auto n = f.num<std::uint32_t>();
        const auto d = f.bytes(n);
        s.data.assign(reinterpret_cast<const char*>(d.data()), d.size());
        if (s.id != 0) schemas_[s.id] = std::move(s);  // id 0 is reserved: ignored
        break;
      }
      case kChannel: {
        Fields f(content, *this, base + at, "channel");
        McapChannel c;
        c.id = f.num<std::uint16_t>();
        c.schema_id = f.num<std::uint16_t>();
        c.topic = f.str();
        c.message_encoding = f.str();
        const auto map_bytes = f.num<std::uint32_t>();
        Fields m(f.bytes(map_bytes), *this, base + at, "channel's metadata");
        while (m.left() > 0) {
          std::string k = m.str();
          c.metadata[std::move(k)] = m.str();
        }
        if (c.schema_id != 0 && !schemas_.count(c.schema_id))
          throw McapError(
              fmt::format("{}: channel {} ('{}') at byte {} names schema {}, which "
                          "no schema record before it declares",
                          path_.string(), c.id, c.topic, base + at, c.schema_id));
        channels_[c.id] = std::move(c);
        break;
      }
      case kMessage: {
        Fields f(content, *this, base + at, "message");
        McapMessageRef m;
        m.channel = f.num<std::uint16_t>();
        m.sequence = f.num<std::uint32_t>();
        m.log_time_ns = f.num<std::uint64_t>();
        m.publish_time_ns = f.num<std::uint64_t>();
        m.chunk = chunk;
        m.offset = base + at + 9 + f.pos();
        m.size = f.left();
        if (!channels_.count(m.channel))
          throw McapError(
              fmt::format("{}: a message at byte {} on channel {}, which no channel "
                          "record before it declares",
                          path_.string(), base + at, m.channel));
        messages_.push_back(m);
        break;
      }
      default:
        break;  // indexes, statistics, attachments, metadata: not needed to play messages
    }
    at += 9 + len;
  }
}

std::vector<std::byte> McapReader::decompress(const Chunk& c) const {
  const std::uint64_t at = c.at;
  const std::span<const std::byte> in = file_.subspan(c.records_offset, c.records_size);
  std::vector<std::byte> out;
  if (c.compression.empty()) {
    if (c.uncompressed_size != c.records_size)
      throw McapError(
          fmt::format("{}: the uncompressed chunk at byte {} holds {} bytes but "
                      "declares {}",
                      path_.string(), at, c.records_size, c.uncompressed_size));
    out.assign(in.begin(), in.end());
  } else if (c.uncompressed_size > (std::uint64_t{1} << 34)) {
    throw McapError(fmt::format("{}: the chunk at byte {} declares {} bytes uncompressed",
                                path_.string(), at, c.uncompressed_size));
  } else if (c.compression == "zstd") {
    out.resize(c.uncompressed_size);
    const std::size_t n = ZSTD_decompress(out.data(), out.size(), in.data(), in.size());
    if (ZSTD_isError(n) || n != c.uncompressed_size)
      throw McapError(
          fmt::format("{}: the zstd chunk at byte {} does not decompress to its {} "
                      "bytes: {}",
                      path_.string(), at, c.uncompressed_size,
                      ZSTD_isError(n) ? ZSTD_getErrorName(n) : "another size"));
  } else {
    out.resize(c.uncompressed_size);
    LZ4F_dctx* dctx = nullptr;
    if (LZ4F_isError(LZ4F_createDecompressionContext(&dctx, LZ4F_VERSION)))
      throw McapError("cannot make an LZ4 decompression context");
    std::size_t done = 0, used = 0;
    std::size_t result = 1;
    while (result != 0 && used < in.size()) {
      std::size_t dst = out.size() - done, src = in.size() - used;
      result = LZ4F_decompress(dctx, out.data() + done, &dst, in.data() + used, &src, nullptr);
      if (LZ4F_isError(result)) break;
      done += dst;
      used += src;
      if (dst == 0 && src == 0) break;
    }
    LZ4F_freeDecompressionContext(dctx);
    if (LZ4F_isError(result) || result != 0 || done != c.uncompressed_size)
      throw McapError(
          fmt::format("{}: the lz4 chunk at byte {} does not decompress to its {} "
                      "bytes{}",
                      path_.string(), at, c.uncompressed_size,
                      LZ4F_isError(result) ? fmt::format(": {}", LZ4F_getErrorName(result)) : ""));
  }
  if (c.uncompressed_crc != 0) {
    const auto crc = static_cast<std::uint32_t>(
        crc32(0, reinterpret_cast<const Bytef*>(out.data()), static_cast<uInt>(out.size())));
    if (crc != c.uncompressed_crc)
      throw McapError(fmt::format("{}: the chunk at byte {}: CRC {:08x}, but it declares {:08x}",
                                  path_.string(), at, crc, c.uncompressed_crc));
  }
  return out;
}

std::span<const std::byte> McapReader::read(const McapMessageRef& m) {
  if (m.chunk < 0) return file_.subspan(m.offset, m.size);
  if (cached_chunk_ != m.chunk) {
    cached_ = decompress(chunks_[static_cast<std::size_t>(m.chunk)]);
    cached_chunk_ = m.chunk;
  }
  return std::span<const std::byte>(cached_).subspan(m.offset, m.size);
}

// ---- writing ------------------------------------------------------------------------------

struct McapWriter::Impl {
  std::ofstream out;
  std::filesystem::path path;
  std::string compression;
  std::size_t chunk_bytes;
  std::string chunk;  // records of the open chunk
  std::uint64_t chunk_start = 0, chunk_end = 0;
  std::uint16_t next_schema = 1, next_channel = 0;
  std::map<std::uint16_t, std::uint32_t> sequences;
  bool closed = false;

  static void put(std::string& b, const void* p, std::size_t n) {
    b.append(static_cast<const char*>(p), n);
  }
  template <class T>
  static void num(std::string& b, T v) {
    put(b, &v, sizeof v);
  }
  static void str(std::string& b, std::string_view s) {
    num(b, static_cast<std::uint32_t>(s.size()));
    put(b, s.data(), s.size());
  }
  static void record(std::string& b, std::uint8_t op, const std::string& content) {
    num(b, op);
    num(b, static_cast<std::uint64_t>(content.size()));
    put(b, content.data(), content.size());
  }
  void emit(const std::string& b) {
    out.write(b.data(), static_cast<std::streamsize>(b.size()));
    if (!out) throw FileError(path, "cannot write");
  }
  // A schema, channel or message: into the open chunk, or straight into the file.
  void add(std::uint8_t op, const std::string& content, std::uint64_t t = 0) {
    if (chunk_bytes == 0) {
      std::string b;
      record(b, op, content);
      emit(b);
      return;
    }
    if (chunk.empty()) chunk_start = t;
    chunk_start = std::min(chunk_start, t);
    chunk_end = std::max(chunk_end, t);
    record(chunk, op, content);
    if (chunk.size() >= chunk_bytes) flush();
  }
  void flush() {
    if (chunk.empty()) return;
    std::string packed;
    if (compression == "zstd") {
      packed.resize(ZSTD_compressBound(chunk.size()));
      const std::size_t n =
          ZSTD_compress(packed.data(), packed.size(), chunk.data(), chunk.size(), 3);
      if (ZSTD_isError(n)) throw McapError("zstd compression failed");
      packed.resize(n);
    } else if (compression == "lz4") {
      packed.resize(LZ4F_compressFrameBound(chunk.size(), nullptr));
      const std::size_t n =
          LZ4F_compressFrame(packed.data(), packed.size(), chunk.data(), chunk.size(), nullptr);
      if (LZ4F_isError(n)) throw McapError("lz4 compression failed");
      packed.resize(n);
    } else {
      packed = chunk;
    }
    std::string c;
    num(c, chunk_start);
    num(c, chunk_end);
    num(c, static_cast<std::uint64_t>(chunk.size()));
    num(c, static_cast<std::uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(chunk.data()),
                                            static_cast<uInt>(chunk.size()))));
    str(c, compression);
    num(c, static_cast<std::uint64_t>(packed.size()));
    put(c, packed.data(), packed.size());
    std::string b;
    record(b, kChunk, c);
    emit(b);
    chunk.clear();
    chunk_end = 0;
  }
};

McapWriter::McapWriter(const std::filesystem::path& file, std::string profile,
                       std::string compression, std::size_t chunk_bytes)
    : impl_(std::make_unique<Impl>()) {
  if (compression != "" && compression != "zstd" && compression != "lz4")
    throw std::invalid_argument(
        fmt::format("MCAP compression '{}' (expected zstd, lz4 or none)", compression));
  impl_->path = file;
  impl_->compression = std::move(compression);
  impl_->chunk_bytes = chunk_bytes;
  impl_->out.open(file, std::ios::binary | std::ios::trunc);
  if (!impl_->out) throw FileError(file, "cannot create");
  std::string b;
  Impl::put(b, kMagic, kMagicSize);
  std::string h;
  Impl::str(h, profile);
  Impl::str(h, "sensorclouds");
  Impl::record(b, kHeader, h);
  impl_->emit(b);
}

McapWriter::~McapWriter() {
  try {
    close();
  } catch (...) {
  }
}

std::uint16_t McapWriter::add_schema(std::string name, std::string encoding, std::string data) {
  std::string c;
  const std::uint16_t id = impl_->next_schema++;
  Impl::num(c, id);
  Impl::str(c, name);
  Impl::str(c, encoding);
  Impl::num(c, static_cast<std::uint32_t>(data.size()));
  Impl::put(c, data.data(), data.size());
  impl_->add(kSchema, c);
  return id;
}

std::uint16_t McapWriter::add_channel(std::uint16_t schema, std::string topic,
                                      std::string encoding) {
  std::string c;
  const std::uint16_t id = impl_->next_channel++;
  Impl::num(c, id);
  Impl::num(c, schema);
  Impl::str(c, topic);
  Impl::str(c, encoding);
  Impl::num(c, std::uint32_t{0});  // no metadata
  impl_->add(kChannel, c);
  return id;
}

void McapWriter::write(std::uint16_t channel, std::uint64_t log_time_ns,
                       std::span<const std::byte> data) {
  std::string c;
  Impl::num(c, channel);
  Impl::num(c, impl_->sequences[channel]++);
  Impl::num(c, log_time_ns);
  Impl::num(c, log_time_ns);
  Impl::put(c, data.data(), data.size());
  impl_->add(kMessage, c, log_time_ns);
}

void McapWriter::close() {
  if (impl_->closed) return;
  impl_->closed = true;
  impl_->flush();
  std::string b;
  std::string data_end;
  Impl::num(data_end, std::uint32_t{0});
  Impl::record(b, kDataEnd, data_end);
  std::string footer;
  Impl::num(footer, std::uint64_t{0});
  Impl::num(footer, std::uint64_t{0});
  Impl::num(footer, std::uint32_t{0});
  Impl::record(b, kFooter, footer);
  Impl::put(b, kMagic, kMagicSize);
  impl_->emit(b);
  impl_->out.close();
}

}  // namespace sc::io
