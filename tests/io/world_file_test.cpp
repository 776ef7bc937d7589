// World files: a round trip, an atomic replace that survives a crash mid-write, and one clear
// error for each way a file can be wrong.
#include "sensorclouds/io/world_file.hpp"

#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <set>
#include <tuple>

namespace sc::io {
namespace {

namespace fs = std::filesystem;

class WorldFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("sc_world_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  static WorldFile sample(std::size_t count, std::uint64_t seed) {
    const Grid g(GridConfig{});
    WorldFile w;
    w.voxels_per_axis = g.n();
    w.resolution_m = g.resolution_m();
    w.min_corner_m = g.min_corner_m();
    w.frames = 42;
    std::mt19937_64 rng(seed);
    std::uniform_int_distribution<int> c(0, g.n() - 1);
    for (std::size_t i = 0; i < count; ++i) w.voxels.push_back({c(rng), c(rng), c(rng)});
    return w;
  }
  static std::size_t distinct(const WorldFile& w) {
    std::set<std::tuple<int, int, int>> s;
    for (const VoxelIndex& v : w.voxels) s.insert({v.x, v.y, v.z});
    return s.size();
  }
  static std::string error_of(const fs::path& p, const std::optional<Grid>& g = std::nullopt) {
    try {
      (void)read_world(p, g);
    } catch (const FileError& e) {
      return e.what();
    }
    return "read fine";
  }
  static void flip_byte(const fs::path& p, std::size_t at) {
    std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
    f.seekg(static_cast<std::streamoff>(at));
    char c;
    f.get(c);
    f.seekp(static_cast<std::streamoff>(at));
    f.put(static_cast<char>(c ^ 0x10));
  }
  fs::path dir_;
};

TEST_F(WorldFileTest, ARoundTripKeepsEveryVoxelAndTheGrid) {
  const WorldFile w = sample(5000, 1);
  const fs::path p = dir_ / "world.scw";
  write_world(p, w);
  const WorldFile r = read_world(p, Grid(GridConfig{}));
  EXPECT_EQ(r.voxels_per_axis, 256);
  EXPECT_EQ(r.resolution_m, 0.025);
  EXPECT_EQ(r.frames, 42u);
  std::set<std::tuple<int, int, int>> want, got;
  for (const VoxelIndex& v : w.voxels) want.insert({v.x, v.y, v.z});
  for (const VoxelIndex& v : r.voxels) got.insert({v.x, v.y, v.z});
  EXPECT_EQ(got, want);
  EXPECT_EQ(r.voxels.size(), distinct(w));  // duplicates written once
}

TEST_F(WorldFileTest, ACrashMidWriteLeavesTheOldFileWhole) {
  const fs::path p = dir_ / "world.scw";
  write_world(p, sample(1000, 2));
  const auto before = fs::file_size(p);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    // A bigger world, killed after its first chunk reached the disk.
    write_world(p, sample(400000, 3), [](std::size_t bytes) {
      if (bytes >= (1u << 20)) ::_exit(3);
    });
    ::_exit(0);
  }
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  ASSERT_EQ(WEXITSTATUS(status), 3);  // it really died mid-write
  EXPECT_EQ(fs::file_size(p), before);
  const WorldFile r = read_world(p);
  EXPECT_EQ(r.voxels.size(), distinct(sample(1000, 2)));
}

TEST_F(WorldFileTest, EachWayAFileIsWrongGetsItsOwnMessage) {
  const fs::path p = dir_ / "world.scw";
  write_world(p, sample(100, 4));
  const std::string prefix = p.string() + ": ";

  GridConfig other;
  other.voxels_per_axis = 512;
  EXPECT_EQ(error_of(p, Grid(other)),
            prefix +
                "made for another grid: 256^3 voxels of 0.025 m from (-3.2, -3.2, -3.2); this "
                "application's is 512^3 voxels of 0.025 m from (-6.4, -6.4, -6.4)");

  const fs::path damaged = dir_ / "damaged.scw";
  fs::copy_file(p, damaged);
  flip_byte(damaged, 100);  // inside the voxels
  EXPECT_EQ(error_of(damaged),
            damaged.string() + ": damaged: its checksum does not match its contents");

  const fs::path truncated = dir_ / "truncated.scw";
  fs::copy_file(p, truncated);
  fs::resize_file(truncated, fs::file_size(p) - 9);
  EXPECT_EQ(error_of(truncated),
            truncated.string() +
                ": truncated or damaged: the header says 100 voxels, the file holds 791 bytes of "
                "them");

  const fs::path pcd = dir_ / "cloud.pcd";
  std::ofstream(pcd) << "# .PCD v0.7\nVERSION 0.7\n";
  EXPECT_EQ(error_of(pcd), pcd.string() + ": not a SensorClouds world file (no SCWORLD signature)");

  const fs::path future = dir_ / "future.scw";
  fs::copy_file(p, future);
  flip_byte(future, 9);  // the version's second byte: 2 becomes 4098
  EXPECT_EQ(error_of(future),
            future.string() + ": version 4098 is not one this build reads (it reads 1 to 2)");

  EXPECT_NE(error_of(dir_ / "missing.scw").find("missing.scw"), std::string::npos);
}

