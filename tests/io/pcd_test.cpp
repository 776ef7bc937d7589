// Tests of the PCD reader/writer: round trips, the real PCL files, and a corpus of broken files.
#include "sensorclouds/io/pcd.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "io_test_helpers.hpp"

namespace sc::io {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

// ---------------------------------------------------------------------------------------------
// Helpers

using testing::read_bytes;
using testing::TempDir;
using testing::write_bytes;

fs::path pcl_dir() {
  return testing::shared_pcl_dir();
}

void append_u32(std::string& out, std::uint32_t value) {
  for (int shift = 0; shift < 32; shift += 8) {
    out += static_cast<char>((value >> shift) & 0xffu);
  }
}

template <class T>
std::vector<T> as_vector(std::span<const T> values) {
  return {values.begin(), values.end()};
}

// Explains the first difference between two clouds, which operator== alone would not say.
::testing::AssertionResult same_cloud(const PcdCloud& expected, const PcdCloud& actual) {
  if (expected == actual) {
    return ::testing::AssertionSuccess();
  }
  auto failure = ::testing::AssertionFailure();
  if (expected.version() != actual.version()) {
    failure << "version differs; ";
  }
  if (expected.width() != actual.width() || expected.height() != actual.height()) {
    failure << "dimensions " << expected.width() << "x" << expected.height() << " vs "
            << actual.width() << "x" << actual.height() << "; ";
  }
  if (expected.viewpoint() != actual.viewpoint()) {
    failure << "viewpoint differs; ";
  }
  if (expected.fields().size() != actual.fields().size()) {
    return failure << expected.fields().size() << " vs " << actual.fields().size() << " fields";
  }
  for (std::size_t i = 0; i < expected.fields().size(); ++i) {
    const PcdField& a = expected.fields()[i];
    const PcdField& b = actual.fields()[i];
    if (a.name != b.name || a.type != b.type || a.size != b.size || a.count != b.count) {
      failure << "field " << i << " header differs (" << a.name << " vs " << b.name << "); ";
    } else if (a.data != b.data) {
      const auto mismatch =
          std::mismatch(a.data.begin(), a.data.end(), b.data.begin(), b.data.end());
      failure << "field " << a.name << " data differs at byte " << (mismatch.first - a.data.begin())
              << "; ";
    }
  }
  return failure;
}

// The message of the FileError that reading `path` throws, or a failure description.
std::string read_error(const fs::path& path) {
  try {
    read_pcd(path);
  } catch (const FileError& error) {
    return error.what();
  } catch (const std::exception& error) {
    return std::string("NOT A FileError: ") + error.what();
  }
  return "NO ERROR";
}

std::size_t count_finite_xyz(const PcdCloud& cloud) {
  const XyzColumns xyz = cloud.xyz();
  std::size_t finite = 0;
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    if (std::isfinite(xyz.x[i]) && std::isfinite(xyz.y[i]) && std::isfinite(xyz.z[i])) {
      ++finite;
    }
  }
  return finite;
}

constexpr std::array kEncodings = {PcdEncoding::kAscii, PcdEncoding::kBinary,
                                   PcdEncoding::kBinaryCompressed};

std::string encoding_name(PcdEncoding encoding) {
  switch (encoding) {
    case PcdEncoding::kAscii:
      return "ascii";
    case PcdEncoding::kBinary:
      return "binary";
    case PcdEncoding::kBinaryCompressed:
      return "binary_compressed";
  }
  return "?";
}

// A cloud exercising every value type, COUNT > 1, padding, NaN, infinities, signed zero,
// subnormals and the extremes of each integer type.
PcdCloud mixed_cloud(std::size_t width, std::size_t height, std::uint32_t seed) {
  const std::size_t n = width * height;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> coordinate(-50.0f, 50.0f);
  const std::vector<float> specials_f = testing::special_floats();
  const std::vector<double> specials_d = testing::special_doubles();
  std::vector<float> x(n), y(n), z(n), normal(3 * n);
  std::vector<double> intensity(n);
  std::vector<std::uint8_t> label(n), padding(3 * n);
  std::vector<std::uint16_t> u2(n);
  std::vector<std::uint32_t> ring(n);
  std::vector<std::uint64_t> stamp(n);
  std::vector<std::int8_t> i1(n);
  std::vector<std::int16_t> offset(2 * n);
  std::vector<std::int32_t> i4(n);
  std::vector<std::int64_t> delta(n);
  for (std::size_t i = 0; i < n; ++i) {
    x[i] = coordinate(rng);
    y[i] = i % 5 == 3 ? specials_f[i % specials_f.size()] : coordinate(rng);
    z[i] = i % 7 == 0 ? std::numeric_limits<float>::quiet_NaN() : coordinate(rng);
    for (std::size_t k = 0; k < 3; ++k) {
      normal[3 * i + k] = specials_f[(i + k) % specials_f.size()];
    }
    intensity[i] = i % 2 == 0 ? specials_d[i % specials_d.size()] : std::ldexp(double(rng()), -20);
    label[i] = static_cast<std::uint8_t>(i % 2 == 0 ? 255 : rng());
    for (std::size_t k = 0; k < 3; ++k) {
      padding[3 * i + k] = static_cast<std::uint8_t>(rng());
    }
    u2[i] = static_cast<std::uint16_t>(rng());
    ring[i] =
        i % 3 == 0 ? std::numeric_limits<std::uint32_t>::max() : static_cast<std::uint32_t>(rng());
    stamp[i] = i % 3 == 0 ? std::numeric_limits<std::uint64_t>::max()
                          : (std::uint64_t{rng()} << 32) | rng();
    i1[i] = static_cast<std::int8_t>(i % 2 == 0 ? -128 : 127);
    offset[2 * i] = std::numeric_limits<std::int16_t>::min();
    offset[2 * i + 1] = static_cast<std::int16_t>(rng());
    i4[i] = static_cast<std::int32_t>(rng());
    delta[i] =
        i % 2 == 0 ? std::numeric_limits<std::int64_t>::min() : -static_cast<std::int64_t>(rng());
  }
  PcdCloud cloud(width, height);
  cloud.add_column<float>("x", x);
  cloud.add_column<float>("y", y);
  cloud.add_column<float>("z", z);
  cloud.add_column<std::uint8_t>("_", padding, 3);
  cloud.add_column<double>("intensity", intensity);
  cloud.add_column<float>("normal", normal, 3);
  cloud.add_column<std::uint8_t>("label", label);
  cloud.add_column<std::uint16_t>("u2", u2);
  cloud.add_column<std::uint32_t>("ring", ring);
  cloud.add_column<std::uint64_t>("stamp", stamp);
  cloud.add_column<std::int8_t>("i1", i1);
  cloud.add_column<std::int16_t>("offset", offset, 2);
  cloud.add_column<std::int32_t>("i4", i4);
  cloud.add_column<std::int64_t>("delta", delta);
  cloud.add_column<std::uint8_t>("_", std::span<const std::uint8_t>(padding).first(n));
  cloud.set_viewpoint({1.5, -2.25, 0.1, 0.7071067811865476, 0, 0.7071067811865476, 0});
  return cloud;
}

