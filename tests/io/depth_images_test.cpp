// Tests of depth-image sequences: the real grabber sequence against PCL's own clouds of it, image
// round trips, the intrinsics XML, sequence listing, and broken images and XML files.
#include "sensorclouds/io/depth_images.hpp"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <tiffio.h>

#include <array>
#include <bit>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <random>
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

fs::path grabber_dir() {
  return testing::shared_pcl_dir() / "grabber_sequences";
}

DepthImage16 random_depth(std::uint32_t width, std::uint32_t height, std::uint32_t seed) {
  std::mt19937 rng(seed);
  DepthImage16 image{width, height, std::vector<std::uint16_t>(std::size_t{width} * height)};
  for (std::size_t i = 0; i < image.depth.size(); ++i) {
    image.depth[i] = i % 7 == 0 ? 0 : i % 11 == 0 ? 65535 : static_cast<std::uint16_t>(rng());
  }
  return image;
}

// ---------------------------------------------------------------------------------------------
// The real sequence: depth TIFFs, intrinsics XML and PCL's clouds of the same frames

TEST(GrabberSequence, ListsThreeFramesInTimeOrderWithAllTheirFiles) {
  const std::vector<SequenceFrame> frames = list_sequence_frames(grabber_dir());
  ASSERT_EQ(frames.size(), 3u);
  EXPECT_EQ(frames[0].name, "frame_20121214T142255.814212");
  EXPECT_EQ(frames[1].name, "frame_20121214T142256.068683");
  EXPECT_EQ(frames[2].name, "frame_20121214T142256.332395");
  // 2012-12-14 14:22:55.814212 UTC, from the standard library's calendar.
  using namespace std::chrono;
  const auto day = sys_days{year{2012} / December / 14};
  const double expected = static_cast<double>(day.time_since_epoch().count()) * 86400.0 +
                          14 * 3600 + 22 * 60 + 55 + 0.814212;
  ASSERT_TRUE(frames[0].stamp_s.has_value());
  EXPECT_DOUBLE_EQ(*frames[0].stamp_s, expected);
  EXPECT_NEAR(*frames[1].stamp_s - *frames[0].stamp_s, 0.254471, 1e-6);
  for (const SequenceFrame& frame : frames) {
    EXPECT_EQ(frame.depth, grabber_dir() / "tiff" / (frame.name + "_depth.tiff"));
    EXPECT_EQ(frame.rgb, grabber_dir() / "tiff" / (frame.name + "_rgb.tiff"));
    EXPECT_EQ(frame.intrinsics, grabber_dir() / "pclzf" / (frame.name + ".xml"));
    EXPECT_EQ(frame.cloud, grabber_dir() / "pcd" / (frame.name + ".pcd"));
  }
}

TEST(GrabberSequence, IntrinsicsAreTheDocumentedOnes) {
  for (const SequenceFrame& frame : list_sequence_frames(grabber_dir())) {
    const PinholeIntrinsics depth = read_intrinsics_xml(frame.intrinsics);
    EXPECT_EQ(depth, (PinholeIntrinsics{0, 0, 525, 525, 320, 240, 0.001}));
    const PinholeIntrinsics rgb = read_intrinsics_xml(frame.intrinsics, IntrinsicsSection::kRgb);
    EXPECT_EQ(rgb, (PinholeIntrinsics{0, 0, 525, 525, 320, 240, 0.001}));  // default scale
  }
}

