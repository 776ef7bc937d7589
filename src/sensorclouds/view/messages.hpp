// The viewer's messages as JSON text, in Foxglove's published schemas (foxglove.PointCloud,
// foxglove.SceneUpdate, foxglove.FrameTransforms) and our own (sensorclouds.*, in schemas/).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>

namespace sc::view {

/// RFC 4648 base64 (with padding), appended to `out`.
void append_base64(std::string& out, std::span<const std::byte> bytes);

/// foxglove.NumericType.
enum class NumericType : int { uint8 = 1, float32 = 7 };

struct PackedField {
  std::string_view name;
  std::uint32_t offset = 0;
  NumericType type = NumericType::float32;
};

/// A foxglove.PointCloud in frame "world" (identity pose): `data` holds the points, each
/// `stride` bytes, laid out as `fields` say.
std::string point_cloud_json(double stamp_s, std::span<const PackedField> fields,
                             std::uint32_t stride, std::span<const std::byte> data);

struct Rgba {
  double r = 1, g = 1, b = 1, a = 1;
};

/// Builds one foxglove.SceneUpdate: entities in frame "world", each with its primitives.
class SceneBuilder {
 public:
  explicit SceneBuilder(double stamp_s);
  /// Starts an entity (ends the one before); metadata as key/value pairs.
  void entity(std::string_view id,
              std::span<const std::pair<std::string_view, std::string>> meta = {});
  void cylinder(const Eigen::Isometry3d& pose, const Eigen::Vector3d& size, const Rgba& color);
  void cube(const Eigen::Isometry3d& pose, const Eigen::Vector3d& size, const Rgba& color);
  void sphere(const Eigen::Vector3d& centre, double diameter, const Rgba& color);
  /// A capsule: a cylinder between a and b and a sphere at each end.
  void capsule(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius,
               const Rgba& color);
  /// Line segments (LINE_LIST: pairs of points), in world coordinates.
  void lines(std::span<const Eigen::Vector3d> points, double thickness, const Rgba& color);
  void text(const Eigen::Vector3d& at, std::string_view text, double size, const Rgba& color);
  /// The finished message.
  std::string finish();

 private:
  void close_entity();
  std::string out_;
  std::string stamp_;
  std::string cylinders_, cubes_, spheres_, lines_, texts_;
  bool open_ = false;
  bool first_ = true;
};

/// {"sec": s, "nsec": ns} of a stamp in seconds (negative stamps clamp to 0).
std::string time_json(double stamp_s);
/// A JSON string literal of `text` (quotes and escapes).
std::string json_string(std::string_view text);
/// {"position": ..., "orientation": ...} of a pose.
std::string pose_json(const Eigen::Isometry3d& pose);

}  // namespace sc::view