// ---------------------------------------------------------------------------------------------
// (1) Round trips

class RoundTrip : public ::testing::TestWithParam<
                      std::tuple<PcdEncoding, std::pair<std::size_t, std::size_t>>> {};

TEST_P(RoundTrip, WriteThenReadGivesAnIdenticalCloud) {
  const auto [encoding, dims] = GetParam();
  const PcdCloud cloud = mixed_cloud(dims.first, dims.second, 42);
  TempDir dir;
  const fs::path path = dir / "cloud.pcd";
  write_pcd(path, cloud, encoding);
  const PcdCloud back = read_pcd(path);
  EXPECT_TRUE(same_cloud(cloud, back));
  EXPECT_EQ(back.organized(), dims.second > 1);
  EXPECT_EQ(back.size(), dims.first * dims.second);
  // Writing what was read must reproduce the file byte for byte.
  const fs::path again = dir / "again.pcd";
  write_pcd(again, back, encoding);
  EXPECT_EQ(read_bytes(path), read_bytes(again));
}

INSTANTIATE_TEST_SUITE_P(
    AllEncodings, RoundTrip,
    ::testing::Combine(::testing::ValuesIn(kEncodings),
                       ::testing::Values(std::pair<std::size_t, std::size_t>{37, 1},
                                         std::pair<std::size_t, std::size_t>{8, 5},
                                         std::pair<std::size_t, std::size_t>{1, 1},
                                         std::pair<std::size_t, std::size_t>{0, 1},
                                         std::pair<std::size_t, std::size_t>{64, 48})),
    [](const auto& param_info) {
      const auto& dims = std::get<1>(param_info.param);
      return encoding_name(std::get<0>(param_info.param)) + "_" + std::to_string(dims.first) + "x" +
             std::to_string(dims.second);
    });

TEST(RoundTrip, LargeXyzCloudCompresses) {
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0.0f, 0.01f);
  const std::size_t n = 200000;
  std::vector<float> x(n), y(n), z(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t column = i % 640;
    const std::size_t row = i / 640;
    x[i] = static_cast<float>(column) * 0.01f;
    y[i] = static_cast<float>(row) * 0.01f;
    z[i] = i % 11 == 0 ? std::numeric_limits<float>::quiet_NaN() : 2.0f + noise(rng);
  }
  const PcdCloud cloud = PcdCloud::from_xyz(x, y, z);
  TempDir dir;
  for (const PcdEncoding encoding : kEncodings) {
    SCOPED_TRACE(encoding_name(encoding));
    const fs::path path = dir / (encoding_name(encoding) + ".pcd");
    write_pcd(path, cloud, encoding);
    EXPECT_TRUE(same_cloud(cloud, read_pcd(path)));
  }
  EXPECT_LT(fs::file_size(dir / "binary_compressed.pcd"), fs::file_size(dir / "binary.pcd"));
}

TEST(RoundTrip, BinaryEncodingsKeepNanPayloadsAsciiKeepsNanSign) {
  const std::vector<std::uint32_t> bits = {0x7fc00123u, 0xffc00000u, 0x7f800001u, 0x7fc00000u};
  std::vector<float> values(bits.size());
  std::memcpy(values.data(), bits.data(), bits.size() * sizeof(float));
  PcdCloud cloud(values.size(), 1);
  cloud.add_column<float>("rgb", values);
  TempDir dir;
  for (const PcdEncoding encoding : {PcdEncoding::kBinary, PcdEncoding::kBinaryCompressed}) {
    write_pcd(dir / "nan.pcd", cloud, encoding);
    EXPECT_TRUE(same_cloud(cloud, read_pcd(dir / "nan.pcd"))) << encoding_name(encoding);
  }
  write_pcd(dir / "nan.pcd", cloud, PcdEncoding::kAscii);
  const PcdCloud ascii = read_pcd(dir / "nan.pcd");
  const auto back = ascii.column<float>("rgb");
  for (std::size_t i = 0; i < values.size(); ++i) {
    EXPECT_TRUE(std::isnan(back[i]));
    EXPECT_EQ(std::signbit(back[i]), std::signbit(values[i]));
  }
}

TEST(RoundTrip, VersionIsWrittenAs07) {
  PcdCloud cloud = mixed_cloud(3, 1, 1);
  cloud.set_version(".5");
  TempDir dir;
  write_pcd(dir / "v.pcd", cloud, PcdEncoding::kBinary);
  EXPECT_THAT(read_bytes(dir / "v.pcd"), HasSubstr("\nVERSION 0.7\n"));
  EXPECT_EQ(read_pcd(dir / "v.pcd").version(), "0.7");
}

// ---------------------------------------------------------------------------------------------
// Ascii and header syntax

