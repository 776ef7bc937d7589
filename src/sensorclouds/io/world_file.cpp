#include "sensorclouds/io/world_file.hpp"

#include <fcntl.h>
#include <fmt/core.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <string>

#include "sensorclouds/io/file_access.hpp"

namespace sc::io {
namespace {

constexpr char kMagic[8] = {'S', 'C', 'W', 'O', 'R', 'L', 'D', '\0'};
constexpr std::size_t kHeaderBytes = 8 + 4 + 4 + 8 + 24 + 8 + 8;

template <class T>
void put(std::string& out, T v) {
  char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(b, sizeof(T));
}

template <class T>
T get(const std::string& in, std::size_t& at) {
  T v;
  std::memcpy(&v, in.data() + at, sizeof(T));
  at += sizeof(T);
  return v;
}

std::uint32_t crc_of(const char* data, std::size_t size) {
  uLong crc = crc32(0L, Z_NULL, 0);
  while (size > 0) {
    const auto chunk = static_cast<uInt>(std::min<std::size_t>(size, 1u << 30));
    crc = crc32(crc, reinterpret_cast<const Bytef*>(data), chunk);
    data += chunk;
    size -= chunk;
  }
  return static_cast<std::uint32_t>(crc);
}

std::string grid_text(int n, double r, const Eigen::Vector3d& min) {
  return fmt::format("{}^3 voxels of {} m from ({}, {}, {})", n, r, min.x(), min.y(), min.z());
}

void write_all(int fd, const std::string& bytes, const std::filesystem::path& shown,
               const std::function<void(std::size_t)>& on_bytes) {
  constexpr std::size_t kChunk = 1 << 20;
  std::size_t done = 0;
  while (done < bytes.size()) {
    const std::size_t want = std::min(kChunk, bytes.size() - done);
    const ssize_t n = ::write(fd, bytes.data() + done, want);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) throw FileError(shown, fmt::format("write failed: {}", std::strerror(errno)));
    done += static_cast<std::size_t>(n);
    if (on_bytes) on_bytes(done);
  }
}

}  // namespace

bool is_rigid(const Eigen::Isometry3d& T) {
  const Eigen::Matrix3d R = T.linear();
  return T.matrix().allFinite() && (R.transpose() * R).isIdentity(1e-6) && R.determinant() > 0.0;
}

const RegisteredPose* WorldFile::pose_of(std::string_view device) const {
  for (const RegisteredPose& p : poses)
    if (p.device == device) return &p;
  return nullptr;
}

void write_world(const std::filesystem::path& path, const WorldFile& world,
                 const std::function<void(std::size_t)>& on_bytes) {
  const auto n = static_cast<std::int64_t>(world.voxels_per_axis);
  std::vector<std::uint64_t> keys;
  keys.reserve(world.voxels.size());
  for (const VoxelIndex& v : world.voxels) {
    if (v.x < 0 || v.y < 0 || v.z < 0 || v.x >= n || v.y >= n || v.z >= n) {
      throw FileError(
          path, fmt::format("voxel ({}, {}, {}) lies outside the {}^3 grid", v.x, v.y, v.z, n));
    }
    keys.push_back(static_cast<std::uint64_t>(v.x + n * (v.y + n * v.z)));
  }
  std::sort(keys.begin(), keys.end());
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  for (std::size_t i = 0; i < world.poses.size(); ++i) {
    const RegisteredPose& p = world.poses[i];
    if (p.device.empty() || p.device.size() > 255)
      throw FileError(path, fmt::format("a registered pose's device name has {} bytes (1 to 255)",
                                        p.device.size()));
    if (!p.T_world_sensor.matrix().allFinite())
      throw FileError(path, fmt::format("the registered pose of '{}' is not finite", p.device));
    for (std::size_t j = 0; j < i; ++j)
      if (world.poses[j].device == p.device)
        throw FileError(path, fmt::format("two registered poses for '{}'", p.device));
  }

  std::string bytes;
  bytes.reserve(kHeaderBytes + 8 * keys.size() + 4);
  bytes.append(kMagic, sizeof(kMagic));
  put<std::uint32_t>(bytes, kWorldFileVersion);
  put<std::int32_t>(bytes, world.voxels_per_axis);
  put<double>(bytes, world.resolution_m);
  for (int i = 0; i < 3; ++i) put<double>(bytes, world.min_corner_m[i]);
  put<std::uint64_t>(bytes, world.frames);
  put<std::uint64_t>(bytes, keys.size());
  for (std::uint64_t k : keys) put<std::uint64_t>(bytes, k);
  put<std::uint32_t>(bytes, static_cast<std::uint32_t>(world.poses.size()));
  for (const RegisteredPose& p : world.poses) {
    put<std::uint32_t>(bytes, static_cast<std::uint32_t>(p.device.size()));
    bytes.append(p.device);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) put<double>(bytes, p.T_world_sensor.matrix()(r, c));
  }
  put<std::uint32_t>(bytes, crc_of(bytes.data(), bytes.size()));

  // Beside the destination (same file system, so the rename is atomic), then renamed over it.
  const std::filesystem::path tmp =
      path.parent_path() / (path.filename().string() + fmt::format(".tmp{}", ::getpid()));
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) {
    throw FileError(path, fmt::format("cannot open for writing: {}", std::strerror(errno)));
  }
  try {
    write_all(fd, bytes, path, on_bytes);
    if (::fsync(fd) != 0)
      throw FileError(path, fmt::format("flush failed: {}", std::strerror(errno)));
  } catch (...) {
    ::close(fd);
    ::unlink(tmp.c_str());
    throw;
  }
  if (::close(fd) != 0 || ::rename(tmp.c_str(), path.c_str()) != 0) {
    const int e = errno;
    ::unlink(tmp.c_str());
    throw FileError(path, fmt::format("cannot replace the file: {}", std::strerror(e)));
  }
  // The rename itself reaches the disk with the folder's entry.
  const std::filesystem::path dir = path.parent_path().empty() ? "." : path.parent_path();
  const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
  if (dfd >= 0) {
    (void)::fsync(dfd);
    ::close(dfd);
  }
}