// How PCL's clouds of this sequence relate to its depth TIFFs, as measured here:
//  - same pixel order: PCD point i is pixel (i % 640, i / 640), row-major, top row first;
//  - a pixel is NaN in x, y and z exactly where the depth is 0;
//  - z is float(d) * 0.001f bit for bit (PCL computes in float), and x, y follow the pinhole
//    model in camera frame (x right, y down) to within float rounding;
//  - VIEWPOINT 0 0 0 0 1 0 0 (180 degrees about x) is metadata only: the points are not rotated
//    by it (rows above the principal point have y < 0).
TEST(GrabberSequence, BackProjectedDepthMatchesPclCloudsWithinOneMillimetre) {
  const std::vector<SequenceFrame> frames = list_sequence_frames(grabber_dir());
  ASSERT_EQ(frames.size(), 3u);
  for (const SequenceFrame& frame : frames) {
    SCOPED_TRACE(frame.name);
    const DepthImage16 depth = read_depth_image(frame.depth);
    ASSERT_EQ(depth.width, 640u);
    ASSERT_EQ(depth.height, 480u);
    const OrganizedXyz xyz = back_project(depth, read_intrinsics_xml(frame.intrinsics));
    const PcdCloud pcd = read_pcd(frame.cloud);
    ASSERT_EQ(pcd.width(), 640u);
    ASSERT_EQ(pcd.height(), 480u);
    EXPECT_EQ(pcd.viewpoint(), (PcdCloud::Viewpoint{0, 0, 0, 0, 1, 0, 0}));
    const XyzColumns ref = pcd.xyz();
    std::size_t finite = 0, nan_mismatches = 0, z_bit_exact = 0, wrong_side = 0;
    double max_error_m = 0;
    for (std::uint32_t v = 0; v < 480; ++v) {
      for (std::uint32_t u = 0; u < 640; ++u) {
        const std::size_t i = std::size_t{v} * 640 + u;
        const bool valid = depth.at(u, v) != 0;
        const bool ref_nan = std::isnan(ref.x[i]) && std::isnan(ref.y[i]) && std::isnan(ref.z[i]);
        const bool ref_finite =
            std::isfinite(ref.x[i]) && std::isfinite(ref.y[i]) && std::isfinite(ref.z[i]);
        const bool ours_nan = std::isnan(xyz.x[i]) && std::isnan(xyz.y[i]) && std::isnan(xyz.z[i]);
        if (valid != ref_finite || !valid != ref_nan || !valid != ours_nan) {
          ++nan_mismatches;
          continue;
        }
        if (!valid) {
          continue;
        }
        ++finite;
        max_error_m = std::max({max_error_m, std::fabs(double(xyz.x[i]) - ref.x[i]),
                                std::fabs(double(xyz.y[i]) - ref.y[i]),
                                std::fabs(double(xyz.z[i]) - ref.z[i])});
        z_bit_exact += ref.z[i] == static_cast<float>(depth.at(u, v)) * 0.001f ? 1 : 0;
        wrong_side += (v < 240 && ref.y[i] >= 0) || (u < 320 && ref.x[i] >= 0) ? 1 : 0;
      }
    }
    EXPECT_EQ(nan_mismatches, 0u);
    EXPECT_GT(finite, 260000u);
    EXPECT_LE(max_error_m, 1e-3);
    EXPECT_LE(max_error_m, 2e-6);  // in fact: float rounding only
    EXPECT_EQ(z_bit_exact, finite);
    EXPECT_EQ(wrong_side, 0u);
    char max_error[32];
    std::snprintf(max_error, sizeof(max_error), "%.3g", max_error_m);
    RecordProperty("max_error_m", max_error);
    // The organized PCD form of the back-projection has PCL's shape.
    const PcdCloud ours = xyz.to_pcd();
    EXPECT_EQ(ours.width(), 640u);
    EXPECT_EQ(ours.height(), 480u);
  }
}

TEST(GrabberSequence, RgbTiffsAreThePclCloudColours) {
  for (const SequenceFrame& frame : list_sequence_frames(grabber_dir())) {
    SCOPED_TRACE(frame.name);
    const RgbImage8 rgb = read_rgb_image(frame.rgb);
    ASSERT_EQ(rgb.width, 640u);
    ASSERT_EQ(rgb.height, 480u);
    const PcdCloud pcd = read_pcd(frame.cloud);
    const auto rgba = pcd.column<std::uint32_t>("rgba");  // PCL packs a r g b, high to low
    std::size_t mismatches = 0;
    for (std::size_t i = 0; i < rgba.size(); ++i) {
      const bool same = ((rgba[i] >> 16) & 0xffu) == rgb.rgb[3 * i] &&
                        ((rgba[i] >> 8) & 0xffu) == rgb.rgb[3 * i + 1] &&
                        (rgba[i] & 0xffu) == rgb.rgb[3 * i + 2];
      mismatches += same ? 0 : 1;
    }
    EXPECT_EQ(mismatches, 0u);
  }
}

// ---------------------------------------------------------------------------------------------
// Round trips and the writers' output

TEST(DepthImages, PngAndTiffRoundTripsAreLossless) {
  TempDir dir;
  for (const auto& [width, height] :
       {std::pair<std::uint32_t, std::uint32_t>{1, 1}, {7, 3}, {640, 480}, {3, 1000}}) {
    const DepthImage16 image = random_depth(width, height, width * 31 + height);
    write_depth_png(dir / "d.png", image);
    write_depth_tiff(dir / "d.tiff", image);
    EXPECT_EQ(read_depth_image(dir / "d.png"), image) << width << "x" << height;
    EXPECT_EQ(read_depth_image(dir / "d.tiff"), image) << width << "x" << height;
  }
}

