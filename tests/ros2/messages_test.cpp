// ROS 2 messages on the wire. The golden bytes: a real lidar's PointCloud2 exactly as ROS 2
// sent it (../shared/data/ros2), and LaserScan, Image, CameraInfo, JointState and TFMessage
// serialized by Fast CDR (Fast DDS's serializer, the ROS 2 default middleware's) field by field
// from their message definitions. Each is decoded and re-encoded byte for byte; bad bytes and
// layouts get a clear error.
#include <fastcdr/Cdr.h>
#include <fastcdr/FastBuffer.h>
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "sensorclouds/ros2/cdr.hpp"
#include "sensorclouds/ros2/convert.hpp"
#include "sensorclouds/ros2/point_cloud2.hpp"
#include "tests/ros2/ros2_test_support.hpp"

namespace sc::ros2 {
namespace {

using ::testing::HasSubstr;

const std::filesystem::path kLidar =
    std::filesystem::path(SC_SHARED_DATA_DIR) / "ros2/lidar_pointcloud2.cdr";

template <class T>
T raw(const std::vector<std::byte>& b, std::size_t at) {
  T v;
  std::memcpy(&v, b.data() + at, sizeof(T));
  return v;
}

TEST(Ros2Cdr, TheRealLidarCloudDecodesAndReencodesByteForByte) {
  const std::vector<std::byte> wire = test::read_file_bytes(kLidar);
  ASSERT_EQ(wire.size(), 1664200u);
  Owned<PointCloud2> cloud;
  cloud.decode(wire);
  EXPECT_STREQ(cloud->header.frame_id, "lidar_link");
  EXPECT_EQ(cloud->header.stamp.sec, 1714506077);
  EXPECT_EQ(cloud->header.stamp.nanosec, 250967979u);
  EXPECT_EQ(cloud->height, 1u);
  EXPECT_EQ(cloud->width, 64000u);
  EXPECT_EQ(cloud->point_step, 26u);
  EXPECT_EQ(cloud->row_step, 1664000u);
  EXPECT_FALSE(cloud->is_dense);
  ASSERT_EQ(cloud->fields._length, 6u);
  EXPECT_STREQ(cloud->fields._buffer[5].name, "timestamp");
  EXPECT_EQ(cloud->fields._buffer[5].offset, 18u);
  EXPECT_EQ(cloud->fields._buffer[5].datatype, 8);
  EXPECT_EQ(encode(*cloud), wire);  // the trailing padding included
}

TEST(Ros2Cdr, TheRealLidarCloudBecomesAFrameFieldForField) {
  const std::vector<std::byte> wire = test::read_file_bytes(kLidar);
  Owned<PointCloud2> cloud;
  cloud.decode(wire);
  const CloudLayout layout = check_layout(*cloud);
  const std::vector<FieldDecl> fields = layout.frame_fields();
  ASSERT_EQ(fields.size(), 6u);
  EXPECT_EQ(fields[4].type, FieldType::u16);
  EXPECT_EQ(fields[5].type, FieldType::f64);
  OwnedFrame frame;
  to_frame(*cloud, layout, fields, frame);
  ASSERT_EQ(frame.count(), 64000u);
  EXPECT_EQ(frame.width, 64000u);
  EXPECT_DOUBLE_EQ(frame.stamp_s, 1714506077.250967979);
  // Against the bytes read by hand: the message's data starts where its length ends.
  const std::size_t data_at = wire.size() - 3 - 1 - 1664000;  // padding, is_dense, data
  ASSERT_EQ(raw<std::uint32_t>(wire, data_at - 4), 1664000u);
  const float* x = frame.column<float>("x");
  const float* z = frame.column<float>("z");
  const std::uint16_t* ring = frame.column<std::uint16_t>("ring");
  const double* t = frame.column<double>("timestamp");
  std::size_t finite = 0;
  for (std::size_t i = 0; i < 64000; ++i) {
    const std::size_t p = data_at + i * 26;
    ASSERT_EQ(std::memcmp(&x[i], wire.data() + p, 4), 0) << i;
    ASSERT_EQ(std::memcmp(&z[i], wire.data() + p + 8, 4), 0) << i;
    ASSERT_EQ(ring[i], raw<std::uint16_t>(wire, p + 16)) << i;
    ASSERT_EQ(t[i], raw<double>(wire, p + 18)) << i;
    const float y = frame.column<float>("y")[i];
    if (std::isfinite(x[i]) && std::isfinite(y) && std::isfinite(z[i]) &&
        !(x[i] == 0 && y == 0 && z[i] == 0))
      ++finite;
  }
  EXPECT_EQ(finite, 59422u);  // as the data's README counts them
}

// Fast CDR's encoding of a message, with ROS 2's encapsulation and padding.
template <class F>
std::vector<std::byte> fastcdr_bytes(F&& write) {
  std::vector<char> raw(1 << 16);
  eprosima::fastcdr::FastBuffer buffer(raw.data(), raw.size());
  eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::LITTLE_ENDIANNESS,
                             eprosima::fastcdr::Cdr::DDS_CDR);
  cdr.serialize_encapsulation();
  write(cdr);
  std::size_t n = cdr.getSerializedDataLength();
  while (n % 4 != 0) raw[n++] = 0;
  std::vector<std::byte> out(n);
  std::memcpy(out.data(), raw.data(), n);
  return out;
}

void header(eprosima::fastcdr::Cdr& cdr, std::int32_t sec, std::uint32_t ns, const char* frame) {
  cdr << sec << ns << std::string(frame);
}

TEST(Ros2Cdr, ALaserScanAsFastCdrWritesIt) {
  const std::vector<float> ranges = {0.5f, 1.25f, INFINITY, 2.0f, 40.0f, NAN, 3.5f};
  const std::vector<float> intensities = {1, 2, 3, 4, 5, 6, 7};
  const auto wire = fastcdr_bytes([&](eprosima::fastcdr::Cdr& c) {
    header(c, 12, 500000000, "laser");
    c << -1.5f << 1.5f << 0.5f << 0.0001f << 0.025f << 0.1f << 30.0f;
    c << ranges << intensities;
  });
  Owned<LaserScan> scan;
  scan.decode(wire);
  EXPECT_STREQ(scan->header.frame_id, "laser");
  EXPECT_FLOAT_EQ(scan->angle_increment, 0.5f);
  ASSERT_EQ(scan->ranges._length, 7u);
  EXPECT_EQ(encode(*scan), wire);
  OwnedFrame frame;
  to_frame(*scan, frame);
  const float* r = frame.column<float>("range");
  EXPECT_FLOAT_EQ(r[0], 0.5f);
  EXPECT_FLOAT_EQ(r[6], 3.5f);
  for (int i : {2, 4, 5}) EXPECT_TRUE(std::isnan(r[i])) << i;  // inf, past range_max, NaN
  EXPECT_DOUBLE_EQ(frame.stamp_s, 12.5);
  const LaserGeometry g = laser_geometry(*scan);
  EXPECT_EQ(g.beams, 7u);
  EXPECT_DOUBLE_EQ(g.angle_min_rad, -1.5);
}

TEST(Ros2Cdr, DepthImagesInMillimetresAndMetresAsFastCdrWritesThem) {
  // 3 x 2, 16UC1 with a padded row (step 8).
  std::vector<std::uint8_t> data(16, 0);
  const std::uint16_t mm[6] = {1000, 0, 1500, 2000, 65535, 250};
  for (int r = 0; r < 2; ++r) std::memcpy(&data[r * 8], &mm[r * 3], 6);
  const auto wire = fastcdr_bytes([&](eprosima::fastcdr::Cdr& c) {
    header(c, 1, 0, "camera_depth_optical_frame");
    c << std::uint32_t{2} << std::uint32_t{3} << std::string("16UC1") << std::uint8_t{0}
      << std::uint32_t{8} << data;
  });
  Owned<Image> image;
  image.decode(wire);
  EXPECT_EQ(encode(*image), wire);
  OwnedFrame frame;
  to_frame(*image, "depth", depth_scale("16UC1"), frame);
  const float* d = frame.column<float>("depth");
  EXPECT_FLOAT_EQ(d[0], 1.0f);
  EXPECT_TRUE(std::isnan(d[1]));
  EXPECT_FLOAT_EQ(d[3], 2.0f);
  EXPECT_FLOAT_EQ(d[4], 65.535f);
  EXPECT_FLOAT_EQ(d[5], 0.25f);
  EXPECT_EQ(frame.width, 3u);
  EXPECT_EQ(frame.height, 2u);

  const std::vector<float> m = {1.0f, 0.0f, NAN, 2.5f};
  std::vector<std::uint8_t> fdata(16);
  std::memcpy(fdata.data(), m.data(), 16);
  const auto wire32 = fastcdr_bytes([&](eprosima::fastcdr::Cdr& c) {
    header(c, 1, 0, "cam");
    c << std::uint32_t{2} << std::uint32_t{2} << std::string("32FC1") << std::uint8_t{0}
      << std::uint32_t{8} << fdata;
  });
  image.decode(wire32);
  EXPECT_EQ(encode(*image), wire32);
  to_frame(*image, "depth", depth_scale("32FC1"), frame);
  d = frame.column<float>("depth");
  EXPECT_FLOAT_EQ(d[0], 1.0f);
  EXPECT_TRUE(std::isnan(d[1]) && std::isnan(d[2]));
  EXPECT_FLOAT_EQ(d[3], 2.5f);
}

TEST(Ros2Cdr, CameraInfoJointStateAndTransformsAsFastCdrWritesThem) {
  const auto info_wire = fastcdr_bytes([&](eprosima::fastcdr::Cdr& c) {
    header(c, 3, 7, "cam");
    c << std::uint32_t{480} << std::uint32_t{640} << std::string("plumb_bob");
    c << std::vector<double>{0.1, -0.2, 0.0, 0.0, 0.0};
    const std::array<double, 9> k = {525, 0, 319.5, 0, 526, 239.5, 0, 0, 1};
    const std::array<double, 9> r = {1, 0, 0, 0, 1, 0, 0, 0, 1};
    const std::array<double, 12> p = {525, 0, 319.5, 0, 0, 526, 239.5, 0, 0, 0, 1, 0};
    c << k << r << p;
    c << std::uint32_t{0} << std::uint32_t{0};
    c << std::uint32_t{0} << std::uint32_t{0} << std::uint32_t{0} << std::uint32_t{0} << false;
  });
  Owned<CameraInfo> info;
  info.decode(info_wire);
  EXPECT_EQ(encode(*info), info_wire);
  const PinholeIntrinsics k = intrinsics(*info);
  EXPECT_EQ(k.width, 640u);
  EXPECT_EQ(k.height, 480u);
  EXPECT_DOUBLE_EQ(k.fx, 525);
  EXPECT_DOUBLE_EQ(k.fy, 526);
  EXPECT_DOUBLE_EQ(k.cx, 319.5);
  EXPECT_DOUBLE_EQ(k.cy, 239.5);

  const auto joints_wire = fastcdr_bytes([&](eprosima::fastcdr::Cdr& c) {
    header(c, 4, 0, "");
    c << std::vector<std::string>{"wrist_1_joint", "shoulder_pan_joint", "elbow_joint"};
    c << std::vector<double>{0.3, -1.0, 2.0} << std::vector<double>{0.0, 0.1, 0.2}
      << std::vector<double>{};
  });
  Owned<JointState> joints;
  joints.decode(joints_wire);
  EXPECT_EQ(encode(*joints), joints_wire);
  const std::vector<std::string> order = {"shoulder_pan_joint", "elbow_joint", "wrist_1_joint"};
  EXPECT_THAT(joint_positions(*joints, order), ::testing::ElementsAre(-1.0, 2.0, 0.3));
  const std::vector<std::string> missing = {"shoulder_lift_joint"};
  EXPECT_THROW(
      {
        try {
          joint_positions(*joints, missing);
        } catch (const MessageError& e) {
          EXPECT_THAT(e.what(), HasSubstr("no joint 'shoulder_lift_joint'"));
          throw;
        }
      },
      MessageError);

  const double s = std::sqrt(0.5);
  const auto tf_wire = fastcdr_bytes([&](eprosima::fastcdr::Cdr& c) {
    c << std::uint32_t{2};
    header(c, 5, 0, "world");
    c << std::string("base_link") << 0.0 << 0.0 << 0.5 << 0.0 << 0.0 << 0.0 << 1.0;
    header(c, 5, 0, "world");
    c << std::string("camera") << 1.0 << 2.0 << 3.0 << 0.0 << 0.0 << s << s;
  });
  Owned<TFMessage> tf;
  tf.decode(tf_wire);
  EXPECT_EQ(encode(*tf), tf_wire);
  const auto cam = find_transform(*tf, "world", "camera");
  ASSERT_TRUE(cam);
  EXPECT_TRUE(cam->translation().isApprox(Eigen::Vector3d(1, 2, 3)));
  EXPECT_TRUE((cam->linear() * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY(), 1e-12));
  EXPECT_FALSE(find_transform(*tf, "world", "laser"));
}

TEST(Ros2Cdr, BigEndianCdrDecodesToTheSameMessage) {
  const std::vector<float> ranges = {1.0f, 2.0f};
  const auto write = [&](eprosima::fastcdr::Cdr& c) {
    header(c, 1, 2, "l");
    c << -1.0f << 1.0f << 2.0f << 0.0f << 0.1f << 0.05f << 10.0f << ranges << std::vector<float>{};
  };
  std::vector<char> raw(4096);
  eprosima::fastcdr::FastBuffer buffer(raw.data(), raw.size());
  eprosima::fastcdr::Cdr cdr(buffer, eprosima::fastcdr::Cdr::BIG_ENDIANNESS,
                             eprosima::fastcdr::Cdr::DDS_CDR);
  cdr.serialize_encapsulation();
  write(cdr);
  std::vector<std::byte> be(cdr.getSerializedDataLength());
  std::memcpy(be.data(), raw.data(), be.size());
  ASSERT_EQ(be[1], std::byte{0});  // 00 00: big-endian CDR
  Owned<LaserScan> scan;
  scan.decode(be);
  EXPECT_FLOAT_EQ(scan->ranges._buffer[1], 2.0f);
  EXPECT_EQ(scan->header.stamp.nanosec, 2u);
  EXPECT_EQ(encode(*scan), fastcdr_bytes(write));  // re-encoded little-endian
}

// Every prefix of a real message is refused with a message naming the type; nothing is read
// past the end (the address sanitizer build runs this too).
TEST(Ros2Cdr, TruncatedAndCorruptBytesAreRefusedWithTheReason) {
  std::vector<std::byte> wire = test::read_file_bytes(kLidar);
  Owned<PointCloud2> cloud;
  for (std::size_t n : {std::size_t{0}, std::size_t{3}, std::size_t{4}, std::size_t{20},
                        std::size_t{200}, wire.size() / 2, wire.size() - 5}) {
    const std::span<const std::byte> part(wire.data(), n);
    try {
      cloud.decode(part);
      ADD_FAILURE() << n << " bytes decoded";
    } catch (const CdrError& e) {
      EXPECT_THAT(e.what(), HasSubstr("sensor_msgs/msg/PointCloud2")) << n;
    }
    EXPECT_EQ(cloud->data._length, 0u);
  }
  std::vector<std::byte> other = wire;
  other[1] = std::byte{0x03};  // PL_CDR_LE
  EXPECT_THROW(
      {
        try {
          cloud.decode(other);
        } catch (const CdrError& e) {
          EXPECT_THAT(e.what(), HasSubstr("encapsulation 0x0003"));
          throw;
        }
      },
      CdrError);
  std::vector<std::byte> longer = wire;
  longer.resize(wire.size() + 8);
  EXPECT_THROW(cloud.decode(longer), CdrError);
  // A length field past the end: the frame_id's.
  std::vector<std::byte> bad = wire;
  const std::uint32_t huge = 0x7fffffff;
  std::memcpy(bad.data() + 12, &huge, 4);
  EXPECT_THROW(cloud.decode(bad), CdrError);
}

// A cloud built by hand with one field's offset, the step or the data size disagreeing.
struct BadCloud {
  std::vector<PointField> fields = {{const_cast<char*>("x"), 0, 7, 1},
                                    {const_cast<char*>("y"), 4, 7, 1},
                                    {const_cast<char*>("z"), 8, 7, 1}};
  std::vector<std::uint8_t> data = std::vector<std::uint8_t>(4 * 12);
  PointCloud2 msg() {
    PointCloud2 c{};
    c.height = 1;
    c.width = 4;
    c.point_step = 12;
    c.row_step = 48;
    c.fields = borrow<dds_sequence_sensor_msgs_msg_dds__PointField_>(std::span(fields));
    c.data = borrow<dds_sequence_uint8>(std::span(data));
    return c;
  }
};

std::string layout_error(PointCloud2 c) {
  try {
    check_layout(c);
  } catch (const MessageError& e) {
    return e.what();
  }
  return "accepted";
}

TEST(Ros2PointCloud2, LayoutsThatDisagreeWithTheirBytesAreRefusedSayingWhere) {
  BadCloud b;
  EXPECT_EQ(layout_error(b.msg()), "accepted");
  PointCloud2 c = b.msg();
  c.point_step = 10;
  c.row_step = 40;
  EXPECT_THAT(layout_error(c), HasSubstr("field 'z' (1 x FLOAT32 at offset 8) ends at byte 12, "
                                         "past point_step 10"));
  c = b.msg();
  c.row_step = 40;
  EXPECT_THAT(layout_error(c), HasSubstr("row_step 40 is less than width 4 x point_step 12"));
  c = b.msg();
  c.width = 5;
  c.row_step = 60;
  EXPECT_THAT(layout_error(c), HasSubstr("48 bytes of data, but height 1 x row_step 60"));
  b.fields[1].datatype = 9;
  EXPECT_THAT(layout_error(b.msg()), HasSubstr("field 'y' has datatype 9"));
  b.fields[1].datatype = 7;
  b.fields[2].name = const_cast<char*>("x");
  EXPECT_THAT(layout_error(b.msg()), HasSubstr("field 'x' is declared twice"));
  b.fields[2].name = const_cast<char*>("z");
  b.fields[2].count = 0;
  EXPECT_THAT(layout_error(b.msg()), HasSubstr("field 'z' has count 0"));
}

TEST(Ros2PointCloud2, AFrameWithoutTheFieldsItNeedsNamesWhatTheCloudHas) {
  BadCloud b;
  const PointCloud2 c = b.msg();
  const CloudLayout l = check_layout(c);
  OwnedFrame f;
  const FieldDecl want[] = {{"x", FieldType::f32}, {"intensity", FieldType::f32}};
  try {
    to_frame(c, l, want, f);
    FAIL();
  } catch (const MessageError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no field intensity of type f32 (the cloud has x FLOAT32, "
                                    "y FLOAT32, z FLOAT32)"));
  }
}