TEST(AsciiSyntax, AcceptsNanInfSignsCommentsCrlfTabsAndBlankLines) {
  TempDir dir;
  const fs::path path = dir / "syntax.pcd";
  write_bytes(path,
              "# .PCD v0.7 - Point Cloud Data file format\r\n"
              "VERSION 0.7   \r\n"
              "FIELDS x y z  # coordinates\r\n"
              "SIZE 4 4 8\r\n"
              "\r\n"
              "TYPE F F F\t\r\n"
              "COUNT 1 1 1\r\n"
              "WIDTH 4\r\n"
              "HEIGHT 1\r\n"
              "VIEWPOINT 1 2 3 1 0 0 0\r\n"
              "POINTS 4\r\n"
              "DATA ascii\r\n"
              "nan NaN -nan\r\n"
              "inf\t-Inf  +INFINITY\r\n"
              "\r\n"
              "+1.5 -0 1e-46\r\n"
              "3.4028235e38 -1.17549435e-38 4.9406564584124654e-324\r\n"
              "\r\n");
  const PcdCloud cloud = read_pcd(path);
  ASSERT_EQ(cloud.size(), 4u);
  const auto x = cloud.column<float>("x");
  const auto y = cloud.column<float>("y");
  const auto z = cloud.column<double>("z");
  EXPECT_TRUE(std::isnan(x[0]) && std::isnan(y[0]) && std::isnan(z[0]));
  EXPECT_TRUE(std::signbit(z[0]));
  EXPECT_EQ(x[1], std::numeric_limits<float>::infinity());
  EXPECT_EQ(y[1], -std::numeric_limits<float>::infinity());
  EXPECT_EQ(z[1], std::numeric_limits<double>::infinity());
  EXPECT_EQ(x[2], 1.5f);
  EXPECT_TRUE(y[2] == 0.0f && std::signbit(y[2]));
  EXPECT_EQ(z[2], 1e-46);
  EXPECT_EQ(x[3], std::numeric_limits<float>::max());
  EXPECT_EQ(y[3], -std::numeric_limits<float>::min());
  EXPECT_EQ(z[3], std::numeric_limits<double>::denorm_min());
  EXPECT_EQ(cloud.viewpoint(), (PcdCloud::Viewpoint{1, 2, 3, 1, 0, 0, 0}));
}

TEST(AsciiSyntax, UnderflowRoundsToSignedZero) {
  TempDir dir;
  write_bytes(dir / "tiny.pcd",
              "FIELDS x y\nSIZE 4 8\nTYPE F F\nWIDTH 1\nDATA ascii\n-1e-50 1e-400\n");
  const PcdCloud cloud = read_pcd(dir / "tiny.pcd");
  EXPECT_TRUE(cloud.column<float>("x")[0] == 0.0f && std::signbit(cloud.column<float>("x")[0]));
  EXPECT_EQ(cloud.column<double>("y")[0], 0.0);
}

TEST(AsciiSyntax, OldHeadersWithoutCountViewpointPointsOrHeight) {
  TempDir dir;
  write_bytes(dir / "old.pcd",
              "VERSION .5\nCOLUMNS x y z\nSIZE 4 4 4\nTYPE F F F\nWIDTH 2\nDATA ascii\n"
              "1 2 3\n4 5 6");  // no final newline
  const PcdCloud cloud = read_pcd(dir / "old.pcd");
  EXPECT_EQ(cloud.version(), ".5");
  EXPECT_EQ(cloud.width(), 2u);
  EXPECT_EQ(cloud.height(), 1u);
  EXPECT_EQ(cloud.viewpoint(), PcdCloud::kIdentityViewpoint);
  EXPECT_EQ(as_vector(cloud.xyz().z), (std::vector<float>{3, 6}));
}

// Without a VIEWPOINT line the cloud's viewpoint is the identity, and the file says it had none.
TEST(AsciiSyntax, ReadPcdFileTellsWhetherTheHeaderStatesAViewpoint) {
  TempDir dir;
  write_bytes(dir / "none.pcd", "FIELDS x\nSIZE 4\nTYPE F\nWIDTH 1\nDATA ascii\n1\n");
  write_bytes(dir / "some.pcd",
              "FIELDS x\nSIZE 4\nTYPE F\nWIDTH 1\nVIEWPOINT 1 2 3 1 0 0 0\nDATA ascii\n1\n");
  const PcdFile none = read_pcd_file(dir / "none.pcd");
  EXPECT_FALSE(none.viewpoint_stated);
  EXPECT_EQ(none.cloud.viewpoint(), PcdCloud::kIdentityViewpoint);
  const PcdFile some = read_pcd_file(dir / "some.pcd");
  EXPECT_TRUE(some.viewpoint_stated);
  EXPECT_EQ(some.cloud.viewpoint(), (PcdCloud::Viewpoint{1, 2, 3, 1, 0, 0, 0}));
  EXPECT_EQ(some.cloud, read_pcd(dir / "some.pcd"));
}

TEST(AsciiSyntax, PaddingFieldsAreReadAndPlaceholdersBecomeZero) {
  TempDir dir;
  write_bytes(dir / "pad.pcd",
              "FIELDS x _ y _\nSIZE 4 1 4 4\nTYPE F U F F\nCOUNT 1 2 1 1\nWIDTH 2\nHEIGHT 1\n"
              "POINTS 2\nDATA ascii\n1 7 8 2 0\n3 x x 4 5\n");
  const PcdCloud cloud = read_pcd(dir / "pad.pcd");
  ASSERT_EQ(cloud.fields().size(), 4u);
  EXPECT_EQ(as_vector(cloud.column<float>("y")), (std::vector<float>{2, 4}));
  EXPECT_EQ(as_vector(cloud.column<std::uint8_t>("_")), (std::vector<std::uint8_t>{7, 8, 0, 0}));
  EXPECT_EQ(cloud.fields()[3].data.size(), 8u);
}

TEST(AsciiSyntax, IntegerTypesParseTheirFullRange) {
  TempDir dir;
  write_bytes(dir / "ints.pcd",
              "FIELDS a b c d\nSIZE 1 2 8 8\nTYPE I U I U\nWIDTH 2\nDATA ascii\n"
              "-128 65535 -9223372036854775808 18446744073709551615\n"
              "+127 0 9223372036854775807 0\n");
  const PcdCloud cloud = read_pcd(dir / "ints.pcd");
  EXPECT_EQ(as_vector(cloud.column<std::int8_t>("a")), (std::vector<std::int8_t>{-128, 127}));
  EXPECT_EQ(cloud.column<std::uint16_t>("b")[0], 65535);
  EXPECT_EQ(cloud.column<std::int64_t>("c")[0], std::numeric_limits<std::int64_t>::min());
  EXPECT_EQ(cloud.column<std::uint64_t>("d")[0], std::numeric_limits<std::uint64_t>::max());
}

// ---------------------------------------------------------------------------------------------
// In-memory API