TEST_F(WorldFileTest, RegisteredPosesRoundTripBitForBit) {
  WorldFile w = sample(50, 6);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.rotate(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  T.translation() = Eigen::Vector3d(0.1, -2.5, 1.0 / 3.0);
  w.poses = {{"cam0", T}, {"laser_front", Eigen::Isometry3d::Identity()}};
  const fs::path p = dir_ / "world.scw";
  write_world(p, w);
  const WorldFile r = read_world(p);
  ASSERT_EQ(r.poses.size(), 2u);
  ASSERT_NE(r.pose_of("cam0"), nullptr);
  EXPECT_EQ(r.pose_of("cam0")->T_world_sensor.matrix(), T.matrix());
  EXPECT_EQ(r.pose_of("laser_front")->T_world_sensor.matrix(), Eigen::Matrix4d::Identity());
  EXPECT_EQ(r.pose_of("cam1"), nullptr);
  EXPECT_EQ(r.voxels.size(), distinct(w));

  // A pose that is no pose, a nameless or a doubled device are refused on writing.
  WorldFile bad = w;
  bad.poses[0].T_world_sensor.matrix()(0, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(write_world(dir_ / "bad.scw", bad), FileError);
  bad = w;
  bad.poses[1].device = "cam0";
  EXPECT_THROW(write_world(dir_ / "bad.scw", bad), FileError);
  bad = w;
  bad.poses[1].device.clear();
  EXPECT_THROW(write_world(dir_ / "bad.scw", bad), FileError);
  EXPECT_FALSE(fs::exists(dir_ / "bad.scw"));

  // A truncated pose section fails the checksum or the size, never reads short.
  for (const std::size_t cut : {1, 4, 20, 100}) {
    const fs::path t = dir_ / "cut.scw";
    fs::copy_file(p, t, fs::copy_options::overwrite_existing);
    fs::resize_file(t, fs::file_size(p) - cut);
    EXPECT_NE(error_of(t).find("damaged"), std::string::npos) << cut << ": " << error_of(t);
  }
}

// CRC-32 (the zlib polynomial), bit by bit: an independent check of the file's checksum.
std::uint32_t crc32_bitwise(const std::string& bytes) {
  std::uint32_t crc = 0xFFFFFFFFu;
  for (const char ch : bytes) {
    crc ^= static_cast<std::uint8_t>(ch);
    for (int k = 0; k < 8; ++k) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
  }
  return ~crc;
}

TEST_F(WorldFileTest, AVersionOneFileWithoutPosesIsStillRead) {
  // Version 1 ends with the voxels: the version 2 file less its pose count, re-checksummed.
  const WorldFile w = sample(30, 7);
  const fs::path p = dir_ / "world.scw";
  write_world(p, w);
  std::ifstream in(p, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::uint32_t stored = 0;
  std::memcpy(&stored, bytes.data() + bytes.size() - 4, 4);
  ASSERT_EQ(crc32_bitwise(bytes.substr(0, bytes.size() - 4)), stored);
  std::string v1 = bytes.substr(0, bytes.size() - 8);  // less the pose count and the checksum
  const std::uint32_t one = 1;
  std::memcpy(v1.data() + 8, &one, 4);
  const std::uint32_t crc = crc32_bitwise(v1);
  v1.append(reinterpret_cast<const char*>(&crc), 4);
  const fs::path old = dir_ / "v1.scw";
  std::ofstream(old, std::ios::binary) << v1;
  const WorldFile r = read_world(old, Grid(GridConfig{}));
  EXPECT_EQ(r.voxels.size(), distinct(w));
  EXPECT_TRUE(r.poses.empty());
}

TEST_F(WorldFileTest, AVoxelOutsideTheGridIsNotWritten) {
  WorldFile w = sample(3, 5);
  w.voxels.push_back({256, 0, 0});
  EXPECT_THROW(write_world(dir_ / "bad.scw", w), FileError);
  EXPECT_FALSE(fs::exists(dir_ / "bad.scw"));
}

}  // namespace
}  // namespace sc::io