TEST(DepthImages, TheShippedTiffSurvivesPngAndTiffRewrites) {
  const DepthImage16 original = read_depth_image(list_sequence_frames(grabber_dir()).front().depth);
  TempDir dir;
  write_depth_png(dir / "d.png", original);
  write_depth_tiff(dir / "d.tif", original);
  EXPECT_EQ(read_depth_image(dir / "d.png"), original);
  EXPECT_EQ(read_depth_image(dir / "d.tif"), original);
}

std::uint32_t big_endian_u32(const std::string& bytes, std::size_t at) {
  return (std::uint32_t{static_cast<unsigned char>(bytes[at])} << 24) |
         (std::uint32_t{static_cast<unsigned char>(bytes[at + 1])} << 16) |
         (std::uint32_t{static_cast<unsigned char>(bytes[at + 2])} << 8) |
         std::uint32_t{static_cast<unsigned char>(bytes[at + 3])};
}

TEST(DepthImages, PngIsSixteenBitGreyAndTiffIsUncompressedLittleEndian) {
  TempDir dir;
  const DepthImage16 image = random_depth(5, 4, 2);
  write_depth_png(dir / "d.png", image);
  const std::string png = read_bytes(dir / "d.png");
  ASSERT_GE(png.size(), 33u);
  EXPECT_EQ(png.substr(12, 4), "IHDR");
  EXPECT_EQ(big_endian_u32(png, 16), 5u);
  EXPECT_EQ(big_endian_u32(png, 20), 4u);
  EXPECT_EQ(png[24], 16);  // bit depth
  EXPECT_EQ(png[25], 0);   // colour type grey
  write_depth_tiff(dir / "d.tiff", image);
  const std::string tiff = read_bytes(dir / "d.tiff");
  EXPECT_EQ(tiff.substr(0, 4), std::string("II*\0", 4));
  // Uncompressed: the pixels appear verbatim, little-endian, somewhere in the file.
  std::string pixels(image.depth.size() * 2, '\0');
  for (std::size_t i = 0; i < image.depth.size(); ++i) {
    pixels[2 * i] = static_cast<char>(image.depth[i] & 0xff);
    pixels[2 * i + 1] = static_cast<char>(image.depth[i] >> 8);
  }
  EXPECT_NE(tiff.find(pixels), std::string::npos);
}

TEST(DepthImages, WritersRejectInconsistentImagesAndUnwritablePaths) {
  TempDir dir;
  DepthImage16 bad{4, 4, std::vector<std::uint16_t>(15)};
  EXPECT_THROW(write_depth_png(dir / "x.png", bad), std::invalid_argument);
  EXPECT_THROW(write_depth_tiff(dir / "x.tiff", bad), std::invalid_argument);
  EXPECT_THROW(write_depth_png(dir / "x.png", DepthImage16{}), std::invalid_argument);
  const DepthImage16 good = random_depth(2, 2, 1);
  EXPECT_THAT(error_of([&] { write_depth_png(dir / "no" / "x.png", good); }),
              HasSubstr("x.png: cannot open for writing"));
  EXPECT_THAT(error_of([&] { write_depth_tiff(dir / "no" / "x.tiff", good); }),
              HasSubstr("x.tiff: cannot open for writing"));
}