TEST(CloudApi, AccessorsAndTypeChecks) {
  const std::vector<float> x = {1, 2, 3}, y = {4, 5, 6}, z = {7, 8, 9};
  PcdCloud cloud = PcdCloud::from_xyz(x, y, z);
  EXPECT_EQ(cloud.size(), 3u);
  EXPECT_FALSE(cloud.organized());
  EXPECT_EQ(cloud.bytes_per_point(), 12u);
  ASSERT_NE(cloud.find("y"), nullptr);
  EXPECT_EQ(cloud.find("y")->type, PcdType::kFloat);
  EXPECT_EQ(cloud.find("rgb"), nullptr);
  EXPECT_EQ(as_vector(cloud.xyz().y), y);
  EXPECT_THROW(cloud.column<double>("x"), std::invalid_argument);
  EXPECT_THROW(cloud.column<std::int32_t>("x"), std::invalid_argument);
  EXPECT_THROW(cloud.column<float>("nope"), std::invalid_argument);

  cloud.mutable_column<float>("x")[1] = 20;
  EXPECT_EQ(cloud.column<float>("x")[1], 20.0f);

  cloud.add_zero_column("label", PcdType::kUnsigned, 4);
  EXPECT_EQ(as_vector(cloud.column<std::uint32_t>("label")), (std::vector<std::uint32_t>{0, 0, 0}));
  EXPECT_THROW(cloud.add_column<float>("x", x), std::invalid_argument);  // duplicate
  EXPECT_THROW(cloud.add_column<float>("w", std::span(x).first(2)), std::invalid_argument);
  EXPECT_THROW(cloud.add_column<float>("a b", x), std::invalid_argument);  // space
  EXPECT_THROW(cloud.add_column<float>("", x), std::invalid_argument);
  EXPECT_THROW(cloud.add_zero_column("f2", PcdType::kFloat, 2), std::invalid_argument);
  EXPECT_THROW(cloud.add_zero_column("c0", PcdType::kFloat, 4, 0), std::invalid_argument);
  EXPECT_NO_THROW(cloud.add_column<float>("_", x));
  EXPECT_NO_THROW(cloud.add_column<float>("_", x));  // padding may repeat

  EXPECT_THROW(PcdCloud::from_xyz(x, y, std::span(z).first(2)), std::invalid_argument);
}

TEST(CloudApi, ReshapeAndOrganized) {
  PcdCloud cloud(6, 1);
  cloud.add_zero_column("x", PcdType::kFloat, 4);
  cloud.reshape(3, 2);
  EXPECT_TRUE(cloud.organized());
  EXPECT_EQ(cloud.size(), 6u);
  EXPECT_THROW(cloud.reshape(4, 2), std::invalid_argument);
}

TEST(CloudApi, XyzNeedsFloat32Coordinates) {
  PcdCloud cloud(2, 1);
  cloud.add_zero_column("x", PcdType::kFloat, 4);
  cloud.add_zero_column("y", PcdType::kFloat, 4);
  EXPECT_THROW(
      {
        try {
          cloud.xyz();
        } catch (const std::invalid_argument& error) {
          EXPECT_THAT(error.what(), HasSubstr("'z' there is none"));
          throw;
        }
      },
      std::invalid_argument);
  cloud.add_zero_column("z", PcdType::kFloat, 8);
  try {
    cloud.xyz();
    ADD_FAILURE() << "xyz() accepted an F8 z";
  } catch (const std::invalid_argument& error) {
    EXPECT_THAT(error.what(), HasSubstr("it is F8 with COUNT 1"));
  }
}

TEST(CloudApi, WriteErrorsNameTheFile) {
  TempDir dir;
  const PcdCloud empty;
  try {
    write_pcd(dir / "nofields.pcd", empty, PcdEncoding::kBinary);
    ADD_FAILURE() << "wrote a cloud without fields";
  } catch (const FileError& error) {
    EXPECT_THAT(error.what(), HasSubstr("nofields.pcd: cannot write a cloud without fields"));
  }
  const PcdCloud cloud = mixed_cloud(2, 1, 3);
  const fs::path missing = dir / "no_such_dir" / "out.pcd";
  try {
    write_pcd(missing, cloud, PcdEncoding::kAscii);
    ADD_FAILURE() << "wrote into a missing directory";
  } catch (const FileError& error) {
    EXPECT_THAT(error.what(), HasSubstr("out.pcd: cannot open for writing"));
    EXPECT_EQ(error.path(), missing);
  }
  PcdCloud bad_viewpoint = cloud;
  bad_viewpoint.set_viewpoint({0, 0, std::nan(""), 1, 0, 0, 0});
  EXPECT_THROW(write_pcd(dir / "vp.pcd", bad_viewpoint, PcdEncoding::kAscii), FileError);
}

// ---------------------------------------------------------------------------------------------
// (2) The real files

// A decoder written from the format description, sharing nothing with the library: finds the
// DATA line by text search and decompresses LZF with its own loop.
struct ReferenceCompressed {
  std::vector<std::size_t> field_bytes;  // SIZE * COUNT per field
  std::size_t points = 0;
  std::vector<std::uint8_t> payload;  // SoA, as stored
};

std::optional<std::vector<std::uint8_t>> reference_lzf(const std::uint8_t* in, std::size_t size,
                                                       std::size_t expected) {
  std::vector<std::uint8_t> out;
  out.reserve(expected);
  std::size_t ip = 0;
  while (ip < size) {
    const unsigned ctrl = in[ip++];
    if (ctrl < 32) {  // literal run of ctrl + 1 bytes
      const std::size_t run = ctrl + 1;
      if (ip + run > size) {
        return std::nullopt;
      }
      out.insert(out.end(), in + ip, in + ip + run);
      ip += run;
    } else {  // back-reference: length in the top 3 bits (7 = extended), 13-bit distance
      std::size_t length = ctrl >> 5;
      if (length == 7) {
        if (ip >= size) {
          return std::nullopt;
        }
        length += in[ip++];
      }
      if (ip >= size) {
        return std::nullopt;
      }
      const std::size_t distance = ((ctrl & 0x1fu) << 8) + in[ip++] + 1;
      if (distance > out.size()) {
        return std::nullopt;
      }
      const std::size_t from = out.size() - distance;
      for (std::size_t k = 0; k < length + 2; ++k) {
        out.push_back(out[from + k]);
      }
    }
    if (out.size() > expected) {
      return std::nullopt;
    }
  }
  return out;
}

