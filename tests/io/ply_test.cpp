// Tests of the PLY reader/writer: round trips, files written by hand (text and bytes built here,
// independently of the writer), the real PCD files converted to PLY, and a corpus of broken files.
#include "sensorclouds/io/ply.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <tuple>
#include <vector>

#include "io_test_helpers.hpp"

namespace sc::io {
namespace {

using testing::append_int;
using testing::error_of;
namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;
using testing::read_bytes;
using testing::TempDir;
using testing::write_bytes;

std::string format_name(PlyFormat format) {
  switch (format) {
    case PlyFormat::kAscii:
      return "ascii";
    case PlyFormat::kBinaryLittleEndian:
      return "binary_little_endian";
    case PlyFormat::kBinaryBigEndian:
      return "binary_big_endian";
  }
  return "?";
}

constexpr std::array kFormats = {PlyFormat::kAscii, PlyFormat::kBinaryLittleEndian,
                                 PlyFormat::kBinaryBigEndian};

template <class T>
std::vector<T> as_vector(std::span<const T> values) {
  return {values.begin(), values.end()};
}

::testing::AssertionResult same_cloud(const PlyCloud& expected, const PlyCloud& actual) {
  if (expected == actual) {
    return ::testing::AssertionSuccess();
  }
  auto failure = ::testing::AssertionFailure();
  if (expected.size() != actual.size()) {
    failure << "size " << expected.size() << " vs " << actual.size() << "; ";
  }
  if (expected.comments() != actual.comments() || expected.obj_info() != actual.obj_info()) {
    failure << "comment/obj_info lines differ; ";
  }
  if (expected.columns().size() != actual.columns().size()) {
    return failure << expected.columns().size() << " vs " << actual.columns().size() << " columns";
  }
  for (std::size_t i = 0; i < expected.columns().size(); ++i) {
    const PlyColumn& a = expected.columns()[i];
    const PlyColumn& b = actual.columns()[i];
    if (a.name != b.name || a.type != b.type) {
      failure << "column " << i << " (" << a.name << " vs " << b.name << ") differs; ";
    } else if (a.data != b.data) {
      const auto mismatch =
          std::mismatch(a.data.begin(), a.data.end(), b.data.begin(), b.data.end());
      failure << "column " << a.name << " data differs at byte "
              << (mismatch.first - a.data.begin()) << "; ";
    }
  }
  return failure;
}

// Every PLY type with its extremes, NaN of both signs, infinities, signed zero and subnormals.
PlyCloud mixed_cloud(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> coordinate(-50.0f, 50.0f);
  const std::vector<float> specials_f = testing::special_floats();
  const std::vector<double> specials_d = testing::special_doubles();
  std::vector<float> x(n), y(n), z(n);
  std::vector<double> intensity(n);
  std::vector<std::int8_t> i1(n);
  std::vector<std::uint8_t> red(n);
  std::vector<std::int16_t> i2(n);
  std::vector<std::uint16_t> u2(n);
  std::vector<std::int32_t> i4(n);
  std::vector<std::uint32_t> u4(n);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = coordinate(rng);
    y[i] = i % 5 == 3 ? specials_f[i % specials_f.size()] : coordinate(rng);
    z[i] = specials_f[(i * 7) % specials_f.size()];
    intensity[i] = i % 2 == 0 ? specials_d[i % specials_d.size()] : std::ldexp(double(rng()), -20);
    i1[i] = static_cast<std::int8_t>(i % 3 == 0 ? -128 : i % 3 == 1 ? 127 : int(rng() % 256) - 128);
    red[i] = static_cast<std::uint8_t>(i % 2 == 0 ? 255 : rng());
    i2[i] = static_cast<std::int16_t>(i % 2 == 0 ? std::numeric_limits<std::int16_t>::min()
                                                 : static_cast<std::int16_t>(rng()));
    u2[i] = static_cast<std::uint16_t>(i % 2 == 0 ? 65535 : rng());
    i4[i] =
        i % 2 == 0 ? std::numeric_limits<std::int32_t>::min() : static_cast<std::int32_t>(rng());
    u4[i] =
        i % 3 == 0 ? std::numeric_limits<std::uint32_t>::max() : static_cast<std::uint32_t>(rng());
  }
  PlyCloud cloud(n);
  cloud.add_column<float>("x", x);
  cloud.add_column<float>("y", y);
  cloud.add_column<float>("z", z);
  cloud.add_column<double>("intensity", intensity);
  cloud.add_column<std::int8_t>("i1", i1);
  cloud.add_column<std::uint8_t>("red", red);
  cloud.add_column<std::int16_t>("i2", i2);
  cloud.add_column<std::uint16_t>("u2", u2);
  cloud.add_column<std::int32_t>("i4", i4);
  cloud.add_column<std::uint32_t>("u4", u4);
  cloud.comments() = {"made by the PLY test", "", "  two leading spaces, trailing tab\t"};
  cloud.obj_info() = {"scanner 42"};
  return cloud;
}

// ---------------------------------------------------------------------------------------------
// Round trips

class RoundTrip : public ::testing::TestWithParam<std::tuple<PlyFormat, std::size_t>> {};

TEST_P(RoundTrip, WriteThenReadGivesAnIdenticalCloudAndRewritesTheSameBytes) {
  const auto [format, n] = GetParam();
  const PlyCloud cloud = mixed_cloud(n, 42);
  TempDir dir;
  write_ply(dir / "cloud.ply", cloud, format);
  const PlyCloud back = read_ply(dir / "cloud.ply");
  EXPECT_TRUE(same_cloud(cloud, back));
  write_ply(dir / "again.ply", back, format);
  EXPECT_EQ(read_bytes(dir / "cloud.ply"), read_bytes(dir / "again.ply"));
}

INSTANTIATE_TEST_SUITE_P(AllFormats, RoundTrip,
                         ::testing::Combine(::testing::ValuesIn(kFormats),
                                            ::testing::Values(0, 1, 37, 1000)),
                         [](const auto& param_info) {
                           return format_name(std::get<0>(param_info.param)) + "_" +
                                  std::to_string(std::get<1>(param_info.param));
                         });

TEST(RoundTrip, BinaryKeepsNanPayloadsAsciiKeepsNanSign) {
  const std::vector<std::uint32_t> bits = {0x7fc00123u, 0xffc00000u, 0x7f800001u, 0x7fc00000u};
  std::vector<float> values(bits.size());
  std::memcpy(values.data(), bits.data(), bits.size() * sizeof(float));
  PlyCloud cloud(values.size());
  cloud.add_column<float>("rgb", values);
  TempDir dir;
  for (const PlyFormat format : {PlyFormat::kBinaryLittleEndian, PlyFormat::kBinaryBigEndian}) {
    write_ply(dir / "nan.ply", cloud, format);
    EXPECT_TRUE(same_cloud(cloud, read_ply(dir / "nan.ply"))) << format_name(format);
  }
  write_ply(dir / "nan.ply", cloud, PlyFormat::kAscii);
  const PlyCloud ascii = read_ply(dir / "nan.ply");
  const auto back = ascii.column<float>("rgb");
  for (std::size_t i = 0; i < values.size(); ++i) {
    EXPECT_TRUE(std::isnan(back[i]));
    EXPECT_EQ(std::signbit(back[i]), std::signbit(values[i]));
  }
}

TEST(RoundTrip, WriterHeaderIsTheClassicSpelling) {
  TempDir dir;
  write_ply(dir / "h.ply", mixed_cloud(2, 1), PlyFormat::kBinaryLittleEndian);
  const std::string bytes = read_bytes(dir / "h.ply");
  EXPECT_THAT(bytes.substr(0, bytes.find("end_header")),
              ::testing::StartsWith("ply\nformat binary_little_endian 1.0\n"
                                    "comment made by the PLY test\ncomment\n"
                                    "comment   two leading spaces, trailing tab\t\n"
                                    "obj_info scanner 42\nelement vertex 2\n"
                                    "property float x\nproperty float y\nproperty float z\n"
                                    "property double intensity\nproperty char i1\n"
                                    "property uchar red\nproperty short i2\n"
                                    "property ushort u2\nproperty int i4\nproperty uint u4\n"));
  // Header, then exactly 2 vertices of 3*4 + 8 + 1 + 1 + 2 + 2 + 4 + 4 bytes.
  EXPECT_EQ(bytes.size(), bytes.find("end_header\n") + 11 + 2 * 34);
}

// ---------------------------------------------------------------------------------------------
// Files written by hand

TEST(AsciiSyntax, VertexColumnsFacesUnknownElementsCommentsAndCrlf) {
  TempDir dir;
  write_bytes(dir / "hand.ply",
              "ply\r\n"
              "format ascii 1.0\r\n"
              "comment made by hand\r\n"
              "element camera 1\r\n"
              "property float32 focal\r\n"
              "property list uint8 int32 history\r\n"
              "obj_info lab scan\r\n"
              "element vertex 3\r\n"
              "property float x\r\n"
              "property float y\r\n"
              "property float32 z\r\n"
              "property list uchar float weird_list\r\n"
              "property uchar red\r\n"
              "property uint8 green\r\n"
              "property uchar blue\r\n"
              "property float intensity\r\n"
              "property float64 temperature\r\n"
              "element face 2\r\n"
              "property list uchar int vertex_indices\r\n"
              "element edge 1\r\n"
              "property int vertex1\r\n"
              "property int vertex2\r\n"
              "end_header\r\n"
              "525.5 3 1 2 3\r\n"
              "0.5 -1.25 2 0 255 0 7 0.75 36.6\r\n"
              "\r\n"
              "+1 nan 1e-46 2 9 8 10 20 30 1e3 -273.15\r\n"
              "-0 inf -inf 1 5 0 0 0 -0.0 5e-324\r\n"
              "3 0 1 2\r\n"
              "4 0 1 2 0\r\n"
              "0 2\r\n");
  const PlyCloud cloud = read_ply(dir / "hand.ply");
  ASSERT_EQ(cloud.size(), 3u);
  std::vector<std::string> names;
  for (const PlyColumn& column : cloud.columns()) {
    names.push_back(column.name);
  }
  EXPECT_EQ(names, (std::vector<std::string>{"x", "y", "z", "red", "green", "blue", "intensity",
                                             "temperature"}));
  EXPECT_EQ(as_vector(cloud.column<float>("x")), (std::vector<float>{0.5f, 1.0f, -0.0f}));
  EXPECT_TRUE(std::signbit(cloud.column<float>("x")[2]));
  EXPECT_EQ(cloud.column<float>("y")[0], -1.25f);
  EXPECT_TRUE(std::isnan(cloud.column<float>("y")[1]));
  EXPECT_EQ(cloud.column<float>("y")[2], std::numeric_limits<float>::infinity());
  EXPECT_EQ(cloud.column<float>("z")[1], 0.0f);  // 1e-46 underflows to zero
  EXPECT_EQ(cloud.column<float>("z")[2], -std::numeric_limits<float>::infinity());
  EXPECT_EQ(as_vector(cloud.column<std::uint8_t>("red")), (std::vector<std::uint8_t>{255, 10, 0}));
  EXPECT_EQ(as_vector(cloud.column<std::uint8_t>("green")), (std::vector<std::uint8_t>{0, 20, 0}));
  EXPECT_EQ(as_vector(cloud.column<std::uint8_t>("blue")), (std::vector<std::uint8_t>{7, 30, 0}));
  EXPECT_EQ(as_vector(cloud.column<float>("intensity")), (std::vector<float>{0.75f, 1000.0f, 0}));
  EXPECT_EQ(as_vector(cloud.column<double>("temperature")),
            (std::vector<double>{36.6, -273.15, std::numeric_limits<double>::denorm_min()}));
  EXPECT_EQ(cloud.comments(), (std::vector<std::string>{"made by hand"}));
  EXPECT_EQ(cloud.obj_info(), (std::vector<std::string>{"lab scan"}));
  EXPECT_THROW(cloud.column<double>("x"), std::invalid_argument);
  EXPECT_THROW(cloud.column<float>("weird_list"), std::invalid_argument);
}

TEST(AsciiSyntax, IntegerTypesParseTheirFullRangeInBothSpellings) {
  TempDir dir;
  write_bytes(dir / "ints.ply",
              "ply\nformat ascii 1.0\nelement vertex 2\n"
              "property char a\nproperty int8 b\nproperty short c\nproperty int16 d\n"
              "property ushort e\nproperty uint16 f\nproperty int g\nproperty int32 h\n"
              "property uint i\nproperty uint32 j\nproperty uchar k\nproperty double l\n"
              "end_header\n"
              "-128 127 -32768 32767 0 65535 -2147483648 2147483647 0 4294967295 0 1\n"
              "127 -128 32767 -32768 65535 0 2147483647 -2147483648 4294967295 0 255 2\n");
  const PlyCloud cloud = read_ply(dir / "ints.ply");
  EXPECT_EQ(as_vector(cloud.column<std::int8_t>("a")), (std::vector<std::int8_t>{-128, 127}));
  EXPECT_EQ(as_vector(cloud.column<std::int8_t>("b")), (std::vector<std::int8_t>{127, -128}));
  EXPECT_EQ(cloud.column<std::int16_t>("c")[0], -32768);
  EXPECT_EQ(cloud.column<std::int16_t>("d")[0], 32767);
  EXPECT_EQ(cloud.column<std::uint16_t>("f")[0], 65535);
  EXPECT_EQ(cloud.column<std::int32_t>("g")[0], std::numeric_limits<std::int32_t>::min());
  EXPECT_EQ(cloud.column<std::int32_t>("h")[0], std::numeric_limits<std::int32_t>::max());
  EXPECT_EQ(cloud.column<std::uint32_t>("j")[0], std::numeric_limits<std::uint32_t>::max());
  EXPECT_EQ(cloud.column<std::uint32_t>("i")[1], std::numeric_limits<std::uint32_t>::max());
  EXPECT_EQ(cloud.column<std::uint8_t>("k")[1], 255);
  EXPECT_EQ(cloud.find("a")->type, PlyType::kInt8);
  EXPECT_EQ(cloud.find("b")->type, PlyType::kInt8);
  EXPECT_EQ(cloud.find("l")->type, PlyType::kFloat64);
}

// A binary file built byte by byte: an unknown element with a list before the vertices, vertices
// with a list property in the middle, faces and a fixed-size element after them.
std::string hand_binary(bool big_endian) {
  std::string file = "ply\nformat ";
  file += big_endian ? "binary_big_endian" : "binary_little_endian";
  file +=
      " 1.0\ncomment bytes by hand\n"
      "element sensor 2\nproperty ushort id\nproperty list ushort short samples\n"
      "element vertex 3\nproperty float x\nproperty double y\nproperty list int uchar tags\n"
      "property short z\nproperty uint label\nproperty char offset\n"
      "element face 2\nproperty list uchar int vertex_indices\n"
      "element pair 2\nproperty int a\nproperty uchar b\n"
      "end_header\n";
  const auto put = [&](std::uint64_t value, int bytes) {
    append_int(file, value, bytes, big_endian);
  };
  // sensor: id 7 with 3 samples, id 9 with none
  put(7, 2), put(3, 2), put(1, 2), put(0xfffe, 2), put(3, 2);
  put(9, 2), put(0, 2);
  const float xs[] = {1.5f, -2.0f, 1e-40f};
  const double ys[] = {0.1, -1e300, 1.0 / 3.0};
  for (int v = 0; v < 3; ++v) {
    put(std::bit_cast<std::uint32_t>(xs[v]), 4);
    put(std::bit_cast<std::uint64_t>(ys[v]), 8);
    put(static_cast<std::uint64_t>(v), 4);  // `v` tags of one byte each
    for (int t = 0; t < v; ++t) put(0xa0 + static_cast<std::uint64_t>(t), 1);
    put(static_cast<std::uint16_t>(static_cast<std::int16_t>(-1000 * (v + 1))), 2);
    put(4000000000u + static_cast<std::uint64_t>(v), 4);
    put(static_cast<std::uint8_t>(static_cast<std::int8_t>(-100 + v)), 1);
  }
  put(3, 1), put(0, 4), put(1, 4), put(2, 4);
  put(4, 1), put(0, 4), put(1, 4), put(2, 4), put(0, 4);
  put(5, 4), put(6, 1), put(0xffffffffu, 4), put(255, 1);
  return file;
}

TEST(BinarySyntax, HandBuiltLittleAndBigEndianFilesReadTheSame) {
  TempDir dir;
  for (const bool big_endian : {false, true}) {
    SCOPED_TRACE(big_endian ? "big endian" : "little endian");
    write_bytes(dir / "hand.ply", hand_binary(big_endian));
    const PlyCloud cloud = read_ply(dir / "hand.ply");
    ASSERT_EQ(cloud.size(), 3u);
    ASSERT_EQ(cloud.columns().size(), 5u);
    EXPECT_EQ(as_vector(cloud.column<float>("x")), (std::vector<float>{1.5f, -2.0f, 1e-40f}));
    EXPECT_EQ(as_vector(cloud.column<double>("y")), (std::vector<double>{0.1, -1e300, 1.0 / 3.0}));
    EXPECT_EQ(as_vector(cloud.column<std::int16_t>("z")),
              (std::vector<std::int16_t>{-1000, -2000, -3000}));
    EXPECT_EQ(as_vector(cloud.column<std::uint32_t>("label")),
              (std::vector<std::uint32_t>{4000000000u, 4000000001u, 4000000002u}));
    EXPECT_EQ(as_vector(cloud.column<std::int8_t>("offset")),
              (std::vector<std::int8_t>{-100, -99, -98}));
    EXPECT_EQ(cloud.comments(), (std::vector<std::string>{"bytes by hand"}));
  }
}

TEST(BinarySyntax, BigEndianWriterOutputIsTheByteSwappedLittleEndianOutput) {
  const PlyCloud cloud = mixed_cloud(5, 3);
  TempDir dir;
  write_ply(dir / "le.ply", cloud, PlyFormat::kBinaryLittleEndian);
  write_ply(dir / "be.ply", cloud, PlyFormat::kBinaryBigEndian);
  const std::string le = read_bytes(dir / "le.ply");
  const std::string be = read_bytes(dir / "be.ply");
  const std::string le_data = le.substr(le.find("end_header\n") + 11);
  const std::string be_data = be.substr(be.find("end_header\n") + 11);
  ASSERT_EQ(le_data.size(), be_data.size());
  std::size_t offset = 0;
  for (std::size_t v = 0; v < cloud.size(); ++v) {
    for (const PlyColumn& column : cloud.columns()) {
      const std::size_t size = ply_type_size(column.type);
      std::string swapped = le_data.substr(offset, size);
      std::reverse(swapped.begin(), swapped.end());
      EXPECT_EQ(be_data.substr(offset, size), swapped) << column.name << " vertex " << v;
      offset += size;
    }
  }
}

TEST(BinarySyntax, NoVertexElementGivesAnEmptyCloud) {
  TempDir dir;
  std::string file =
      "ply\nformat binary_little_endian 1.0\nelement face 1\n"
      "property list uchar int vertex_indices\nend_header\n";
  append_int(file, 1, 1, false);
  append_int(file, 5, 4, false);
  write_bytes(dir / "faces.ply", file);
  const PlyCloud cloud = read_ply(dir / "faces.ply");
  EXPECT_EQ(cloud.size(), 0u);
  EXPECT_TRUE(cloud.columns().empty());
}

// ---------------------------------------------------------------------------------------------
// In-memory API and conversions

TEST(CloudApi, FromXyzAndXyzAndPcdConversions) {
  const std::vector<float> x = {1, 2, 3}, y = {4, 5, 6}, z = {7, 8, 9};
  const PlyCloud cloud = PlyCloud::from_xyz(x, y, z);
  EXPECT_EQ(as_vector(cloud.xyz().y), y);
  const PcdCloud pcd = cloud.to_pcd();
  EXPECT_EQ(as_vector(pcd.xyz().z), z);
  EXPECT_EQ(PlyCloud::from_xyz(pcd.xyz()), cloud);
  EXPECT_EQ(PlyCloud::from_pcd(pcd), cloud);
  EXPECT_THROW(PlyCloud::from_xyz(x, y, std::span(z).first(2)), std::invalid_argument);

  PcdCloud wide(2, 1);
  const std::vector<float> normals = {1, 2, 3, 4, 5, 6};
  wide.add_column<float>("normal", normals, 3);
  wide.add_column<std::uint8_t>("_", std::vector<std::uint8_t>{0, 0});
  const PlyCloud split = PlyCloud::from_pcd(wide);
  ASSERT_EQ(split.columns().size(), 3u);
  EXPECT_EQ(as_vector(split.column<float>("normal_1")), (std::vector<float>{2, 5}));
  PcdCloud stamps(1, 1);
  stamps.add_column<std::uint64_t>("stamp", std::vector<std::uint64_t>{1});
  EXPECT_THROW(PlyCloud::from_pcd(stamps), std::invalid_argument);
}

TEST(CloudApi, ColumnChecks) {
  PlyCloud cloud(2);
  cloud.add_zero_column("a", PlyType::kUint16);
  EXPECT_EQ(as_vector(cloud.column<std::uint16_t>("a")), (std::vector<std::uint16_t>{0, 0}));
  cloud.mutable_column<std::uint16_t>("a")[1] = 9;
  EXPECT_EQ(cloud.column<std::uint16_t>("a")[1], 9);
  EXPECT_THROW(cloud.add_zero_column("a", PlyType::kFloat32), std::invalid_argument);
  EXPECT_THROW(cloud.add_zero_column("b c", PlyType::kFloat32), std::invalid_argument);
  EXPECT_THROW(cloud.add_zero_column("", PlyType::kFloat32), std::invalid_argument);
  EXPECT_THROW(cloud.add_column<float>("w", std::vector<float>{1}), std::invalid_argument);
  EXPECT_THROW(cloud.xyz(), std::invalid_argument);
  EXPECT_THROW(cloud.column<std::int16_t>("a"), std::invalid_argument);
}

TEST(CloudApi, WriteErrorsNameTheFile) {
  TempDir dir;
  PlyCloud cloud = mixed_cloud(2, 1);
  cloud.comments().push_back("two\nlines");
  EXPECT_THAT(error_of([&] { write_ply(dir / "c.ply", cloud, PlyFormat::kAscii); }),
              HasSubstr("c.ply: comment 4 contains a line break"));
  EXPECT_THAT(
      error_of([&] { write_ply(dir / "missing" / "x.ply", mixed_cloud(1, 1), PlyFormat::kAscii); }),
      HasSubstr("x.ply: cannot open for writing"));
}

// ---------------------------------------------------------------------------------------------
// Every PCD file of the shared data, converted to PLY and back

std::vector<std::string> shared_pcd_files() {
  std::vector<std::string> files;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(testing::shared_pcl_dir(), ec), end; !ec && it != end;
       it.increment(ec)) {
    if (it->path().extension() == ".pcd") {
      files.push_back(fs::relative(it->path(), testing::shared_pcl_dir()).string());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

TEST(SharedPcdFiles, AllEightAreThere) {
  EXPECT_EQ(shared_pcd_files().size(), 8u);
}

class PcdToPly : public ::testing::TestWithParam<std::string> {};

TEST_P(PcdToPly, BinaryAndAsciiPlyReadBackAsThePcdColumns) {
  const PcdCloud pcd = read_pcd(testing::shared_pcl_dir() / GetParam());
  TempDir dir;
  for (const PlyFormat format : kFormats) {
    SCOPED_TRACE(format_name(format));
    write_ply(dir / "cloud.ply", PlyCloud::from_pcd(pcd), format);
    const PlyCloud ply = read_ply(dir / "cloud.ply");
    ASSERT_EQ(ply.size(), pcd.size());
    std::size_t compared = 0;
    for (const PcdField& field : pcd.fields()) {
      ASSERT_EQ(field.count, 1u) << field.name;
      const PlyColumn* column = ply.find(field.name);
      ASSERT_NE(column, nullptr) << field.name;
      ASSERT_EQ(ply_type_size(column->type), field.size);
      if (column->data == field.data) {
        ++compared;
        continue;
      }
      // Only ascii may differ, and only in the payload of NaNs.
      ASSERT_EQ(format, PlyFormat::kAscii) << field.name;
      ASSERT_EQ(field.type, PcdType::kFloat) << field.name;
      const auto back = ply.column<float>(field.name);
      const auto original = pcd.column<float>(field.name);
      for (std::size_t i = 0; i < original.size(); ++i) {
        if (std::bit_cast<std::uint32_t>(back[i]) != std::bit_cast<std::uint32_t>(original[i])) {
          ASSERT_TRUE(std::isnan(back[i]) && std::isnan(original[i])) << field.name << " " << i;
          ASSERT_EQ(std::signbit(back[i]), std::signbit(original[i]));
        }
      }
      ++compared;
    }
    EXPECT_EQ(compared, pcd.fields().size());
    // And the way back: the PCD cloud of the PLY holds the same bytes (organization aside).
    PcdCloud again = ply.to_pcd();
    if (format != PlyFormat::kAscii) {
      again.reshape(pcd.width(), pcd.height());
      again.set_version(pcd.version());
      again.set_viewpoint(pcd.viewpoint());
      EXPECT_TRUE(again == pcd);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Pcl, PcdToPly, ::testing::ValuesIn(shared_pcd_files()),
                         [](const auto& param_info) {
                           std::string name = param_info.param;
                           for (char& c : name) {
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           }
                           return name;
                         });

// ---------------------------------------------------------------------------------------------
// Broken files

std::string xyz_header(const std::string& format, const std::string& count) {
  return "ply\nformat " + format + " 1.0\nelement vertex " + count +
         "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
}

struct BrokenCase {
  std::string name;
  std::string contents;
  std::string phrase;
};

void PrintTo(const BrokenCase& broken, std::ostream* out) {
  *out << broken.name;
}

std::vector<BrokenCase> broken_cases() {
  const std::string ascii2 = xyz_header("ascii", "2");
  const std::string le = "binary_little_endian";
  std::string faces_huge_list =
      "ply\nformat binary_little_endian 1.0\nelement face 1\n"
      "property list uint int vertex_indices\nend_header\n";
  append_int(faces_huge_list, 4000000000u, 4, false);
  append_int(faces_huge_list, 1, 4, false);
  std::string negative_list =
      "ply\nformat binary_little_endian 1.0\nelement face 1\n"
      "property list char int vertex_indices\nend_header\n";
  append_int(negative_list, 0xff, 1, false);
  return {
      {"empty.ply", "", "empty.ply: empty file"},
      {"not_ply.ply", "PLY\nformat ascii 1.0\n", "not_ply.ply:1: not a PLY file"},
      {"png.ply", std::string("\x89PNG\r\n\x1a\n\0\0", 10), "png.ply:1: not a PLY file"},
      {"no_end_header.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n",
       "no_end_header.ply: missing end_header line: the header ends after line 4"},
      {"no_format.ply", "ply\nelement vertex 0\nproperty float x\nend_header\n",
       "no_format.ply:4: missing format line"},
      {"bad_format.ply", "ply\nformat zip 1.0\nend_header\n",
       "bad_format.ply:2: unknown format 'zip'"},
      {"bad_version.ply", "ply\nformat ascii 2.0\nend_header\n",
       "bad_version.ply:2: unsupported PLY version '2.0'"},
      {"two_formats.ply", "ply\nformat ascii 1.0\nformat ascii 1.0\nend_header\n",
       "two_formats.ply:3: duplicate format line (first on line 2)"},
      {"bad_type.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty int64 x\nend_header\n",
       "bad_type.ply:4: unknown property type 'int64' for property 'x'"},
      {"bad_list_item_type.ply",
       "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar long idx\nend_header\n",
       "bad_list_item_type.ply:4: unknown property type 'long' for property 'idx'"},
      {"float_list_count.ply",
       "ply\nformat ascii 1.0\nelement face 1\nproperty list float int idx\nend_header\n",
       "float_list_count.ply:4: list count type of property 'idx' is float, not an integer type"},
      {"short_list.ply",
       "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar idx\nend_header\n",
       "short_list.ply:4: list property needs a count type, an item type and a name, not 2"},
      {"property_first.ply", "ply\nformat ascii 1.0\nproperty float x\nend_header\n",
       "property_first.ply:3: property before any element"},
      {"unknown_keyword.ply", "ply\nformat ascii 1.0\ncolour red\nend_header\n",
       "unknown_keyword.ply:3: unknown header keyword 'colour'"},
      {"duplicate_property.ply",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty int x\nend_header\n",
       "duplicate_property.ply:5: duplicate property 'x' in element 'vertex'"},
      {"two_vertex_elements.ply",
       "ply\nformat ascii 1.0\nelement vertex 0\nproperty float x\nelement vertex 0\n"
       "property float x\nend_header\n",
       "two_vertex_elements.ply:5: duplicate vertex element (first on line 3)"},
      {"negative_count.ply", xyz_header("ascii", "-3"),
       "negative_count.ply:3: negative count '-3' for element 'vertex'"},
      {"non_numeric_count.ply", xyz_header("ascii", "3x"),
       "non_numeric_count.ply:3: count '3x' of element 'vertex' is not a whole number"},
      {"overflowing_count.ply", xyz_header("ascii", "123456789012345678901234567890"),
       "overflowing_count.ply:3: count '123456789012345678901234567890' of element 'vertex' is "
       "too large"},
      {"element_without_properties.ply", "ply\nformat ascii 1.0\nelement vertex 4\nend_header\n",
       "element_without_properties.ply:3: element 'vertex' declares 4 items but no properties"},
      {"control_chars.ply",
       std::string("ply\nformat ascii 1.0\nelement vertex 0\nproperty float a\x01z\nend_header\n"),
       "control_chars.ply:4: property name 'a\\x01z' contains control characters"},
      {"huge_count_binary.ply", xyz_header(le, "18446744073709551615") + std::string(24, '\0'),
       "huge_count_binary.ply: data truncated: the header's elements need at least 2^64 bytes "
       "but only 24 bytes follow it"},
      {"huge_count_binary_fits_u64.ply", xyz_header(le, "4294967295") + std::string(24, '\0'),
       "data truncated: the header's elements need at least 51539607540 bytes but only 24 bytes"},
      {"huge_count_ascii.ply", xyz_header("ascii", "4294967295") + "1 2 3\n",
       "huge_count_ascii.ply: data truncated: the header declares at least 12884901885 ascii "
       "values but only 6 bytes follow it"},
      {"truncated_binary.ply", xyz_header(le, "3") + std::string(30, '\0'),
       "truncated_binary.ply: data truncated: the header's elements need at least 36 bytes but "
       "only 30 bytes follow it"},
      {"trailing_binary.ply", xyz_header(le, "2") + std::string(25, '\0'),
       "trailing_binary.ply: 1 bytes follow the last element"},
      {"huge_list_binary.ply", faces_huge_list,
       "huge_list_binary.ply: data truncated: list 'vertex_indices' of element 'face' item 0 "
       "declares 4000000000 values but only 4 bytes are left"},
      {"negative_list_binary.ply", negative_list,
       "negative_list_binary.ply: negative list count -1 for property 'vertex_indices'"},
      {"truncated_ascii.ply", xyz_header("ascii", "3") + "1 2 3\n4 5 6\n\n\n\n\n\n\n\n\n",
       "truncated_ascii.ply: data truncated: element 'vertex' declares 3 items but the ascii data "
       "ends after 2"},
      {"non_numeric_ascii.ply", ascii2 + "1 2 3\n4 abc 6\n",
       "non_numeric_ascii.ply:9: non-numeric value 'abc' for property 'y' (column 2)"},
      {"comma_ascii.ply", ascii2 + "1 2 3\n4 5 6,\n",
       "comma_ascii.ply:9: non-numeric value '6,' for property 'z'"},
      {"too_many_values.ply", ascii2 + "1 2 3 4\n4 5 6\n",
       "too_many_values.ply:8: line has 4 values but element 'vertex' needs 3"},
      {"too_few_values.ply", ascii2 + "1 2 3\n40 50\n",
       "too_few_values.ply:9: line has 2 values but element 'vertex' needs more (property 'z' is "
       "missing)"},
      {"extra_lines.ply", ascii2 + "1 2 3\n4 5 6\n7 8 9\n",
       "extra_lines.ply:10: more data than the header's elements declare"},
      {"out_of_range_uchar.ply",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty uchar red\nend_header\n256\n",
       "out_of_range_uchar.ply:6: value '256' is out of range for uchar property 'red'"},
      {"negative_uint.ply",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty uint label\nend_header\n-1\n",
       "negative_uint.ply:6: value '-1' is out of range for uint property 'label'"},
      {"float_overflow.ply", xyz_header("ascii", "1") + "1 1e39 3\n",
       "float_overflow.ply:8: value '1e39' is out of range for float property 'y'"},
      {"float_for_int.ply",
       "ply\nformat ascii 1.0\nelement vertex 1\nproperty int label\nend_header\n2.5\n",
       "float_for_int.ply:6: non-numeric value '2.5' for property 'label'"},
      {"negative_list_ascii.ply",
       "ply\nformat ascii 1.0\nelement face 1\nproperty list char int idx\nend_header\n-2 1 2\n",
       "negative_list_ascii.ply:6: negative list count '-2' for property 'idx'"},
      {"short_list_ascii.ply",
       "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int idx\nend_header\n4 1 2\n",
       "short_list_ascii.ply:6: line has 3 values but element 'face' needs more (property 'idx' is "
       "missing)"},
  };
}

class BrokenFile : public ::testing::TestWithParam<BrokenCase> {};

TEST_P(BrokenFile, ThrowsFileErrorWithFileNameAndSpecificPhrase) {
  const BrokenCase& broken = GetParam();
  TempDir dir;
  const fs::path path = dir / broken.name;
  write_bytes(path, broken.contents);
  const std::string message = error_of([&] { read_ply(path); });
  EXPECT_THAT(message, HasSubstr(path.string()));
  EXPECT_THAT(message, HasSubstr(broken.phrase));
  EXPECT_THAT(message, Not(HasSubstr("\n")));
}

INSTANTIATE_TEST_SUITE_P(Corpus, BrokenFile, ::testing::ValuesIn(broken_cases()),
                         [](const auto& param_info) {
                           return param_info.param.name.substr(0, param_info.param.name.size() - 4);
                         });

TEST(BrokenFiles, PathsThatAreNotFiles) {
  TempDir dir;
  EXPECT_THAT(error_of([&] { read_ply(dir / "missing.ply"); }),
              HasSubstr("missing.ply: cannot open: "));
  EXPECT_THAT(error_of([&] { read_ply(dir.path()); }),
              HasSubstr(": is a directory, not a PLY file"));
}

TEST(BrokenFiles, HeaderLineNumberIsAvailable) {
  TempDir dir;
  write_bytes(dir / "line.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty half x\n");
  try {
    read_ply(dir / "line.ply");
    ADD_FAILURE() << "no error";
  } catch (const FileError& error) {
    EXPECT_EQ(error.line(), 4u);
    EXPECT_EQ(error.path(), dir / "line.ply");
  }
}

// Every truncation and many random corruptions of valid files (vertices plus faces): reading
// must succeed or throw a one-line FileError naming the file; anything else fails.
TEST(BrokenFiles, TruncationsAndCorruptionsNeverEscapeAsAnythingButFileError) {
  TempDir dir;
  std::mt19937 rng(4321);
  std::size_t failures = 0;
  std::size_t reads = 0;
  const fs::path path = dir / "fuzz.ply";
  const auto try_read = [&](const std::string& bytes) {
    write_bytes(path, bytes);
    ++reads;
    try {
      read_ply(path);
    } catch (const FileError& error) {
      const std::string message = error.what();
      if (message.find('\n') != std::string::npos ||
          message.find(path.string()) == std::string::npos) {
        ++failures;
      }
    } catch (...) {
      ++failures;
    }
  };
  std::vector<std::string> valid = {hand_binary(false), hand_binary(true)};
  for (const PlyFormat format : kFormats) {
    write_ply(dir / "valid.ply", mixed_cloud(6, 9), format);
    valid.push_back(read_bytes(dir / "valid.ply"));
  }
  for (const std::string& file : valid) {
    for (std::size_t length = 0; length < file.size(); ++length) {
      try_read(file.substr(0, length));
    }
    for (int round = 0; round < 1500; ++round) {
      std::string corrupt = file;
      const int edits = 1 + round % 4;
      for (int e = 0; e < edits; ++e) {
        corrupt[rng() % corrupt.size()] = static_cast<char>(rng());
      }
      try_read(corrupt);
    }
  }
  EXPECT_EQ(failures, 0u) << "of " << reads << " reads";
}

}  // namespace
}  // namespace sc::io
