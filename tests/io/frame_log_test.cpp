// Tests of frame logs: byte-exact record/replay of several devices, the index as text, and
// broken indexes and frame files.
#include "sensorclouds/io/frame_log.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
#include <sstream>
#include <vector>

#include "io_test_helpers.hpp"

namespace sc::io {
namespace {

namespace fs = std::filesystem;
using testing::error_of;
using ::testing::HasSubstr;
using ::testing::Not;
using testing::read_bytes;
using testing::TempDir;
using testing::write_bytes;

LoggedColumn random_column(std::string name, ColumnType type, std::size_t values,
                           std::mt19937& rng) {
  LoggedColumn column{std::move(name), type,
                      std::vector<std::byte>(values * column_type_size(type))};
  for (std::byte& b : column.data) {
    b = static_cast<std::byte>(rng());  // any bit pattern: NaN payloads, subnormals, ...
  }
  return column;
}

LoggedFrame make_frame(std::string device, std::uint64_t sequence, double stamp_s,
                       std::uint32_t width, std::uint32_t height, std::uint32_t seed) {
  std::mt19937 rng(seed);
  const std::size_t n = std::size_t{width} * height;
  LoggedFrame frame{std::move(device), sequence, stamp_s, width, height, {}};
  frame.columns.push_back(random_column("xyz", ColumnType::vec3f, n, rng));
  frame.columns.push_back(random_column("intensity", ColumnType::f32, n, rng));
  frame.columns.push_back(random_column("range", ColumnType::f64, n, rng));
  frame.columns.push_back(random_column("ring", ColumnType::i32, n, rng));
  frame.columns.push_back(random_column("valid", ColumnType::u8, n, rng));
  frame.columns.push_back(random_column("depth_mm", ColumnType::u16, n, rng));
  frame.columns.push_back(random_column("label", ColumnType::u32, n, rng));
  return frame;
}

// Frames of three devices, interleaved, with awkward stamps and shapes.
std::vector<LoggedFrame> recording() {
  return {
      make_frame("cam", 0, 1355494975.814212, 8, 6, 1),
      make_frame("laser.front", 7, 1355494975.8142121, 181, 1, 2),
      make_frame("cam", 1, 1355494976.0686831, 8, 6, 3),
      make_frame("thermal-1", 18446744073709551615u, 1.0 / 3.0, 4, 4, 4),
      make_frame("laser.front", 8, -2.5e-300, 0, 1, 5),  // an empty scan
      make_frame("cam", 2, 0.1, 8, 6, 6),
  };
}

TEST(FrameLog, ReplayReproducesEveryFrameByteForByteInWriteOrder) {
  TempDir dir;
  const std::vector<LoggedFrame> frames = recording();
  {
    FrameLogWriter writer(dir / "log");
    for (const LoggedFrame& frame : frames) {
      writer.write(frame);
    }
    EXPECT_EQ(writer.size(), frames.size());
    writer.close();
  }
  const FrameLogReader reader(dir / "log");
  ASSERT_EQ(reader.size(), frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(reader.entry(i).device, frames[i].device);
    EXPECT_EQ(reader.entry(i).sequence, frames[i].sequence);
    EXPECT_EQ(std::bit_cast<std::uint64_t>(reader.entry(i).stamp_s),
              std::bit_cast<std::uint64_t>(frames[i].stamp_s));
    EXPECT_TRUE(reader.read(i) == frames[i]);
  }
  EXPECT_THROW(reader.entry(frames.size()), std::out_of_range);
}

TEST(FrameLog, IndexIsCsvWithSeventeenDigitStampsAndPaddedFileNames) {
  TempDir dir;
  const std::vector<LoggedFrame> frames = recording();
  FrameLogWriter writer(dir.path());
  for (const LoggedFrame& frame : frames) {
    writer.write(frame);
  }
  writer.close();
  std::istringstream index(read_bytes(dir / "index.csv"));
  std::string line;
  std::getline(index, line);
  EXPECT_EQ(line, "device,sequence,stamp_s,file");
  for (const LoggedFrame& frame : frames) {
    ASSERT_TRUE(std::getline(index, line));
    char stamp[64];
    std::snprintf(stamp, sizeof(stamp), "%.17g", frame.stamp_s);
    char file[64];
    std::snprintf(file, sizeof(file), "%020llu.pcd",
                  static_cast<unsigned long long>(frame.sequence));
    EXPECT_EQ(line, frame.device + "," + std::to_string(frame.sequence) + "," + stamp + "," +
                        frame.device + "/" + file);
    EXPECT_EQ(std::strtod(stamp, nullptr), frame.stamp_s);
    EXPECT_TRUE(fs::is_regular_file(dir / frame.device / file));
  }
  EXPECT_FALSE(std::getline(index, line));
}

TEST(FrameLog, FrameFilesAreBinaryPcdsWithVec3fAsCountThree) {
  TempDir dir;
  const LoggedFrame frame = make_frame("cam", 3, 1.5, 5, 2, 7);
  FrameLogWriter writer(dir.path());
  writer.write(frame);
  writer.close();
  const fs::path file = dir.path() / frame_log_file("cam", 3);
  EXPECT_THAT(read_bytes(file), HasSubstr("\nDATA binary\n"));
  const PcdCloud cloud = read_pcd(file);
  EXPECT_EQ(cloud.width(), 5u);
  EXPECT_EQ(cloud.height(), 2u);
  ASSERT_NE(cloud.find("xyz"), nullptr);
  EXPECT_EQ(cloud.find("xyz")->count, 3u);
  EXPECT_EQ(cloud.find("xyz")->type, PcdType::kFloat);
  EXPECT_EQ(cloud.find("xyz")->data, frame.columns[0].data);
  EXPECT_EQ(cloud.find("depth_mm")->size, 2u);
  EXPECT_EQ(cloud.find("ring")->type, PcdType::kSigned);
}

TEST(FrameLog, WriterRejectsInvalidFrames) {
  TempDir dir;
  FrameLogWriter writer(dir.path());
  const LoggedFrame good = make_frame("cam", 1, 0, 2, 2, 1);
  writer.write(good);
  EXPECT_THROW(writer.write(good), std::invalid_argument);  // same device and sequence
  for (const std::string device : {"", ".", "..", "a/b", "a,b", "a b", "caméra"}) {
    LoggedFrame frame = good;
    frame.device = device;
    EXPECT_THROW(writer.write(frame), std::invalid_argument) << device;
  }
  LoggedFrame frame = good;
  frame.sequence = 2;
  frame.stamp_s = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(writer.write(frame), std::invalid_argument);
  frame = good;
  frame.sequence = 2;
  frame.columns[1].data.pop_back();
  EXPECT_THROW(writer.write(frame), std::invalid_argument);
  frame = good;
  frame.sequence = 2;
  frame.columns[1].name = "xyz";
  EXPECT_THROW(writer.write(frame), std::invalid_argument);
  frame.columns[1].name = "_";
  EXPECT_THROW(writer.write(frame), std::invalid_argument);
  frame.columns.clear();
  EXPECT_THROW(writer.write(frame), std::invalid_argument);
  frame = good;
  frame.sequence = 2;
  frame.height = 0;
  EXPECT_THROW(writer.write(frame), std::invalid_argument);
  writer.close();
  frame = good;
  frame.sequence = 3;
  EXPECT_THAT(error_of([&] { writer.write(frame); }), HasSubstr("index.csv: write after close"));
  // Only the one good frame reached the index.
  EXPECT_EQ(FrameLogReader(dir.path()).size(), 1u);
}

TEST(FrameLog, WriterRefusesAFolderThatHoldsALog) {
  TempDir dir;
  { FrameLogWriter first(dir.path()); }
  EXPECT_THAT(error_of([&] { FrameLogWriter second(dir.path()); }),
              HasSubstr("index.csv: already exists"));
  write_bytes(dir / "file", "x");
  EXPECT_THAT(error_of([&] { FrameLogWriter third(dir / "file" / "log"); }),
              HasSubstr("cannot create the log folder"));
}

// ---------------------------------------------------------------------------------------------
// Broken indexes

struct BrokenIndex {
  std::string name;
  std::string contents;
  std::string phrase;  // after "<dir>/index.csv"
};

void PrintTo(const BrokenIndex& broken, std::ostream* out) {
  *out << broken.name;
}

const std::string kHeader = "device,sequence,stamp_s,file\n";
const std::string kGoodLine = "cam,5,1.5,cam/00000000000000000005.pcd\n";

std::vector<BrokenIndex> broken_indexes() {
  return {
      {"empty", "", ": empty index: the first line must be the header"},
      {"bad_header", "device,seq,stamp,file\n" + kGoodLine,
       ":1: the first line must be 'device,sequence,stamp_s,file', not 'device,seq,stamp,file'"},
      {"three_fields", kHeader + kGoodLine + "cam,6,1.5\n",
       ":3: expected 4 comma-separated fields (device,sequence,stamp_s,file), found 3"},
      {"five_fields", kHeader + "cam,6,1.5,cam/00000000000000000006.pcd,x\n",
       ":2: expected 4 comma-separated fields"},
      {"bad_device", kHeader + "c a m,5,1.5,c a m/00000000000000000005.pcd\n",
       ":2: invalid device name 'c a m'"},
      {"dotdot_device", kHeader + "..,5,1.5,../00000000000000000005.pcd\n",
       ":2: invalid device name '..'"},
      {"non_numeric_sequence", kHeader + "cam,five,1.5,cam/five.pcd\n",
       ":2: sequence 'five' is not a whole number"},
      {"negative_sequence", kHeader + "cam,-5,1.5,cam/-5.pcd\n",
       ":2: sequence '-5' is not a whole number"},
      {"huge_sequence", kHeader + "cam,18446744073709551616,1.5,cam/x.pcd\n",
       ":2: sequence '18446744073709551616' does not fit in 64 bits"},
      {"bad_stamp", kHeader + "cam,5,1.5s,cam/00000000000000000005.pcd\n",
       ":2: stamp_s '1.5s' is not a finite number"},
      {"nan_stamp", kHeader + "cam,5,nan,cam/00000000000000000005.pcd\n",
       ":2: stamp_s 'nan' is not a finite number"},
      {"empty_stamp", kHeader + "cam,5,,cam/00000000000000000005.pcd\n",
       ":2: stamp_s '' is not a finite number"},
      {"wrong_file", kHeader + "cam,5,1.5,cam/5.pcd\n",
       ":2: file 'cam/5.pcd' does not match device 'cam' sequence 5 (expected "
       "'cam/00000000000000000005.pcd')"},
      {"escaping_file", kHeader + "cam,5,1.5,../../etc/passwd\n",
       ":2: file '../../etc/passwd' does not match"},
      {"duplicate", kHeader + kGoodLine + "\n" + kGoodLine,
       ":4: duplicate frame: device 'cam' sequence 5 (first on line 2)"},
  };
}

class BrokenIndexFile : public ::testing::TestWithParam<BrokenIndex> {};

TEST_P(BrokenIndexFile, ThrowsFileErrorWithIndexLineAndPhrase) {
  TempDir dir;
  write_bytes(dir / "index.csv", GetParam().contents);
  const std::string message = error_of([&] { FrameLogReader reader(dir.path()); });
  EXPECT_THAT(message, HasSubstr((dir / "index.csv").string() + GetParam().phrase));
  EXPECT_THAT(message, Not(HasSubstr("\n")));
}

INSTANTIATE_TEST_SUITE_P(Corpus, BrokenIndexFile, ::testing::ValuesIn(broken_indexes()),
                         [](const auto& param_info) { return param_info.param.name; });

TEST(BrokenFrameLogs, MissingIndexIsAFileError) {
  TempDir dir;
  EXPECT_THAT(error_of([&] { FrameLogReader reader(dir.path()); }),
              HasSubstr("index.csv: cannot open: "));
}

TEST(BrokenFrameLogs, CrlfIndexAndBlankLinesAreAccepted) {
  TempDir dir;
  write_bytes(dir / "index.csv",
              "device,sequence,stamp_s,file\r\n\r\ncam,5,1.5,cam/00000000000000000005.pcd\r\n");
  const FrameLogReader reader(dir.path());
  ASSERT_EQ(reader.size(), 1u);
  EXPECT_EQ(reader.entry(0),
            (FrameLogEntry{"cam", 5, 1.5, fs::path("cam") / "00000000000000000005.pcd"}));
}

TEST(BrokenFrameLogs, MissingTruncatedOrForeignFrameFilesAreFileErrors) {
  TempDir dir;
  {
    FrameLogWriter writer(dir.path());
    writer.write(make_frame("cam", 1, 1.0, 4, 3, 1));
    writer.write(make_frame("cam", 2, 2.0, 4, 3, 2));
    writer.write(make_frame("cam", 3, 3.0, 4, 3, 3));
  }
  const FrameLogReader reader(dir.path());
  const fs::path missing = dir.path() / frame_log_file("cam", 1);
  fs::remove(missing);
  EXPECT_THAT(error_of([&] { reader.read(0); }), HasSubstr(missing.string() + ": cannot open"));
  const fs::path truncated = dir.path() / frame_log_file("cam", 2);
  const std::string bytes = read_bytes(truncated);
  write_bytes(truncated, bytes.substr(0, bytes.size() / 2));
  EXPECT_THAT(error_of([&] { reader.read(1); }),
              HasSubstr(truncated.string() + ": data truncated"));
  const fs::path foreign = dir.path() / frame_log_file("cam", 3);
  PcdCloud cloud(2, 1);
  cloud.add_column<std::int64_t>("stamp", std::vector<std::int64_t>{1, 2});
  write_pcd(foreign, cloud, PcdEncoding::kBinary);
  EXPECT_THAT(error_of([&] { reader.read(2); }),
              HasSubstr(foreign.string() + ": field 'stamp' is I8 with COUNT 1, not a frame log "
                                           "column"));
}

// Random corruptions of a valid index: the reader must accept it or throw a one-line FileError
// naming the index; reading the frames it accepts must do the same.
TEST(BrokenFrameLogs, IndexCorruptionsNeverEscapeAsAnythingButFileError) {
  TempDir dir;
  {
    FrameLogWriter writer(dir.path());
    for (const LoggedFrame& frame : recording()) {
      writer.write(frame);
    }
  }
  const std::string valid = read_bytes(dir / "index.csv");
  std::mt19937 rng(5);
  std::size_t failures = 0;
  const std::string printable = "0123456789,.-/\n\rcamlaser_xe+";
  for (int round = 0; round < 3000; ++round) {
    std::string corrupt = valid;
    for (int e = 0; e < 1 + round % 3; ++e) {
      const char c =
          round % 2 == 0 ? printable[rng() % printable.size()] : static_cast<char>(rng());
      corrupt[rng() % corrupt.size()] = c;
    }
    if (round % 5 == 0) {
      corrupt.resize(rng() % corrupt.size());
    }
    write_bytes(dir / "index.csv", corrupt);
    try {
      const FrameLogReader reader(dir.path());
      for (std::size_t i = 0; i < reader.size(); ++i) {
        try {
          reader.read(i);
        } catch (const FileError&) {
        }
      }
    } catch (const FileError& error) {
      const std::string message = error.what();
      failures +=
          message.find('\n') != std::string::npos || message.find("index.csv") == std::string::npos
              ? 1
              : 0;
    } catch (...) {
      ++failures;
    }
  }
  EXPECT_EQ(failures, 0u);
}

}  // namespace
}  // namespace sc::io