std::vector<std::size_t> header_numbers(const std::string& file, const std::string& keyword) {
  const std::size_t at = file.find("\n" + keyword + " ");
  std::istringstream line(file.substr(at + keyword.size() + 2, file.find('\n', at + 1) - at));
  std::vector<std::size_t> numbers;
  std::size_t value = 0;
  while (line >> value) {
    numbers.push_back(value);
  }
  return numbers;
}

ReferenceCompressed reference_decode(const fs::path& path) {
  const std::string file = read_bytes(path);
  ReferenceCompressed ref;
  const std::vector<std::size_t> sizes = header_numbers(file, "SIZE");
  const std::vector<std::size_t> counts = header_numbers(file, "COUNT");
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    ref.field_bytes.push_back(sizes[i] * counts[i]);
  }
  ref.points = header_numbers(file, "POINTS").at(0);
  const std::string marker = "\nDATA binary_compressed\n";
  const std::size_t data = file.find(marker) + marker.size();
  const auto* bytes = reinterpret_cast<const std::uint8_t*>(file.data() + data);
  std::uint32_t compressed = 0;
  std::uint32_t uncompressed = 0;
  std::memcpy(&compressed, bytes, 4);
  std::memcpy(&uncompressed, bytes + 4, 4);
  auto payload = reference_lzf(bytes + 8, compressed, uncompressed);
  if (payload) {
    ref.payload = std::move(*payload);
  }
  return ref;
}

struct RealFile {
  std::string name;
  bool compressed;
  std::size_t min_finite;  // plausible range of points with finite x, y and z
  std::size_t max_finite;
};

std::vector<RealFile> real_files() {
  std::vector<RealFile> files = {
      // Finite x/y/z counts were 397, 239075, 209280, 254456 and 241407 when this was written
      // (the independent decoder below checks every byte); the ranges catch wholesale losses.
      {"bunny.pcd", false, 397, 397},
      {"five_people.pcd", true, 215000, 265000},
      {"table_scene_mug_stereo_textured.pcd", true, 188000, 230000},
      {"office1.pcd", true, 229000, 280000},
      {"milk_cartoon_all_small_clorox.pcd", true, 217000, 265000},
  };
  std::vector<std::string> frames;
  // Evaluated while tests register, so a missing folder must not throw (the test below fails).
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(pcl_dir() / "grabber_sequences" / "pcd", ec)) {
    if (entry.path().extension() == ".pcd") {
      frames.push_back("grabber_sequences/pcd/" + entry.path().filename().string());
    }
  }
  std::sort(frames.begin(), frames.end());
  // The three frames have 271328 to 271575 finite points.
  for (const std::string& frame : frames) {
    files.push_back({frame, true, 260000, 285000});
  }
  return files;
}

TEST(RealFiles, TheGrabberSequenceIsThere) {
  std::size_t frames = 0;
  for (const RealFile& file : real_files()) {
    frames += file.name.starts_with("grabber") ? 1 : 0;
  }
  EXPECT_GE(frames, 3u);
}

TEST(RealFiles, BunnyIsTheAsciiStanfordBunny) {
  const PcdCloud cloud = read_pcd(pcl_dir() / "bunny.pcd");
  EXPECT_EQ(cloud.size(), 397u);
  EXPECT_EQ(cloud.width(), 397u);
  EXPECT_FALSE(cloud.organized());
  EXPECT_EQ(cloud.version(), ".5");
  EXPECT_EQ(count_finite_xyz(cloud), 397u);
  // Its first data line, "0.0054216 0.11349 0.040749", read by the standard library.
  const std::string text = read_bytes(pcl_dir() / "bunny.pcd");
  std::istringstream first(text.substr(text.find("DATA ascii\n") + 11));
  float x = 0, y = 0, z = 0;
  first >> x >> y >> z;
  EXPECT_EQ(cloud.xyz().x[0], x);
  EXPECT_EQ(cloud.xyz().y[0], y);
  EXPECT_EQ(cloud.xyz().z[0], z);
  EXPECT_FLOAT_EQ(x, 0.0054216f);
}

void PrintTo(const RealFile& file, std::ostream* out) {
  *out << file.name;
}

class RealFileTest : public ::testing::TestWithParam<RealFile> {};

TEST_P(RealFileTest, ReadsWithItsHeaderPointCountAndPlausibleFiniteCount) {
  const RealFile& file = GetParam();
  const fs::path path = pcl_dir() / file.name;
  const PcdCloud cloud = read_pcd(path);
  const std::string text = read_bytes(path);
  EXPECT_EQ(cloud.size(), header_numbers(text, "POINTS").at(0));
  EXPECT_EQ(cloud.width(), header_numbers(text, "WIDTH").at(0));
  if (file.compressed) {
    EXPECT_EQ(cloud.width(), 640u);
    EXPECT_EQ(cloud.height(), 480u);
    EXPECT_TRUE(cloud.organized());
    EXPECT_TRUE(cloud.find("rgb") != nullptr || cloud.find("rgba") != nullptr);
  }
  const std::size_t finite = count_finite_xyz(cloud);
  EXPECT_GE(finite, file.min_finite);
  EXPECT_LE(finite, file.max_finite);
  RecordProperty("finite_points", std::to_string(finite));
}

TEST_P(RealFileTest, MatchesAnIndependentDecoder) {
  const RealFile& file = GetParam();
  const fs::path path = pcl_dir() / file.name;
  if (!file.compressed) {
    // The ascii bunny: every x y z parsed by the standard library's stream extraction.
    const PcdCloud cloud = read_pcd(path);
    const std::string text = read_bytes(path);
    std::istringstream values(text.substr(text.find("DATA ascii\n") + 11));
    const XyzColumns xyz = cloud.xyz();
    std::size_t points = 0;
    for (float x = 0, y = 0, z = 0; values >> x >> y >> z; ++points) {
      ASSERT_LT(points, cloud.size());
      EXPECT_EQ(xyz.x[points], x);
      EXPECT_EQ(xyz.y[points], y);
      EXPECT_EQ(xyz.z[points], z);
    }
    EXPECT_EQ(points, cloud.size());
    return;
  }
  const ReferenceCompressed ref = reference_decode(path);
  const PcdCloud cloud = read_pcd(path);
  ASSERT_EQ(cloud.size(), ref.points);
  ASSERT_EQ(cloud.fields().size(), ref.field_bytes.size());
  std::size_t offset = 0;
  for (std::size_t i = 0; i < ref.field_bytes.size(); ++i) {
    const PcdField& field = cloud.fields()[i];
    const std::size_t bytes = ref.field_bytes[i] * ref.points;
    ASSERT_EQ(field.data.size(), bytes) << field.name;
    ASSERT_LE(offset + bytes, ref.payload.size());
    EXPECT_EQ(std::memcmp(field.data.data(), ref.payload.data() + offset, bytes), 0) << field.name;
    offset += bytes;
  }
  EXPECT_EQ(offset, ref.payload.size());
}