TEST(Ros2PointCloud2, PackedColumnsComeBackFieldForField) {
  const std::vector<Vec3f> xyz = {{1, 2, 3}, {4, 5, 6}, {-1, -2, -3}};
  const std::vector<float> temperature = {20.5f, 36.6f, NAN};
  const std::vector<std::uint8_t> roi = {0, 1, 1};
  const std::vector<double> t = {0.25, 0.5, 0.75};
  const FrameColumn cols[] = {{"p", FieldType::vec3f, xyz.data()},
                              {"temperature", FieldType::f32, temperature.data()},
                              {"roi", FieldType::u8, roi.data()},
                              {"t", FieldType::f64, t.data()}};
  CloudBuffer buffer;
  PointCloud2 cloud{};
  pack(cols, 3, buffer, cloud);
  // Through the wire and back.
  Owned<PointCloud2> back;
  back.decode(encode(cloud));
  const CloudLayout l = check_layout(*back);
  ASSERT_EQ(l.fields.size(), 4u);
  EXPECT_EQ(l.fields[0].count, 3u);
  EXPECT_EQ(l.fields[3].offset % 8, 0u);  // f64 at its alignment
  const FieldDecl want[] = {{"p", FieldType::vec3f},
                            {"temperature", FieldType::f32},
                            {"roi", FieldType::u8},
                            {"t", FieldType::f64}};
  OwnedFrame f;
  to_frame(*back, l, want, f);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(f.column<Vec3f>("p")[i], xyz[i]);
    EXPECT_EQ(std::isnan(f.column<float>("temperature")[i]), std::isnan(temperature[i]));
    if (!std::isnan(temperature[i])) {
      EXPECT_EQ(f.column<float>("temperature")[i], temperature[i]);
    }
    EXPECT_EQ(f.column<std::uint8_t>("roi")[i], roi[i]);
    EXPECT_EQ(f.column<double>("t")[i], t[i]);
  }
}

TEST(Ros2Messages, TypeNamesAreTheOnesRos2MiddlewaresMatch) {
  EXPECT_STREQ(MessageType<PointCloud2>::descriptor().m_typename,
               "sensor_msgs::msg::dds_::PointCloud2_");
  EXPECT_STREQ(MessageType<LaserScan>::descriptor().m_typename,
               "sensor_msgs::msg::dds_::LaserScan_");
  EXPECT_STREQ(MessageType<JointState>::descriptor().m_typename,
               "sensor_msgs::msg::dds_::JointState_");
  EXPECT_STREQ(MessageType<TFMessage>::descriptor().m_typename, "tf2_msgs::msg::dds_::TFMessage_");
  EXPECT_STREQ(MessageType<SafetyState>::descriptor().m_typename,
               "sensorclouds_msgs::msg::dds_::SafetyState_");
  const Time t = to_time(1714506077.999999999);
  EXPECT_EQ(t.sec, 1714506078);
  EXPECT_EQ(t.nanosec, 0u);
}

}  // namespace
}  // namespace sc::ros2