WorldFile read_world(const std::filesystem::path& path, const std::optional<Grid>& expected) {
  const std::string bytes = detail::read_regular_file(path, "a world file");
  if (bytes.size() < sizeof(kMagic) || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0)
    throw FileError(path, "not a SensorClouds world file (no SCWORLD signature)");
  if (bytes.size() < kHeaderBytes + 4)
    throw FileError(path, fmt::format("truncated: {} bytes, a header needs {}", bytes.size(),
                                      kHeaderBytes + 4));
  std::size_t at = sizeof(kMagic);
  const auto version = get<std::uint32_t>(bytes, at);
  if (version != 1 && version != kWorldFileVersion) {
    throw FileError(path, fmt::format("version {} is not one this build reads (it reads 1 to {})",
                                      version, kWorldFileVersion));
  }
  WorldFile w;
  w.voxels_per_axis = get<std::int32_t>(bytes, at);
  w.resolution_m = get<double>(bytes, at);
  for (int i = 0; i < 3; ++i) w.min_corner_m[i] = get<double>(bytes, at);
  w.frames = get<std::uint64_t>(bytes, at);
  const auto count = get<std::uint64_t>(bytes, at);
  // Version 1 ends with the voxels; version 2 has at least the pose count after them.
  const std::size_t payload = bytes.size() - kHeaderBytes - 4;
  const std::size_t voxel_bytes =
      version == 1 ? payload : payload - std::min<std::size_t>(4, payload);
  const bool sized = version == 1 ? payload % 8 == 0 && count == payload / 8
                                  : payload >= 4 && count <= voxel_bytes / 8;
  if (!sized) {
    throw FileError(path, fmt::format("truncated or damaged: the header says {} voxels, the file "
                                      "holds {} bytes of them",
                                      count, voxel_bytes));
  }
  std::size_t crc_at = bytes.size() - 4;
  const auto stored = get<std::uint32_t>(bytes, crc_at);
  if (stored != crc_of(bytes.data(), bytes.size() - 4))
    throw FileError(path, "damaged: its checksum does not match its contents");
  const std::int64_t n = w.voxels_per_axis;
  if (n < 1 || n > 65536 || !(w.resolution_m > 0.0) || !w.min_corner_m.allFinite())
    throw FileError(path, "damaged: its grid is not a valid grid");
  if (expected) {
    const Grid& g = *expected;
    const bool same = g.n() == n && g.resolution_m() == w.resolution_m &&
                      (g.min_corner_m() - w.min_corner_m).cwiseAbs().maxCoeff() <= 1e-9;
    if (!same) {
      throw FileError(path,
                      fmt::format("made for another grid: {}; this application's is {}",
                                  grid_text(w.voxels_per_axis, w.resolution_m, w.min_corner_m),
                                  grid_text(g.n(), g.resolution_m(), g.min_corner_m())));
    }
  }
  w.voxels.reserve(count);
  std::uint64_t previous = 0;
  const auto total = static_cast<std::uint64_t>(n * n * n);
  for (std::uint64_t i = 0; i < count; ++i) {
    const auto k = get<std::uint64_t>(bytes, at);
    if (k >= total || (i > 0 && k <= previous))
      throw FileError(path,
                      fmt::format("damaged: voxel {} is out of order or outside the grid", i));
    previous = k;
    const auto un = static_cast<std::uint64_t>(n);
    w.voxels.push_back({static_cast<std::int32_t>(k % un), static_cast<std::int32_t>(k / un % un),
                        static_cast<std::int32_t>(k / (un * un))});
  }
  if (version == 1) return w;
  const std::size_t end = bytes.size() - 4;  // the checksum
  const auto need = [&](std::size_t n_bytes, const char* what) {
    if (end - at < n_bytes)
      throw FileError(path, fmt::format("truncated or damaged: {} runs past the end", what));
  };
  need(4, "the pose count");
  const auto poses = get<std::uint32_t>(bytes, at);
  for (std::uint32_t i = 0; i < poses; ++i) {
    need(4, "a registered pose");
    const auto length = get<std::uint32_t>(bytes, at);
    if (length == 0 || length > 255)
      throw FileError(path,
                      fmt::format("damaged: registered pose {} has a name of {} bytes", i, length));
    need(length + 12 * 8, "a registered pose");
    RegisteredPose p;
    p.device.assign(bytes.data() + at, length);
    at += length;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) p.T_world_sensor.matrix()(r, c) = get<double>(bytes, at);
    if (!is_rigid(p.T_world_sensor))
      throw FileError(path, fmt::format("damaged: the registered pose of '{}' is not a rigid "
                                        "transform",
                                        p.device));
    if (w.pose_of(p.device) != nullptr)
      throw FileError(path, fmt::format("damaged: two registered poses for '{}'", p.device));
    w.poses.push_back(std::move(p));
  }
  if (at != end)
    throw FileError(path, fmt::format("damaged: {} bytes after the last pose", end - at));
  return w;
}

}  // namespace sc::io