TEST_P(RealFileTest, ReencodesIdenticallyInEveryEncoding) {
  const RealFile& file = GetParam();
  PcdCloud cloud = read_pcd(pcl_dir() / file.name);
  cloud.set_version("0.7");  // what the writer produces
  TempDir dir;
  for (const PcdEncoding encoding : kEncodings) {
    SCOPED_TRACE(encoding_name(encoding));
    const fs::path copy = dir / (encoding_name(encoding) + ".pcd");
    write_pcd(copy, cloud, encoding);
    EXPECT_TRUE(same_cloud(cloud, read_pcd(copy)));
  }
}

INSTANTIATE_TEST_SUITE_P(Pcl, RealFileTest, ::testing::ValuesIn(real_files()),
                         [](const auto& param_info) {
                           std::string name = param_info.param.name;
                           for (char& c : name) {
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           }
                           return name;
                         });

// ---------------------------------------------------------------------------------------------
// (3) Broken files

// A standard header (lines 1-11: comment, VERSION, FIELDS, SIZE, TYPE, COUNT, WIDTH, HEIGHT,
// POINTS, VIEWPOINT, DATA) with replaceable parts.
struct HeaderParts {
  std::string fields = "FIELDS x y z\n";
  std::string size = "SIZE 4 4 4\n";
  std::string type = "TYPE F F F\n";
  std::string count = "COUNT 1 1 1\n";
  std::string width = "WIDTH 2\n";
  std::string height = "HEIGHT 1\n";
  std::string points = "POINTS 2\n";
  std::string viewpoint = "VIEWPOINT 0 0 0 1 0 0 0\n";
  std::string data = "DATA ascii\n";

  std::string text() const {
    return "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n" + fields + size + type +
           count + width + height + points + viewpoint + data;
  }
};

std::string header_with(void (*edit)(HeaderParts&)) {
  HeaderParts parts;
  edit(parts);
  return parts.text();
}

std::string dimension_lines(std::uint64_t width, std::uint64_t height, std::uint64_t points) {
  return "WIDTH " + std::to_string(width) + "\nHEIGHT " + std::to_string(height) + "\nPOINTS " +
         std::to_string(points) + "\n";
}

// A header of `points` x y z floats with the given DATA encoding.
std::string xyz_header(std::uint64_t points, const std::string& encoding) {
  HeaderParts parts;
  parts.width = "";
  parts.height = "";
  parts.points = dimension_lines(points, 1, points);
  parts.data = "DATA " + encoding + "\n";
  return parts.text();
}

std::string compressed_file(std::uint64_t points, std::uint32_t compressed,
                            std::uint32_t uncompressed, const std::string& payload) {
  std::string file = xyz_header(points, "binary_compressed");
  append_u32(file, compressed);
  append_u32(file, uncompressed);
  return file + payload;
}

struct BrokenCase {
  std::string name;
  std::string contents;
  std::string phrase;
};

