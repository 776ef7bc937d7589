// MCAP recordings: written (uncompressed, zstd, lz4 chunks, and no chunks), read back message for
// message (a real lidar's PointCloud2 as ROS 2 sent it among them); a truncated recording keeps
// what came before the cut and says where it stops; corrupt chunks and unknown compressions are
// refused with the file and byte.
#include "sensorclouds/io/mcap.hpp"

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "sensorclouds/io/pcd.hpp"

namespace sc::io {
namespace {

using ::testing::HasSubstr;

std::vector<std::byte> read_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::vector<char> c((std::istreambuf_iterator<char>(in)), {});
  std::vector<std::byte> b(c.size());
  if (!c.empty()) std::memcpy(b.data(), c.data(), c.size());
  return b;
}

void write_bytes(const std::filesystem::path& p, std::span<const std::byte> b) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(b.data()), static_cast<std::streamsize>(b.size()));
}

struct Recording {
  std::filesystem::path file;
  std::vector<std::byte> lidar =
      read_bytes(std::filesystem::path(SC_SHARED_DATA_DIR) / "ros2/lidar_pointcloud2.cdr");
  std::vector<std::vector<std::byte>> small;  // the scan channel's messages
  explicit Recording(const std::string& compression, std::size_t chunk = 1 << 16) {
    file = std::filesystem::temp_directory_path() /
           fmt::format("sc_mcap_{}_{}_{}.mcap", getpid(),
                       compression.empty() ? "none" : compression, chunk);
    McapWriter w(file, "ros2", compression, chunk);
    const auto cloud_schema = w.add_schema("sensor_msgs/msg/PointCloud2", "ros2msg", "# cloud");
    const auto scan_schema = w.add_schema("sensor_msgs/msg/LaserScan", "ros2msg", "# scan");
    const auto points = w.add_channel(cloud_schema, "/lidar/points", "cdr");
    const auto scan = w.add_channel(scan_schema, "/scan", "cdr");
    for (int i = 0; i < 6; ++i) {
      std::vector<std::byte> m(100 + static_cast<std::size_t>(i) * 37);
      for (std::size_t k = 0; k < m.size(); ++k) m[k] = std::byte(static_cast<unsigned>(k * 7 + i));
      small.push_back(m);
      w.write(scan, 1'000'000'000ull * 100 + static_cast<std::uint64_t>(i) * 40'000'000ull, m);
      if (i % 3 == 0)
        w.write(points, 1'000'000'000ull * 100 + static_cast<std::uint64_t>(i) * 40'000'000ull + 1,
                lidar);
    }
    w.close();
  }
  ~Recording() { std::filesystem::remove(file); }
};

void check_all(McapReader& r, const Recording& rec) {
  EXPECT_EQ(r.profile(), "ros2");
  EXPECT_TRUE(r.damage().empty()) << r.damage();
  ASSERT_EQ(r.messages().size(), 8u);
  const McapChannel* scan = r.channel("/scan");
  const McapChannel* points = r.channel("/lidar/points");
  ASSERT_TRUE(scan && points);
  EXPECT_EQ(r.schema_of(*points)->name, "sensor_msgs/msg/PointCloud2");
  EXPECT_EQ(scan->message_encoding, "cdr");
  std::size_t s = 0;
  for (const McapMessageRef& m : r.messages()) {
    const std::span<const std::byte> b = r.read(m);
    if (m.channel == scan->id) {
      ASSERT_LT(s, rec.small.size());
      EXPECT_TRUE(std::equal(b.begin(), b.end(), rec.small[s].begin(), rec.small[s].end())) << s;
      EXPECT_EQ(m.sequence, s);
      EXPECT_EQ(m.log_time_ns, 100'000'000'000ull + s * 40'000'000ull);
      ++s;
    } else {
      EXPECT_TRUE(std::equal(b.begin(), b.end(), rec.lidar.begin(), rec.lidar.end()));
    }
  }
  EXPECT_EQ(s, 6u);
}

TEST(Mcap, RecordingsReadBackMessageForMessageInEveryCompression) {
  for (const char* c : {"", "zstd", "lz4"}) {
    SCOPED_TRACE(c);
    const Recording rec(c);
    McapReader r(rec.file);
    check_all(r, rec);
  }
  const Recording flat("", 0);  // no chunks: every record in the file itself
  McapReader r(flat.file);
  check_all(r, flat);
  const auto size = std::filesystem::file_size(Recording("zstd").file);
  EXPECT_LT(size, std::filesystem::file_size(Recording("").file));  // it compresses
}

TEST(Mcap, ATruncatedRecordingKeepsWhatCameBeforeTheCut) {
  const Recording rec("zstd", 4096);
  const std::vector<std::byte> whole = read_bytes(rec.file);
  McapReader complete(rec.file);
  const std::size_t all = complete.messages().size();
  const std::filesystem::path cut = rec.file.string() + ".cut";
  std::size_t previous = 0;
  for (const double f : {0.0005, 0.05, 0.3, 0.6, 0.9, 0.999}) {
    const auto n =
        std::max<std::size_t>(9, static_cast<std::size_t>(f * static_cast<double>(whole.size())));
    write_bytes(cut, std::span(whole).first(n));
    McapReader r(cut);
    EXPECT_THAT(r.damage(), HasSubstr("truncated")) << n;
    EXPECT_THAT(r.damage(), HasSubstr(cut.string()));
    EXPECT_LE(r.messages().size(), all);
    EXPECT_GE(r.messages().size(), previous);  // more file, never fewer messages
    previous = r.messages().size();
    for (const McapMessageRef& m : r.messages()) EXPECT_FALSE(r.read(m).empty());
  }
  EXPECT_GT(previous, 0u);
  std::filesystem::remove(cut);
}

TEST(Mcap, CorruptChunksAndOtherFilesAreRefusedWithFileAndByte) {
  const Recording rec("", 1 << 20);
  std::vector<std::byte> b = read_bytes(rec.file);
  const std::filesystem::path bad = rec.file.string() + ".bad";
  // A byte of the lidar message flipped inside the one chunk: its CRC disagrees.
  b[b.size() / 2] ^= std::byte{0xff};
  write_bytes(bad, b);
  try {
    McapReader r(bad);
    FAIL() << "a corrupt chunk was read";
  } catch (const McapError& e) {
    EXPECT_THAT(e.what(), HasSubstr(bad.string()));
    EXPECT_THAT(e.what(), HasSubstr("CRC"));
  }
  // Not an MCAP file at all.
  const std::vector<std::byte> pcd =
      read_bytes(std::filesystem::path(SC_SHARED_DATA_DIR) / "pcl/bunny.pcd");
  write_bytes(bad, pcd);
  EXPECT_THROW(
      {
        try {
          McapReader r(bad);
        } catch (const McapError& e) {
          EXPECT_THAT(e.what(), HasSubstr("not an MCAP file"));
          throw;
        }
      },
      McapError);
  EXPECT_THROW(McapReader(rec.file.string() + ".missing"), FileError);
  EXPECT_THROW(McapWriter(bad, "ros2", "bz2"), std::invalid_argument);
  std::filesystem::remove(bad);
}

}  // namespace
}  // namespace sc::io