// libtiff's own writer, with the layouts and codecs other programs use: tiles, big-endian files,
// LZW, deflate, PackBits.
void write_tiff_variant(const fs::path& path, const DepthImage16& image, bool tiled,
                        bool big_endian, std::uint16_t compression) {
  TIFF* tiff = TIFFOpen(path.c_str(), big_endian ? "wb" : "wl");
  ASSERT_NE(tiff, nullptr);
  TIFFSetField(tiff, TIFFTAG_IMAGEWIDTH, image.width);
  TIFFSetField(tiff, TIFFTAG_IMAGELENGTH, image.height);
  TIFFSetField(tiff, TIFFTAG_BITSPERSAMPLE, 16);
  TIFFSetField(tiff, TIFFTAG_SAMPLESPERPIXEL, 1);
  TIFFSetField(tiff, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
  TIFFSetField(tiff, TIFFTAG_COMPRESSION, compression);
  if (tiled) {
    constexpr std::uint32_t kTile = 16;
    TIFFSetField(tiff, TIFFTAG_TILEWIDTH, kTile);
    TIFFSetField(tiff, TIFFTAG_TILELENGTH, kTile);
    std::vector<std::uint16_t> tile(kTile * kTile);
    for (std::uint32_t y = 0; y < image.height; y += kTile) {
      for (std::uint32_t x = 0; x < image.width; x += kTile) {
        std::fill(tile.begin(), tile.end(), std::uint16_t{0});
        for (std::uint32_t r = 0; r < kTile && y + r < image.height; ++r) {
          for (std::uint32_t c = 0; c < kTile && x + c < image.width; ++c) {
            tile[r * kTile + c] = image.at(x + c, y + r);
          }
        }
        ASSERT_GE(TIFFWriteTile(tiff, tile.data(), x, y, 0, 0), 0);
      }
    }
  } else {
    TIFFSetField(tiff, TIFFTAG_ROWSPERSTRIP, 5);
    std::vector<std::uint16_t> row(image.width);
    for (std::uint32_t v = 0; v < image.height; ++v) {
      std::copy_n(image.depth.begin() + std::size_t{v} * image.width, image.width, row.begin());
      ASSERT_EQ(TIFFWriteScanline(tiff, row.data(), v, 0), 1);
    }
  }
  TIFFClose(tiff);
}

TEST(DepthImages, TiffTilesBigEndianAndCodecsDecodeToTheSamePixels) {
  TempDir dir;
  const DepthImage16 image = random_depth(37, 21, 12);
  for (const bool tiled : {false, true}) {
    for (const bool big_endian : {false, true}) {
      for (const std::uint16_t compression :
           std::array<std::uint16_t, 4>{COMPRESSION_NONE, COMPRESSION_LZW,
                                        COMPRESSION_ADOBE_DEFLATE, COMPRESSION_PACKBITS}) {
        SCOPED_TRACE(::testing::Message() << "tiled " << tiled << " big endian " << big_endian
                                          << " compression " << compression);
        write_tiff_variant(dir / "v.tiff", image, tiled, big_endian, compression);
        EXPECT_EQ(read_depth_image(dir / "v.tiff"), image);
      }
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Back-projection

TEST(BackProject, PinholeModelOnASmallImage) {
  DepthImage16 image{4, 3, {0, 1000, 2000, 3000, 1500, 1500, 1500, 1500, 65535, 1, 2, 0}};
  const PinholeIntrinsics intrinsics{0, 0, 2.0, 4.0, 1.0, 1.0, 0.001};
  const OrganizedXyz xyz = back_project(image, intrinsics);
  ASSERT_EQ(xyz.x.size(), 12u);
  EXPECT_TRUE(std::isnan(xyz.x[0]) && std::isnan(xyz.y[0]) && std::isnan(xyz.z[0]));
  EXPECT_TRUE(std::isnan(xyz.z[11]));
  // Pixel (1, 0), 1 m: x = (1 - 1) * 1 / 2 = 0, y = (0 - 1) * 1 / 4 = -0.25.
  EXPECT_EQ(xyz.x[1], 0.0f);
  EXPECT_EQ(xyz.y[1], -0.25f);
  EXPECT_EQ(xyz.z[1], 1.0f);
  // Pixel (3, 0), 3 m: x = 2 * 3 / 2 = 3, y = -3 / 4.
  EXPECT_EQ(xyz.x[3], 3.0f);
  EXPECT_EQ(xyz.y[3], -0.75f);
  // Pixel (0, 1), 1.5 m: x = -1.5 / 2, y = 0.
  EXPECT_EQ(xyz.x[4], -0.75f);
  EXPECT_EQ(xyz.y[4], 0.0f);
  EXPECT_EQ(xyz.z[8], static_cast<float>(65.535));
  EXPECT_EQ(xyz.y[8], static_cast<float>(65.535 / 4));
}

TEST(BackProject, RejectsIntrinsicsOfAnotherSizeAndBadValues) {
  const DepthImage16 image = random_depth(4, 3, 1);
  EXPECT_THROW(back_project(image, PinholeIntrinsics{5, 3, 1, 1, 0, 0, 0.001}),
               std::invalid_argument);
  EXPECT_NO_THROW(back_project(image, PinholeIntrinsics{4, 3, 1, 1, 0, 0, 0.001}));
  EXPECT_THROW(back_project(image, PinholeIntrinsics{0, 0, 0, 1, 0, 0, 0.001}),
               std::invalid_argument);
  EXPECT_THROW(back_project(image, PinholeIntrinsics{0, 0, 1, 1, 0, 0, -1}), std::invalid_argument);
  EXPECT_THROW(back_project(DepthImage16{2, 2, {1, 2, 3}}, PinholeIntrinsics{0, 0, 1, 1, 0, 0}),
               std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// Sequence folders

TEST(SequenceFolders, FlatFolderWithPngsAndMissingCompanions) {
  TempDir dir;
  const DepthImage16 image = random_depth(2, 2, 3);
  write_depth_png(dir / "frame_20240101T000001_depth.png", image);
  write_depth_png(dir / "frame_20231231T235959.5_depth.png", image);
  write_depth_png(dir / "b_depth.png", image);
  write_depth_png(dir / "a_depth.png", image);
  write_bytes(dir / "frame_20240101T000001.xml", "");
  write_bytes(dir / "notes_depth.txt", "not an image");
  const std::vector<SequenceFrame> frames = list_sequence_frames(dir.path());
  ASSERT_EQ(frames.size(), 4u);
  EXPECT_EQ(frames[0].name, "frame_20231231T235959.5");
  EXPECT_EQ(frames[1].name, "frame_20240101T000001");
  EXPECT_EQ(frames[2].name, "a");
  EXPECT_EQ(frames[3].name, "b");
  EXPECT_NEAR(*frames[1].stamp_s - *frames[0].stamp_s, 1.5, 1e-6);
  EXPECT_FALSE(frames[2].stamp_s.has_value());
  EXPECT_EQ(frames[1].intrinsics, dir / "frame_20240101T000001.xml");
  EXPECT_TRUE(frames[0].intrinsics.empty());
  EXPECT_TRUE(frames[0].rgb.empty());
  EXPECT_TRUE(frames[0].cloud.empty());
}

TEST(SequenceFolders, InvalidDatesAreNotStamps) {
  TempDir dir;
  const DepthImage16 image = random_depth(1, 1, 3);
  write_depth_png(dir / "x_20241301T000000_depth.png", image);  // month 13
  write_depth_png(dir / "y_20240230T000000_depth.png", image);  // 30 February
  for (const SequenceFrame& frame : list_sequence_frames(dir.path())) {
    EXPECT_FALSE(frame.stamp_s.has_value()) << frame.name;
  }
}

TEST(SequenceFolders, NotAFolderIsAFileError) {
  TempDir dir;
  EXPECT_THAT(error_of([&] { list_sequence_frames(dir / "missing"); }),
              HasSubstr("missing: cannot open: "));
  write_bytes(dir / "file", "x");
  EXPECT_THAT(error_of([&] { list_sequence_frames(dir / "file"); }),
              HasSubstr("file: is not a folder"));
}

// ---------------------------------------------------------------------------------------------
// Intrinsics XML

TEST(IntrinsicsXml, CommentsAttributesWrappersAndSizes) {
  TempDir dir;
  write_bytes(dir / "cam.xml",
              "<?xml version=\"1.0\"?>\n"
              "<!-- a <depth> in a comment is not a section -->\n"
              "<camera model=\"x>y\">\n"
              "  <depth unit='m'>\n"
              "    <focal_length_x> 580.5 </focal_length_x>\n"
              "    <focal_length_y>581.25</focal_length_y>\n"
              "    <principal_point_x>-1e-3</principal_point_x>\n"
              "    <principal_point_y>239.5</principal_point_y>\n"
              "    <z_multiplication_factor>0.0001</z_multiplication_factor>\n"
              "    <width>320</width><height>240</height>\n"
              "    <note/>\n"
              "  </depth>\n"
              "</camera>\n");
  EXPECT_EQ(read_intrinsics_xml(dir / "cam.xml"),
            (PinholeIntrinsics{320, 240, 580.5, 581.25, -1e-3, 239.5, 0.0001}));
}

struct BrokenXml {
  std::string name;
  std::string contents;
  std::string phrase;
};

void PrintTo(const BrokenXml& broken, std::ostream* out) {
  *out << broken.name;
}

std::string depth_section(const std::string& fx, const std::string& extra = "") {
  return "<depth>\n<focal_length_x>" + fx +
         "</focal_length_x>\n<focal_length_y>525</focal_length_y>\n"
         "<principal_point_x>320</principal_point_x>\n<principal_point_y>240</"
         "principal_point_y>\n" +
         extra + "</depth>\n";
}

std::vector<BrokenXml> broken_xml() {
  return {
      {"empty", "", "empty.xml: no <depth> section"},
      {"rgb_only", "<rgb><focal_length_x>1</focal_length_x></rgb>\n",
       "rgb_only.xml: no <depth> section"},
      {"missing_fx", "<depth>\n<focal_length_y>525</focal_length_y>\n</depth>\n",
       "missing_fx.xml:1: <depth> has no <focal_length_x>"},
      {"non_numeric", depth_section("abc"),
       "non_numeric.xml:2: <focal_length_x> value 'abc' is not a finite number"},
      {"nan", depth_section("nan"), "nan.xml:2: <focal_length_x> value 'nan' is not a finite"},
      {"negative_fx", depth_section("-525"),
       "negative_fx.xml:2: <focal_length_x> must be positive, not '-525'"},
      {"zero_scale", depth_section("525", "<z_multiplication_factor>0</z_multiplication_factor>\n"),
       "zero_scale.xml:6: <z_multiplication_factor> must be positive"},
      {"duplicate", depth_section("525", "<focal_length_x>1</focal_length_x>\n"),
       "duplicate.xml:6: duplicate <focal_length_x> in <depth> (first on line 2)"},
      {"two_depths", depth_section("525") + depth_section("525"),
       "two_depths.xml:7: duplicate <depth> section (first on line 1)"},
      {"only_width", depth_section("525", "<width>640</width>\n"),
       "only_width.xml:1: <depth> states only one of <width> and <height>"},
      {"bad_width", depth_section("525", "<width>-640</width>\n<height>480</height>\n"),
       "bad_width.xml:6: <width> value '-640' is not a positive 32-bit whole number"},
      {"mismatched", "<depth>\n<focal_length_x>525</focal_length_y>\n</depth>\n",
       "mismatched.xml:2: closing tag </focal_length_y> does not match <focal_length_x> opened on "
       "line 2"},
      {"unclosed", "<depth>\n<focal_length_x>525</focal_length_x>\n",
       "unclosed.xml:1: element <depth> is never closed"},
      {"stray_close", "</depth>\n", "stray_close.xml:1: closing tag </depth> without an open"},
      {"text_outside", "525\n<depth></depth>\n", "text_outside.xml:1: text '525' outside any"},
      {"unterminated_comment", "<!-- \n\n", "unterminated_comment.xml:1: unterminated comment"},
      {"unterminated_tag", "<depth\n", "unterminated_tag.xml:1: unterminated tag"},
      {"binary", std::string("\x89PNG\r\n\x1a\n\0", 9),
       "binary.xml:1: text '\\x89PNG\\x0d\\x0a\\x1a\\x0a\\x00' outside any element"},
  };
}

class BrokenIntrinsics : public ::testing::TestWithParam<BrokenXml> {};

TEST_P(BrokenIntrinsics, ThrowsFileErrorWithLineAndPhrase) {
  TempDir dir;
  const fs::path path = dir / (GetParam().name + ".xml");
  write_bytes(path, GetParam().contents);
  const std::string message = error_of([&] { read_intrinsics_xml(path); });
  EXPECT_THAT(message, HasSubstr(path.string()));
  EXPECT_THAT(message, HasSubstr(GetParam().phrase));
  EXPECT_THAT(message, Not(HasSubstr("\n")));
}

INSTANTIATE_TEST_SUITE_P(Corpus, BrokenIntrinsics, ::testing::ValuesIn(broken_xml()),
                         [](const auto& param_info) { return param_info.param.name; });

// ---------------------------------------------------------------------------------------------
// Broken images

// CRC-32 of PNG chunks (ISO 3309), bit by bit.
std::uint32_t crc32(std::string_view bytes) {
  std::uint32_t crc = 0xffffffffu;
  for (const char c : bytes) {
    crc ^= static_cast<unsigned char>(c);
    for (int k = 0; k < 8; ++k) {
      crc = (crc >> 1) ^ (0xedb88320u & (0u - (crc & 1u)));
    }
  }
  return ~crc;
}

void put_big_endian_u32(std::string& bytes, std::size_t at, std::uint32_t value) {
  for (int i = 0; i < 4; ++i) {
    bytes[at + i] = static_cast<char>((value >> (24 - 8 * i)) & 0xffu);
  }
}

// A valid PNG with its IHDR edited (and its CRC fixed, so libpng reads the header).
std::string png_with_header(std::uint32_t width, std::uint32_t height, char bit_depth,
                            char color_type) {
  TempDir dir;
  write_depth_png(dir / "d.png", random_depth(4, 4, 5));
  std::string png = read_bytes(dir / "d.png");
  put_big_endian_u32(png, 16, width);
  put_big_endian_u32(png, 20, height);
  png[24] = bit_depth;
  png[25] = color_type;
  put_big_endian_u32(png, 29, crc32(std::string_view(png).substr(12, 17)));
  return png;
}

// A valid uncompressed little-endian TIFF with tag `tag`'s value in the first IFD replaced.
std::string tiff_with_tag(std::uint16_t tag, std::uint32_t value) {
  TempDir dir;
  write_depth_tiff(dir / "d.tiff", random_depth(4, 4, 5));
  std::string tiff = read_bytes(dir / "d.tiff");
  const auto u16_at = [&](std::size_t at) {
    return static_cast<std::uint16_t>(static_cast<unsigned char>(tiff[at]) |
                                      (static_cast<unsigned char>(tiff[at + 1]) << 8));
  };
  std::uint32_t ifd = 0;
  std::memcpy(&ifd, tiff.data() + 4, 4);  // little-endian file on a little-endian host
  const std::uint16_t entries = u16_at(ifd);
  for (std::uint16_t e = 0; e < entries; ++e) {
    const std::size_t entry = ifd + 2 + 12 * std::size_t{e};
    if (u16_at(entry) == tag) {
      const std::uint16_t type = u16_at(entry + 2);
      if (type == 3 && value <= 0xffff) {  // SHORT
        tiff[entry + 8] = static_cast<char>(value & 0xff);
        tiff[entry + 9] = static_cast<char>((value >> 8) & 0xff);
      } else {
        tiff[entry + 2] = 4;  // LONG, which every size tag may be
        tiff[entry + 3] = 0;
        std::memcpy(tiff.data() + entry + 8, &value, 4);
      }
    }
  }
  return tiff;
}

struct BrokenImage {
  std::string name;
  std::string contents;
  std::string phrase;
  bool rgb = false;  // read with read_rgb_image instead of read_depth_image
};

void PrintTo(const BrokenImage& broken, std::ostream* out) {
  *out << broken.name;
}

std::vector<BrokenImage> broken_images() {
  const std::string shipped_depth =
      read_bytes(grabber_dir() / "tiff" / "frame_20121214T142255.814212_depth.tiff");
  const std::string shipped_rgb =
      read_bytes(grabber_dir() / "tiff" / "frame_20121214T142255.814212_rgb.tiff");
  TempDir dir;
  write_depth_png(dir / "d.png", random_depth(64, 64, 8));
  const std::string png = read_bytes(dir / "d.png");
  std::string bad_crc = png;
  bad_crc[20] = '\x7f';
  return {
      {"empty.tiff", "", "empty.tiff: empty file"},
      {"text.png", "hello", "text.png: neither a TIFF nor a PNG file (unknown signature)"},
      {"header_only.tiff", std::string("II*\0", 4), "header_only.tiff: not a readable TIFF"},
      {"truncated_ifd.tiff", shipped_depth.substr(0, 1000),
       "truncated_ifd.tiff: not a readable TIFF"},
      {"truncated_strips.tiff", tiff_with_tag(273, 1u << 30),
       "truncated_strips.tiff: cannot decode TIFF strip 0"},
      {"rgb_as_depth.tiff", shipped_rgb,
       "rgb_as_depth.tiff: TIFF has 3 sample(s) of 8-bit unsigned values per pixel, not a 16-bit "
       "single-channel depth image"},
      {"depth_as_rgb.tiff", shipped_depth,
       "depth_as_rgb.tiff: TIFF has 1 sample(s) of 16-bit unsigned values per pixel, not a 8-bit "
       "RGB image",
       true},
      {"eight_bit.tiff", tiff_with_tag(258, 8), "not a 16-bit single-channel depth image"},
      {"float_samples.tiff", tiff_with_tag(339, 3), "16-bit non-unsigned values per pixel"},
      {"huge_width.tiff", tiff_with_tag(256, 2000000000u),
       "huge_width.tiff: image of 2000000000 x 4 pixels exceeds the limit of 1073741824 pixels"},
      {"large_for_file.tiff", tiff_with_tag(257, 100000000u),
       "large_for_file.tiff: image of 4 x 100000000 pixels (800000000 bytes) cannot come from a "
       "file of"},
      {"zero_rows_per_strip.tiff", tiff_with_tag(278, 0), "zero_rows_per_strip.tiff:"},
      {"truncated.png", png.substr(0, png.size() / 2),
       "truncated.png: cannot decode the PNG image data: unexpected end of file"},
      {"signature_only.png", png.substr(0, 8), "signature_only.png: not a readable PNG"},
      {"bad_crc.png", bad_crc, "bad_crc.png: not a readable PNG: IHDR: CRC error"},
      {"eight_bit.png", png_with_header(64, 64, 8, 0),
       "eight_bit.png: PNG is 8-bit grey, not a 16-bit single-channel depth image"},
      {"rgba.png", png_with_header(64, 64, 16, 6), "PNG is 16-bit RGBA, not a 16-bit"},
      {"grey_as_rgb.png", png, "PNG is 16-bit grey, not a 8-bit RGB image", true},
      {"huge.png", png_with_header(100000, 100000, 16, 0),
       "huge.png: image of 100000 x 100000 pixels exceeds the limit"},
      {"large_for_file.png", png_with_header(20000, 20000, 16, 0),
       "large_for_file.png: image of 20000 x 20000 pixels (800000000 bytes) cannot come from a "
       "file of"},
  };
}

class BrokenImages : public ::testing::TestWithParam<BrokenImage> {};

TEST_P(BrokenImages, ThrowsFileErrorWithFileNameAndPhrase) {
  TempDir dir;
  const fs::path path = dir / GetParam().name;
  write_bytes(path, GetParam().contents);
  const std::string message = error_of([&] {
    if (GetParam().rgb) {
      read_rgb_image(path);
    } else {
      read_depth_image(path);
    }
  });
  EXPECT_THAT(message, HasSubstr(path.string()));
  EXPECT_THAT(message, HasSubstr(GetParam().phrase));
  EXPECT_THAT(message, Not(HasSubstr("\n")));
}

INSTANTIATE_TEST_SUITE_P(Corpus, BrokenImages, ::testing::ValuesIn(broken_images()),
                         [](const auto& param_info) {
                           std::string name = param_info.param.name;
                           for (char& c : name) {
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           }
                           return name;
                         });

TEST(BrokenImageFiles, PathsThatAreNotFiles) {
  TempDir dir;
  EXPECT_THAT(error_of([&] { read_depth_image(dir / "missing.png"); }),
              HasSubstr("missing.png: cannot open: "));
  EXPECT_THAT(error_of([&] { read_depth_image(dir.path()); }),
              HasSubstr(": is a directory, not an image"));
}

// Truncations and random corruptions of small TIFFs and PNGs (and some of the shipped TIFF):
// reading must succeed or throw a one-line FileError naming the file.
TEST(BrokenImageFiles, TruncationsAndCorruptionsNeverEscapeAsAnythingButFileError) {
  TempDir dir;
  std::mt19937 rng(99);
  const DepthImage16 image = random_depth(9, 7, 4);
  write_depth_png(dir / "v.png", image);
  write_depth_tiff(dir / "v.tiff", image);
  const std::string shipped =
      read_bytes(grabber_dir() / "tiff" / "frame_20121214T142256.068683_depth.tiff");
  const std::vector<std::string> valid = {read_bytes(dir / "v.png"), read_bytes(dir / "v.tiff"),
                                          shipped.substr(0, 4096)};
  std::size_t failures = 0, reads = 0;
  const fs::path path = dir / "fuzz.img";
  const auto try_read = [&](std::string_view bytes) {
    write_bytes(path, bytes);
    ++reads;
    try {
      read_depth_image(path);
    } catch (const FileError& error) {
      const std::string message = error.what();
      failures += message.find('\n') != std::string::npos ||
                          message.find(path.string()) == std::string::npos
                      ? 1
                      : 0;
    } catch (...) {
      ++failures;
    }
  };
  for (const std::string& file : valid) {
    for (std::size_t length = 0; length < file.size(); ++length) {
      try_read(std::string_view(file).substr(0, length));
    }
    for (int round = 0; round < 1500; ++round) {
      std::string corrupt = file;
      for (int e = 0; e < 1 + round % 4; ++e) {
        corrupt[rng() % corrupt.size()] = static_cast<char>(rng());
      }
      try_read(corrupt);
    }
  }
  // The shipped TIFF cut at 200 places throughout (its strips sit before its IFD).
  for (std::size_t k = 1; k < 200; ++k) {
    try_read(std::string_view(shipped).substr(0, shipped.size() * k / 200));
  }
  EXPECT_EQ(failures, 0u) << "of " << reads << " reads";
}

}  // namespace
}  // namespace sc::io