std::vector<BrokenCase> broken_cases() {
  std::vector<BrokenCase> cases = {
      {"empty.pcd", "", "empty.pcd: empty file"},
      {"truncated_header.pcd", "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4",
       "truncated_header.pcd: missing DATA line"},
      {"missing_data_line.pcd", header_with([](HeaderParts& p) { p.data = ""; }),
       "missing_data_line.pcd: missing DATA line: the header ends after line 10"},
      {"data_without_data_line.pcd",
       header_with([](HeaderParts& p) { p.data = ""; }) + "1 2 3\n4 5 6\n",
       "data_without_data_line.pcd:11: unknown header keyword '1'"},
      {"truncated_binary.pcd", xyz_header(307200, "binary") + std::string(1024, '\0'),
       "truncated_binary.pcd: data truncated: header declares 307200 points of 12 bytes "
       "(3686400 bytes) but only 1024 bytes follow"},
      {"truncated_ascii_short.pcd", xyz_header(10, "ascii") + "1 2 3\n4 5 6\n",
       "data truncated: header declares 10 points of 3 values but only 12 bytes of ascii data "
       "follow"},
      {"truncated_ascii_lines.pcd",
       xyz_header(3, "ascii") + "1.000000 2.000000 3.000000\n4.000000 5.000000 6.000000\n",
       "data truncated: header declares 3 points but the ascii data ends after 2"},
      {"points_mismatch.pcd", header_with([](HeaderParts& p) { p.points = "POINTS 12\n"; }),
       "points_mismatch.pcd:9: POINTS 12 does not match WIDTH * HEIGHT = 2 * 1 = 2"},
      {"fields_size_mismatch.pcd", header_with([](HeaderParts& p) { p.size = "SIZE 4 4\n"; }),
       "fields_size_mismatch.pcd:4: FIELDS has 3 names but SIZE has 2 values"},
      {"fields_type_mismatch.pcd", header_with([](HeaderParts& p) { p.type = "TYPE F F F F\n"; }),
       "fields_type_mismatch.pcd:5: FIELDS has 3 names but TYPE has 4 values"},
      {"fields_count_mismatch.pcd", header_with([](HeaderParts& p) { p.count = "COUNT 1\n"; }),
       "fields_count_mismatch.pcd:6: FIELDS has 3 names but COUNT has 1 values"},
      {"bad_type.pcd", header_with([](HeaderParts& p) { p.type = "TYPE F Q F\n"; }),
       "bad_type.pcd:5: unknown TYPE 'Q' for field 'y'"},
      {"bad_size.pcd", header_with([](HeaderParts& p) { p.size = "SIZE 4 3 4\n"; }),
       "bad_size.pcd:4: SIZE of field 'y' is 3, not 1, 2, 4 or 8"},
      {"half_float.pcd", header_with([](HeaderParts& p) { p.size = "SIZE 4 4 2\n"; }),
       "half_float.pcd:5: field 'z' is TYPE F with SIZE 2"},
      {"huge_points_binary.pcd", xyz_header(4294967295u, "binary") + std::string(24, '\0'),
       "huge_points_binary.pcd: data truncated: header declares 4294967295 points of 12 bytes "
       "(51539607540 bytes) but only 24 bytes follow"},
      {"huge_points_ascii.pcd", xyz_header(4294967295u, "ascii") + "1 2 3\n",
       "huge_points_ascii.pcd: data truncated: header declares 4294967295 points of 3 values"},
      {"huge_points_compressed.pcd",
       compressed_file(4294967295u, 4, 4294967295u, std::string(4, '\0')),
       "uncompressed size 4294967295 does not match the header"},
      {"huge_width.pcd", header_with([](HeaderParts& p) { p.width = "WIDTH 99999999999\n"; }),
       "huge_width.pcd:7: WIDTH '99999999999' is too large (at most 4294967295)"},
      {"overflowing_width.pcd",
       header_with([](HeaderParts& p) { p.width = "WIDTH 123456789012345678901234567890\n"; }),
       "overflowing_width.pcd:7: WIDTH '123456789012345678901234567890' is too large"},
      {"huge_product.pcd", header_with([](HeaderParts& p) {
         p.width = "WIDTH 4294967295\n";
         p.height = "HEIGHT 4294967295\n";
         p.points = "";
       }),
       "huge_product.pcd:8: WIDTH * HEIGHT = 18446744065119617025 points is too large"},
      {"huge_count.pcd", header_with([](HeaderParts& p) {
         p.count = "COUNT 4294967295 4294967295 4294967295\n";
         p.size = "SIZE 8 8 8\n";
         p.width = "WIDTH 4294967295\n";
         p.points = "POINTS 4294967295\n";
         p.data = "DATA binary\n";
       }),
       "huge_count.pcd: declared data is too large"},
      {"huge_count_ascii.pcd",
       header_with([](HeaderParts& p) { p.count = "COUNT 4294967295 1 1\n"; }) + "1 2 3\n",
       "huge_count_ascii.pcd: data truncated: header declares 2 points of 4294967297 values but "
       "only 6 bytes of ascii data follow"},
      {"negative_width.pcd", header_with([](HeaderParts& p) { p.width = "WIDTH -5\n"; }),
       "negative_width.pcd:7: negative WIDTH '-5'"},
      {"negative_count.pcd", header_with([](HeaderParts& p) { p.count = "COUNT 1 -1 1\n"; }),
       "negative_count.pcd:6: negative COUNT of field 'y' '-1'"},
      {"zero_count.pcd", header_with([](HeaderParts& p) { p.count = "COUNT 1 1 0\n"; }),
       "zero_count.pcd:6: COUNT of field 'z' is 0"},
      {"non_numeric_width.pcd", header_with([](HeaderParts& p) { p.width = "WIDTH 12abc\n"; }),
       "non_numeric_width.pcd:7: WIDTH '12abc' is not a whole number"},
      {"two_widths.pcd", header_with([](HeaderParts& p) { p.width = "WIDTH 2 3\n"; }),
       "two_widths.pcd:7: WIDTH needs one value, not 2"},
      {"non_numeric_ascii.pcd", xyz_header(2, "ascii") + "1 2 3\n4 abc 6\n",
       "non_numeric_ascii.pcd: non-numeric value 'abc' at data line 2, column 2"},
      {"non_numeric_ascii_blank_lines.pcd", xyz_header(2, "ascii") + "1 2 3\n\n\n4 5 6,\n",
       "non-numeric value '6,' at data line 4, column 3"},
      {"out_of_range_ascii.pcd", header_with([](HeaderParts& p) {
                                   p.type = "TYPE F F U\n";
                                   p.size = "SIZE 4 4 1\n";
                                 }) + "1 2 255\n1 2 256\n",
       "out_of_range_ascii.pcd: value '256' is out of range for U1 field 'z' at data line 2, "
       "column 3"},
      {"negative_unsigned_ascii.pcd",
       header_with([](HeaderParts& p) { p.type = "TYPE F F U\n"; }) + "1 2 3\n1 2 -3\n",
       "value '-3' is out of range for U4 field 'z' at data line 2"},
      {"float_overflow_ascii.pcd", xyz_header(1, "ascii") + "1 1e39 3\n",
       "value '1e39' is out of range for F4 field 'y' at data line 1, column 2"},
      {"too_many_values.pcd", xyz_header(2, "ascii") + "1 2 3 4\n4 5 6\n",
       "too_many_values.pcd: data line 1 has 4 values but the fields need 3"},
      {"too_few_values.pcd", xyz_header(2, "ascii") + "1 2 3\n40 50\n",
       "data line 2 has 2 values but the fields need 3"},
      {"extra_ascii_points.pcd", xyz_header(2, "ascii") + "1 2 3\n4 5 6\n7 8 9\n",
       "more data than the 2 points the header declares, at data line 3"},
      {"compressed_size_too_big.pcd", compressed_file(2, 4000000000u, 24, std::string(10, '\0')),
       "compressed_size_too_big.pcd: compressed size 4000000000 exceeds the file (only 10 bytes "
       "follow the size fields)"},
      {"uncompressed_size_wrong.pcd", compressed_file(2, 4, 5, std::string(4, '\0')),
       "uncompressed_size_wrong.pcd: uncompressed size 5 does not match the header: 2 points of "
       "12 bytes need 24"},
      {"impossible_ratio.pcd", compressed_file(100000, 10, 1200000, std::string(10, '\x1f')),
       "uncompressed size 1200000 is impossible for 10 bytes of LZF data"},
      {"garbage_lzf.pcd", compressed_file(2, 16, 24, std::string(16, '\xff')),
       "garbage_lzf.pcd: corrupt LZF data"},
      {"short_lzf.pcd",
       compressed_file(2, 7, 24,
                       std::string("\x05"
                                   "abcdef",
                                   7)),
       "short_lzf.pcd: LZF data decompresses to 6 bytes, not 24"},
      {"missing_size_fields.pcd", xyz_header(2, "binary_compressed") + "abc",
       "needs 8 bytes of sizes but only 3 bytes follow the header"},
      {"unknown_encoding.pcd", header_with([](HeaderParts& p) { p.data = "DATA zip\n"; }),
       "unknown_encoding.pcd:11: unknown DATA encoding 'zip'"},
      {"unknown_keyword.pcd", header_with([](HeaderParts& p) { p.viewpoint = "COLOR red\n"; }),
       "unknown_keyword.pcd:10: unknown header keyword 'COLOR'"},
      {"duplicate_keyword.pcd", header_with([](HeaderParts& p) { p.height = "WIDTH 2\n"; }),
       "duplicate_keyword.pcd:8: duplicate WIDTH line (first on line 7)"},
      {"duplicate_field.pcd", header_with([](HeaderParts& p) { p.fields = "FIELDS x y x\n"; }),
       "duplicate_field.pcd:3: duplicate field name 'x'"},
      {"no_field_names.pcd", header_with([](HeaderParts& p) { p.fields = "FIELDS\n"; }),
       "no_field_names.pcd:3: FIELDS has no names"},
      {"bad_viewpoint.pcd",
       header_with([](HeaderParts& p) { p.viewpoint = "VIEWPOINT 0 0 0 1 0 0\n"; }),
       "bad_viewpoint.pcd:10: VIEWPOINT has 6 values instead of 7"},
      {"nan_viewpoint.pcd",
       header_with([](HeaderParts& p) { p.viewpoint = "VIEWPOINT 0 0 nan 1 0 0 0\n"; }),
       "nan_viewpoint.pcd:10: VIEWPOINT value 'nan' is not a finite number"},
      {"missing_fields.pcd", header_with([](HeaderParts& p) { p.fields = ""; }),
       "missing_fields.pcd:10: missing FIELDS line"},
      {"missing_type.pcd", header_with([](HeaderParts& p) { p.type = ""; }),
       "missing_type.pcd:10: missing TYPE line"},
      {"missing_width.pcd", header_with([](HeaderParts& p) { p.width = ""; }),
       "missing_width.pcd:10: missing WIDTH line"},
      {"control_chars.pcd",
       std::string("FIELDS x\x01y\n", 11) + "SIZE 4\nTYPE F\nWIDTH 0\n"
                                            "DATA ascii\n",
       "control_chars.pcd:1: field name 'x\\x01y' contains control characters"},
      {"binary_garbage.pcd", std::string("\x89PNG\r\n\x1a\n\0\0\0\rIHDR", 16),
       "binary_garbage.pcd:1: unknown header keyword '\\x89PNG'"},
  };
  return cases;
}

void PrintTo(const BrokenCase& broken, std::ostream* out) {
  *out << broken.name;
}

class BrokenFile : public ::testing::TestWithParam<BrokenCase> {};

TEST_P(BrokenFile, ThrowsFileErrorWithFileNameAndSpecificPhrase) {
  const BrokenCase& broken = GetParam();
  TempDir dir;
  const fs::path path = dir / broken.name;
  write_bytes(path, broken.contents);
  const std::string message = read_error(path);
  EXPECT_THAT(message, HasSubstr(path.string())) << message;
  EXPECT_THAT(message, HasSubstr(broken.phrase));
  EXPECT_THAT(message, Not(HasSubstr("\n")));
}

INSTANTIATE_TEST_SUITE_P(Corpus, BrokenFile, ::testing::ValuesIn(broken_cases()),
                         [](const auto& param_info) {
                           std::string name =
                               param_info.param.name.substr(0, param_info.param.name.size() - 4);
                           std::replace(name.begin(), name.end(), '.', '_');
                           return name;
                         });

TEST(BrokenFiles, PathsThatAreNotFiles) {
  TempDir dir;
  EXPECT_THAT(read_error(dir / "missing.pcd"), HasSubstr("missing.pcd: cannot open: "));
  EXPECT_THAT(read_error(dir.path()), HasSubstr(": is a directory, not a PCD file"));
}

TEST(BrokenFiles, HeaderLineNumberIsAvailable) {
  TempDir dir;
  write_bytes(dir / "line.pcd", header_with([](HeaderParts& p) { p.type = "TYPE F F X\n"; }));
  try {
    read_pcd(dir / "line.pcd");
    ADD_FAILURE() << "no error";
  } catch (const FileError& error) {
    EXPECT_EQ(error.line(), 5u);
    EXPECT_EQ(error.path(), dir / "line.pcd");
  }
}

// PCL pads binary_compressed files with zeros, so bytes after the declared data are ignored.
TEST(BinarySyntax, BytesAfterTheDataAreIgnored) {
  const PcdCloud cloud = mixed_cloud(4, 2, 5);
  TempDir dir;
  for (const PcdEncoding encoding : {PcdEncoding::kBinary, PcdEncoding::kBinaryCompressed}) {
    write_pcd(dir / "padded.pcd", cloud, encoding);
    write_bytes(dir / "padded.pcd", read_bytes(dir / "padded.pcd") + std::string(4096, '\0'));
    EXPECT_TRUE(same_cloud(cloud, read_pcd(dir / "padded.pcd"))) << encoding_name(encoding);
  }
}

// Every truncation and many random corruptions of valid files: reading must either succeed or
// throw FileError; anything else (another exception, a crash, a sanitizer report) fails.
TEST(BrokenFiles, TruncationsAndCorruptionsNeverEscapeAsAnythingButFileError) {
  TempDir dir;
  const PcdCloud cloud = mixed_cloud(5, 3, 9);
  std::mt19937 rng(1234);
  std::size_t failures = 0;
  std::size_t reads = 0;
  const auto try_read = [&](const std::string& bytes) {
    const fs::path path = dir / "fuzz.pcd";
    write_bytes(path, bytes);
    ++reads;
    try {
      read_pcd(path);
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
  for (const PcdEncoding encoding : kEncodings) {
    write_pcd(dir / "valid.pcd", cloud, encoding);
    const std::string valid = read_bytes(dir / "valid.pcd");
    for (std::size_t length = 0; length < valid.size(); ++length) {
      try_read(valid.substr(0, length));
    }
    for (int round = 0; round < 2000; ++round) {
      std::string corrupt = valid;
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
