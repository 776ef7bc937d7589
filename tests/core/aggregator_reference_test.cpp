// Every built-in aggregator against a brute-force reference (fixtures/reference_model.hpp).
//
// Random clouds (fixed seeds) go through a real pipeline:
//  - points clustered around centres shared by both devices and by every cycle, so many voxels
//    collect several values, from both devices and cycle after cycle;
//  - points scattered over the grid, so more than 8192 voxels are active: finalize hands out the
//    active set in ranges of 4096 voxels, and only then does a second thread get work;
//  - NaN, +Inf and -Inf points and points outside the grid, which must be dropped and counted.
// Grids sit at the world's centre, at its corner, and at an explicit point that is no multiple
// of the resolution (the mapping's shifted path). Both devices are posed (turned and shifted,
// drifting from cycle to cycle) and trusted differently, so positions go through the pose and a
// plain mean must ignore the trust.
//
// Every experiment runs with one thread and with two: both models must match the reference
// voxel for voxel, and each other bit for bit.
//
// Points are drawn at least 1e-4 m away from every voxel boundary: there the library's float
// mapping and the reference's double one cannot disagree about the voxel.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <functional>
#include <iomanip>
#include <limits>
#include <memory>
#include <optional>
#include <ostream>
#include <random>
#include <set>
#include <span>
#include <sstream>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "fixtures/reference_model.hpp"
#include "sensorclouds/core/sensor_cloud.hpp"
#include "sensorclouds/modules/count.hpp"
#include "sensorclouds/modules/extremum.hpp"
#include "sensorclouds/modules/log_odds.hpp"
#include "sensorclouds/modules/mean.hpp"
#include "sensorclouds/modules/points_inserter.hpp"

namespace {

namespace ref = sc::test::reference;
using ref::Observations;

// --- a test-only inserter, for every value type ----------------------------------------------

/// Like PointsInserter, but hands the aggregator of field `Field` a value of type T read from
/// the frame's column of the same name, so aggregators can be tried on every value type.
template <class T, sc::FixedString Field = "v">
struct ValueInserter {
  static constexpr std::string_view name = Field.view();
  using contract =
      sc::Contract<sc::DataIn<"x", float>, sc::DataIn<"y", float>, sc::DataIn<"z", float>,
                   sc::DataIn<Field, T>, sc::ModelOut<Field, T>>;

  template <class In, class Out>
  void operator()(const In& in, Out& out, const sc::InsertContext& ctx) const {
    const Eigen::Vector3f p_sensor(in.template read<"x">(), in.template read<"y">(),
                                   in.template read<"z">());
    out.place(ctx.R_world_sensor * p_sensor + ctx.t_world_sensor);
    out.template write<Field>(in.template read<Field>());
  }
};

// --- values ------------------------------------------------------------------------------------

template <class T>
constexpr std::size_t width_of() {
  return std::is_same_v<T, sc::Vec3f> ? 3 : 1;
}

/// A library value as the reference holds it (exact for every type).
template <class T>
ref::Value to_value(const T& v) {
  if constexpr (std::is_same_v<T, sc::Vec3f>) {
    return {v.x, v.y, v.z};
  } else {
    return {static_cast<double>(v), 0.0, 0.0};
  }
}

template <class T>
std::string type_name() {
  return std::string(sc::name_of(sc::field_type_of<T>()));
}

/// How values are drawn.
enum class Spread {
  narrow,       // positive, within a factor of two: a float sum loses no digit to cancellation
  wide,         // the type's range (floats +-1e3, doubles +-1e6, 5 % NaN): order statistics
  mostly_zero,  // 80 % zeros, else wide: occupancy misses among hits
};

template <class T>
T random_value(std::mt19937& rng, Spread spread) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  if (spread == Spread::mostly_zero && unit(rng) < 0.8) return T{};
  const bool nan = spread != Spread::narrow && unit(rng) < 0.05;
  const bool narrow = spread == Spread::narrow;
  if constexpr (std::is_same_v<T, float>) {
    if (nan) return std::numeric_limits<float>::quiet_NaN();
    return narrow ? std::uniform_real_distribution<float>(1.0f, 2.0f)(rng)
                  : std::uniform_real_distribution<float>(-1e3f, 1e3f)(rng);
  } else if constexpr (std::is_same_v<T, double>) {
    if (nan) return std::numeric_limits<double>::quiet_NaN();
    return narrow ? std::uniform_real_distribution<double>(1.0, 2.0)(rng)
                  : std::uniform_real_distribution<double>(-1e6, 1e6)(rng);
  } else if constexpr (std::is_same_v<T, sc::Vec3f>) {
    if (narrow) {  // components of different magnitudes, each well conditioned
      const float x = std::uniform_real_distribution<float>(1.0f, 2.0f)(rng);
      const float y = std::uniform_real_distribution<float>(-3.0f, -2.0f)(rng);
      const float z = std::uniform_real_distribution<float>(10.0f, 11.0f)(rng);
      return {x, y, z};
    }
    std::uniform_real_distribution<float> d(-1e3f, 1e3f);
    const float x = nan ? std::numeric_limits<float>::quiet_NaN() : d(rng);
    const float y = d(rng);
    const float z = d(rng);
    return {x, y, z};
  } else {  // integers: the whole range
    std::uniform_int_distribution<std::int64_t> d(std::numeric_limits<T>::min(),
                                                  std::numeric_limits<T>::max());
    return static_cast<T>(d(rng));
  }
}

template <class T>
std::vector<T> random_values(std::size_t n, std::mt19937& rng, Spread spread) {
  std::vector<T> v;
  v.reserve(n);
  for (std::size_t i = 0; i < n; ++i) v.push_back(random_value<T>(rng, spread));
  return v;
}

// Tolerances: relative to the expected magnitude, absolute below 1 (0: exact).
constexpr double kExact = 0.0;
constexpr double kFloatTolerance = 1e-6;
constexpr double kDoubleTolerance = 1e-12;
constexpr double kLogOddsTolerance = 1e-5;

/// Whether the library's value agrees with the reference's. NaN agrees with NaN only.
bool agrees(double expected, double actual, double tolerance) {
  if (std::isnan(expected) || std::isnan(actual)) return std::isnan(expected) && std::isnan(actual);
  if (tolerance == kExact) return expected == actual;
  return std::abs(actual - expected) <= tolerance * std::max(1.0, std::abs(expected));
}

ref::VoxelKey key_of(sc::VoxelIndex v) {
  return {v.x, v.y, v.z};
}
sc::VoxelIndex index_of(const ref::VoxelKey& k) {
  return {k[0], k[1], k[2]};
}

std::string describe(const ref::VoxelKey& k) {
  return "voxel (" + std::to_string(k[0]) + ", " + std::to_string(k[1]) + ", " +
         std::to_string(k[2]) + ")";
}

std::string describe(const ref::Value& v, std::size_t width) {
  std::ostringstream s;
  s << std::setprecision(17);
  for (std::size_t c = 0; c < width; ++c) s << (c == 0 ? "" : ", ") << v[c];
  return s.str();
}

/// Collects mismatches, keeping the first few, so a systematic error reads as a short report
/// instead of thousands of failures.
class Mismatches {
 public:
  void add(const std::string& what) {
    if (count_++ < kShown) text_ += "  " + what + "\n";
  }
  std::size_t count() const { return count_; }
  std::string text() const {
    return text_ +
           (count_ > kShown ? "  ... and " + std::to_string(count_ - kShown) + " more\n" : "");
  }

 private:
  static constexpr std::size_t kShown = 8;
  std::size_t count_ = 0;
  std::string text_;
};

// --- grids, devices, clouds, frames --------------------------------------------------------------

struct Scenario {
  std::string name;
  sc::GridConfig grid;
};
// Names the scenario in gtest's messages (instead of a byte dump).
void PrintTo(const Scenario& s, std::ostream* os) {
  *os << s.name;
}

/// The reference's geometry of a grid, worked out from what its origin means.
ref::GridGeometry geometry_of(const sc::GridConfig& c) {
  switch (c.origin.kind) {
    case sc::Origin::Kind::center:
      return ref::GridGeometry::centered(c.voxels_per_axis, c.resolution_m);
    case sc::Origin::Kind::corner:
      return ref::GridGeometry::from_origin(c.voxels_per_axis, c.resolution_m);
    case sc::Origin::Kind::point:
      return ref::GridGeometry::with_min_corner(c.voxels_per_axis, c.resolution_m,
                                                c.origin.min_corner_m);
  }
  return {};
}

struct DeviceSetup {
  std::string name;
  Eigen::Isometry3d pose;
  float weight = 1.0f;
};

Eigen::Isometry3d pose(double angle_deg, const Eigen::Vector3d& axis, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle_deg * M_PI / 180.0, axis.normalized()).toRotationMatrix();
  T.translation() = t;
  return T;
}

/// Two devices, turned and shifted differently, trusted differently.
std::vector<DeviceSetup> two_devices() {
  return {{"front", pose(30.0, Eigen::Vector3d::UnitZ(), {0.3, -0.2, 0.15}), 0.3f},
          {"side", pose(50.0, Eigen::Vector3d(1.0, 1.0, 0.0), {-0.1, 0.25, -0.3}), 1.7f}};
}

/// A device's pose in a cycle: devices drift, so the pipeline must use each cycle's pose.
Eigen::Isometry3d pose_in_cycle(const DeviceSetup& d, int cycle) {
  return Eigen::Translation3d(0.0137 * cycle, -0.0071 * cycle, 0.0093 * cycle) * d.pose;
}

constexpr double kBoundaryMargin_m = 1e-4;
constexpr int kClusters = 300;

/// What one device reports per cycle.
struct CloudShape {
  int clustered = 2500;  // around the shared cluster centres: several points per voxel
  int scattered = 4500;  // uniform over the grid: mostly one point per voxel, many voxels
  int non_finite = 40;   // NaN, +Inf or -Inf in one or more coordinates
  int outside = 40;      // beyond a face of the grid
};

Eigen::Vector3d draw3(std::mt19937& rng, auto& distribution) {
  const double x = distribution(rng);  // one statement each: a fixed order of draws
  const double y = distribution(rng);
  const double z = distribution(rng);
  return {x, y, z};
}

/// Cluster centres, at least four voxels inside the grid.
std::vector<Eigen::Vector3d> cluster_centres(const ref::GridGeometry& g, int count,
                                             std::mt19937& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  const Eigen::Vector3d lo = g.min_corner_m + Eigen::Vector3d::Constant(4 * g.resolution_m);
  const Eigen::Vector3d extent = Eigen::Vector3d::Constant((g.n - 8) * g.resolution_m);
  std::vector<Eigen::Vector3d> c;
  for (int i = 0; i < count; ++i) c.push_back(lo + extent.cwiseProduct(draw3(rng, unit)));
  return c;
}

Eigen::Vector3f to_sensor(const Eigen::Isometry3d& T_world_sensor, const Eigen::Vector3d& p_world) {
  return (T_world_sensor.inverse() * p_world).cast<float>();
}

/// Draws world points until one whose reported (float, sensor-frame) coordinates land, by the
/// reference's reckoning, at least kBoundaryMargin_m from every voxel boundary.
template <class Draw>
Eigen::Vector3f away_from_boundaries(const ref::GridGeometry& g, const Eigen::Isometry3d& T,
                                     const Draw& draw) {
  for (;;) {
    const Eigen::Vector3f p = to_sensor(T, draw());
    if (g.distance_to_boundary(ref::place(g, T, p).p_world) >= kBoundaryMargin_m) return p;
  }
}

/// The points a device at pose T reports in one cycle (sensor frame), shuffled so that dropped
/// points come between kept ones.
std::vector<Eigen::Vector3f> make_cloud(const ref::GridGeometry& g, const Eigen::Isometry3d& T,
                                        std::span<const Eigen::Vector3d> centres,
                                        const CloudShape& shape, std::mt19937& rng) {
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::normal_distribution<double> jitter(0.0, 0.4 * g.resolution_m);
  std::uniform_int_distribution<std::size_t> pick(0, centres.size() - 1);
  std::uniform_int_distribution<int> axis(0, 2), mask(1, 7), kind(0, 2);
  const Eigen::Vector3d lo = g.min_corner_m, hi = g.max_corner_m();
  const auto inside = [&] {
    return Eigen::Vector3d(lo + (hi - lo).cwiseProduct(draw3(rng, unit)));
  };

  std::vector<Eigen::Vector3f> points;
  for (int i = 0; i < shape.clustered; ++i) {
    points.push_back(away_from_boundaries(g, T, [&] {
      const Eigen::Vector3d& c = centres[pick(rng)];
      return Eigen::Vector3d(c + draw3(rng, jitter));
    }));
  }
  for (int i = 0; i < shape.scattered; ++i) points.push_back(away_from_boundaries(g, T, inside));
  for (int i = 0; i < shape.outside; ++i) {
    points.push_back(away_from_boundaries(g, T, [&] {
      Eigen::Vector3d p = inside();
      const int a = axis(rng);
      const double gap = 0.01 + 0.5 * unit(rng);
      p[a] = unit(rng) < 0.5 ? lo[a] - gap : hi[a] + gap;
      return p;
    }));
  }
  constexpr float kBad[] = {std::numeric_limits<float>::quiet_NaN(),
                            std::numeric_limits<float>::infinity(),
                            -std::numeric_limits<float>::infinity()};
  for (int i = 0; i < shape.non_finite; ++i) {
    Eigen::Vector3f p = to_sensor(T, inside());
    const int m = mask(rng);
    for (int a = 0; a < 3; ++a) {
      if ((m >> a & 1) != 0) p[a] = kBad[kind(rng)];
    }
    points.push_back(p);
  }
  std::shuffle(points.begin(), points.end(), rng);
  return points;
}

/// A frame whose columns the test owns: x, y, z (sensor frame) and typed value columns.
class OwnedFrame {
 public:
  explicit OwnedFrame(std::span<const Eigen::Vector3f> points) {
    for (const Eigen::Vector3f& p : points) {
      x_.push_back(p.x());
      y_.push_back(p.y());
      z_.push_back(p.z());
    }
  }
  template <class T>
  void add_column(std::string name, const std::vector<T>& values) {
    Column c{std::move(name), sc::field_type_of<T>(),
             std::vector<std::byte>(values.size() * sizeof(T))};
    std::memcpy(c.bytes.data(), values.data(), c.bytes.size());
    extra_.push_back(std::move(c));
  }
  /// The frame to submit; its data stays valid while this object lives unchanged.
  sc::PointFrame frame(std::uint64_t sequence) {
    columns_ = {{"x", sc::FieldType::f32, x_.data()},
                {"y", sc::FieldType::f32, y_.data()},
                {"z", sc::FieldType::f32, z_.data()}};
    for (const Column& c : extra_) columns_.push_back({c.name, c.type, c.bytes.data()});
    return {static_cast<double>(sequence) * 0.1, sequence, x_.size(), columns_};
  }

 private:
  struct Column {
    std::string name;
    sc::FieldType type;
    std::vector<std::byte> bytes;
  };
  std::vector<float> x_, y_, z_;
  std::vector<Column> extra_;
  std::vector<sc::FrameColumn> columns_;
};

std::vector<sc::FieldDecl> xyz_and(std::vector<sc::FieldDecl> extra) {
  std::vector<sc::FieldDecl> f = sc::xyz_fields();
  f.insert(f.end(), extra.begin(), extra.end());
  return f;
}

/// A SensorCloud and the devices it reads (which it does not own).
class Rig {
 public:
  Rig(const sc::GridConfig& grid, const sc::PipelineOptions& options) : cloud_(grid, options) {}

  sc::Device& add_device(const DeviceSetup& d, std::vector<sc::FieldDecl> fields) {
    devices_.push_back(std::make_unique<sc::Device>(d.name, std::move(fields), d.pose));
    devices_.back()->set_weight(d.weight);
    cloud_.add_device(*devices_.back());
    return *devices_.back();
  }
  sc::Device& device(std::size_t i) { return *devices_[i]; }
  sc::SensorCloud& cloud() { return cloud_; }
  const sc::Pipeline& pipeline() const { return cloud_.pipeline(); }
  std::string label() const { return std::to_string(pipeline().threads()) + " thread(s)"; }

 private:
  std::vector<std::unique_ptr<sc::Device>> devices_;  // declared first: they outlive the cloud
  sc::SensorCloud cloud_;
};

/// One pipeline per thread count under test.
std::vector<std::unique_ptr<Rig>> rigs_for(const sc::GridConfig& grid,
                                           sc::PipelineOptions options = {}) {
  std::vector<std::unique_ptr<Rig>> rigs;
  for (int threads : {1, 2}) {
    options.threads = threads;
    rigs.push_back(std::make_unique<Rig>(grid, options));
  }
  return rigs;
}

// --- comparisons with the reference ----------------------------------------------------------

/// Each (device, inserter) pair's counts of the last cycle, and since build, equal the reference's.
void expect_counts(const sc::Pipeline& p, std::span<const ref::FrameCounts> cycle,
                   std::span<const ref::FrameCounts> total) {
  const auto stats = p.inserter_stats();
  ASSERT_EQ(stats.size(), cycle.size());
  for (std::size_t i = 0; i < stats.size(); ++i) {
    SCOPED_TRACE(stats[i].device + "/" + stats[i].module);
    const sc::InsertCounts& c = stats[i].cycle;
    EXPECT_EQ(c.frames, 1u);
    EXPECT_EQ(c.frames_rejected, 0u);
    EXPECT_EQ(c.points, cycle[i].points);
    EXPECT_EQ(c.inserted, cycle[i].inserted);
    EXPECT_EQ(c.non_finite, cycle[i].non_finite);
    EXPECT_EQ(c.out_of_grid, cycle[i].out_of_grid);
    EXPECT_EQ(c.not_placed, 0u);
    EXPECT_EQ(c.overflow, cycle[i].overflow);
    EXPECT_EQ(stats[i].total.points, total[i].points);
    EXPECT_EQ(stats[i].total.inserted, total[i].inserted);
    EXPECT_EQ(stats[i].total.non_finite, total[i].non_finite);
    EXPECT_EQ(stats[i].total.out_of_grid, total[i].out_of_grid);
    EXPECT_EQ(stats[i].total.overflow, total[i].overflow);
  }
}

/// The voxels the last cycle touched are exactly those the reference's points landed in.
void expect_active_set(const sc::Pipeline& p, const ref::ReferenceModel& r) {
  std::set<ref::VoxelKey> active;
  std::size_t visits = 0;
  p.for_each_active([&](sc::VoxelIndex v) {
    active.insert(key_of(v));
    ++visits;
  });
  EXPECT_EQ(visits, active.size()) << "for_each_active visited a voxel twice";
  EXPECT_EQ(p.active_voxels(), active.size());
  Mismatches missing, extra;
  for (const auto& [k, obs] : r.frame()) {
    if (active.count(k) == 0)
      missing.add(describe(k) + " (" + std::to_string(obs.size()) + " values)");
  }
  for (const ref::VoxelKey& k : active) {
    if (r.frame().count(k) == 0) extra.add(describe(k));
  }
  EXPECT_EQ(missing.count(), 0u) << "voxels the reference fills but the model did not touch:\n"
                                 << missing.text();
  EXPECT_EQ(extra.count(), 0u) << "voxels the model touched but no reference point landed in:\n"
                               << extra.text();
}

using Expected = std::function<ref::Value(const Observations&)>;

/// Field `field` (of library type Out) on every active voxel equals expected(the voxel's values).
template <class Out>
void expect_field(const sc::Pipeline& p, const ref::ReferenceModel& r, const std::string& field,
                  const Expected& expected, double tolerance) {
  Mismatches bad;
  p.for_each_active([&](sc::VoxelIndex v) {
    const auto it = r.frame().find(key_of(v));
    if (it == r.frame().end()) return;  // reported by expect_active_set()
    const std::optional<Out> got = p.value<Out>(field, v);
    if (!got) {
      bad.add(describe(it->first) + ": no value");
      return;
    }
    const ref::Value want = expected(it->second), have = to_value(*got);
    for (std::size_t c = 0; c < width_of<Out>(); ++c) {
      if (!agrees(want[c], have[c], tolerance)) {
        bad.add(describe(it->first) + " with " + std::to_string(it->second.size()) +
                " values: expected " + describe(want, width_of<Out>()) + ", got " +
                describe(have, width_of<Out>()));
        break;
      }
    }
  });
  EXPECT_EQ(bad.count(), 0u) << "field '" << field << "' (" << type_name<Out>()
                             << ") differs from the reference on " << bad.count() << " voxels:\n"
                             << bad.text();
}

/// Fields x, y, z hold the three components of expected(the voxel's values).
void expect_xyz(const sc::Pipeline& p, const ref::ReferenceModel& r, const Expected& expected) {
  static const std::array<std::string, 3> kAxes = {"x", "y", "z"};
  for (std::size_t c = 0; c < 3; ++c) {
    expect_field<float>(
        p, r, kAxes[c],
        [&](const Observations& o) {
          return ref::Value{expected(o)[c], 0.0, 0.0};
        },
        kFloatTolerance);
  }
}

/// Every voxel of the grid holds the reference's log-odds: within tolerance where any cycle
/// touched it, 0 (p = 0.5, unknown) elsewhere where its block exists.
void expect_log_odds(const sc::Pipeline& p, const ref::ReferenceModel& r,
                     const std::string& field) {
  Mismatches bad;
  const int n = p.grid().n();
  for (int z = 0; z < n; ++z) {
    for (int y = 0; y < n; ++y) {
      for (int x = 0; x < n; ++x) {
        const ref::VoxelKey k{x, y, z};
        const std::optional<float> got = p.value<float>(field, index_of(k));
        const auto it = r.log_odds().find(k);
        if (it == r.log_odds().end()) {
          if (got && *got != 0.0f)
            bad.add(describe(k) + " was never touched but holds " + std::to_string(*got));
        } else if (!got) {
          bad.add(describe(k) + ": no value, expected " + std::to_string(it->second));
        } else if (!agrees(it->second, *got, kLogOddsTolerance)) {
          bad.add(describe(k) + ": expected " + std::to_string(it->second) + ", got " +
                  std::to_string(*got));
        }
      }
    }
  }
  EXPECT_EQ(bad.count(), 0u) << "log-odds field '" << field << "' differs from the reference on "
                             << bad.count() << " voxels:\n"
                             << bad.text();
}

enum class Extent { active_voxels, whole_grid };

/// Two pipelines built and fed alike hold the same model bit for bit: the same active voxels in
/// the same order, the same bytes in every field.
void expect_identical_models(const sc::Pipeline& a, const sc::Pipeline& b, Extent extent) {
  std::vector<sc::VoxelIndex> active_a, active_b;
  a.for_each_active([&](sc::VoxelIndex v) { active_a.push_back(v); });
  b.for_each_active([&](sc::VoxelIndex v) { active_b.push_back(v); });
  EXPECT_TRUE(active_a == active_b)
      << "active voxels differ: " << active_a.size() << " vs " << active_b.size();
  ASSERT_EQ(a.fields().size(), b.fields().size());

  std::vector<sc::VoxelIndex> voxels = active_a;
  if (extent == Extent::whole_grid) {
    voxels.clear();
    const int n = a.grid().n();
    for (int z = 0; z < n; ++z) {
      for (int y = 0; y < n; ++y) {
        for (int x = 0; x < n; ++x) voxels.push_back({x, y, z});
      }
    }
  }
  for (const sc::FieldInfo& f : a.fields()) {
    Mismatches bad;
    sc::visit_field_type(f.type, [&](auto tag) {
      using T = decltype(tag);
      for (const sc::VoxelIndex& v : voxels) {
        const std::optional<T> va = a.value<T>(f.name, v), vb = b.value<T>(f.name, v);
        if (va.has_value() != vb.has_value() || (va && std::memcmp(&*va, &*vb, sizeof(T)) != 0)) {
          bad.add(describe(key_of(v)));
        }
      }
    });
    EXPECT_EQ(bad.count(), 0u) << "field '" << f.name << "' differs between " << a.threads()
                               << " and " << b.threads() << " threads at:\n"
                               << bad.text();
  }
}

/// The clouds exercise what they should: many voxels with several values, many with values from
/// both devices, and enough active voxels that finalize splits its work over two threads.
void expect_clouds_exercise_the_model(const ref::ReferenceModel& r) {
  std::size_t several = 0, both = 0;
  for (const auto& [k, obs] : r.frame()) {
    several += obs.size() >= 3;
    const auto from = [&](int d) {
      return std::any_of(obs.begin(), obs.end(),
                         [&](const ref::Observation& o) { return o.device == d; });
    };
    both += from(0) && from(1);
  }
  EXPECT_GE(several, 500u);
  EXPECT_GE(both, 500u);
  EXPECT_GT(r.frame().size(), 2u * 4096u);
}

// --- the experiment ----------------------------------------------------------------------------

struct ExperimentSpec {
  std::uint32_t seed = 1;
  Spread spread = Spread::wide;
  int cycles = 2;
  ref::LogOddsParams log_odds{};
  sc::PipelineOptions options{};  // its capacities; threads are set per run
};

bool has_persistent_field(const sc::Pipeline& p) {
  return std::any_of(p.fields().begin(), p.fields().end(),
                     [](const sc::FieldInfo& f) { return f.lifetime == sc::Lifetime::persistent; });
}

/// Feeds one device's frame to the reference as Inserter hands it to the model: world positions
/// (PointsInserter), hits (HitsInserter) or the frame's "v" column (ValueInserter).
template <class Inserter, class T>
ref::FrameCounts feed_reference(ref::ReferenceModel& r, int device,
                                const Eigen::Isometry3d& T_world_sensor, double weight,
                                std::span<const Eigen::Vector3f> points,
                                const std::vector<T>& values) {
  if constexpr (std::is_same_v<Inserter, sc::PointsInserter>) {
    return r.insert_positions(device, T_world_sensor, weight, points);
  } else {
    std::vector<ref::Value> v;
    for (const T& value : values) {
      v.push_back(std::is_same_v<Inserter, sc::HitsInserter> ? ref::Value{1.0, 0.0, 0.0}
                                                             : to_value(value));
    }
    return r.insert(device, T_world_sensor, weight, points, v);
  }
}

struct Outcome {
  ref::ReferenceModel reference;         // after the last cycle
  std::vector<ref::FrameCounts> totals;  // per device, all cycles
};

using RegisterAggregator = std::function<void(sc::SensorCloud&)>;
using Check = std::function<void(const sc::Pipeline&, const ref::ReferenceModel&)>;

/// Two devices, each with one Inserter (their frames carry x, y, z and a column "v" of T), the
/// aggregator that `register_aggregator` adds, and spec.cycles cycles of fresh clouds. After
/// each cycle, on the 1- and on the 2-thread pipeline: the drop counts and the active set match
/// the reference, then check(pipeline, reference); and the two pipelines hold the same model.
template <class Inserter, class T = float>
Outcome run_experiment(const Scenario& scenario, const ExperimentSpec& spec,
                       const RegisterAggregator& register_aggregator, const Check& check) {
  const ref::GridGeometry g = geometry_of(scenario.grid);
  std::mt19937 rng(spec.seed);
  const std::vector<Eigen::Vector3d> centres = cluster_centres(g, kClusters, rng);
  const std::vector<DeviceSetup> devices = two_devices();

  std::vector<std::unique_ptr<Rig>> rigs = rigs_for(scenario.grid, spec.options);
  for (auto& rig : rigs) {
    for (const DeviceSetup& d : devices) {
      rig->add_device(d, xyz_and({{"v", sc::field_type_of<T>()}}))
          .template register_inserter<Inserter>();
    }
    register_aggregator(rig->cloud());
    rig->cloud().build_pipeline();
  }

  const ref::Capacity capacity{spec.options.block_capacity, spec.options.active_capacity,
                               has_persistent_field(rigs.front()->pipeline())};
  const bool capped = spec.options.block_capacity != sc::PipelineOptions{}.block_capacity ||
                      spec.options.active_capacity != sc::PipelineOptions{}.active_capacity;
  Outcome out{ref::ReferenceModel(g, spec.log_odds, capacity),
              std::vector<ref::FrameCounts>(devices.size())};
  ref::ReferenceModel& reference = out.reference;
  for (int cycle = 0; cycle < spec.cycles; ++cycle) {
    SCOPED_TRACE("cycle " + std::to_string(cycle));
    reference.begin_cycle();
    std::vector<OwnedFrame> frames;
    std::vector<ref::FrameCounts> counts;
    std::vector<Eigen::Isometry3d> poses;
    for (std::size_t d = 0; d < devices.size(); ++d) {
      poses.push_back(pose_in_cycle(devices[d], cycle));
      const std::vector<Eigen::Vector3f> points =
          make_cloud(g, poses[d], centres, CloudShape{}, rng);
      const std::vector<T> values = random_values<T>(points.size(), rng, spec.spread);
      counts.push_back(feed_reference<Inserter>(reference, static_cast<int>(d), poses[d],
                                                devices[d].weight, points, values));
      out.totals[d].points += counts[d].points;
      out.totals[d].inserted += counts[d].inserted;
      out.totals[d].non_finite += counts[d].non_finite;
      out.totals[d].out_of_grid += counts[d].out_of_grid;
      out.totals[d].overflow += counts[d].overflow;
      frames.emplace_back(points);
      frames.back().add_column("v", values);
    }
    reference.end_cycle();
    if (cycle == 0 && !capped) expect_clouds_exercise_the_model(reference);

    std::vector<sc::PointFrame> submitted;
    for (std::size_t d = 0; d < frames.size(); ++d)
      submitted.push_back(frames[d].frame(static_cast<std::uint64_t>(cycle)));
    for (auto& rig : rigs) {
      SCOPED_TRACE(rig->label());
      for (std::size_t d = 0; d < devices.size(); ++d) {
        rig->device(d).set_pose(poses[d]);
        rig->device(d).submit(submitted[d]);
      }
      rig->cloud().execute_pipeline();
      expect_counts(rig->pipeline(), counts, out.totals);
      expect_active_set(rig->pipeline(), reference);
      check(rig->pipeline(), reference);
    }
    expect_identical_models(rigs[0]->pipeline(), rigs[1]->pipeline(), Extent::active_voxels);
  }
  return out;
}

/// Aggregator A over field "v" of type T (written by ValueInserter<T>) matches
/// expected(the voxel's values) on every active voxel.
template <class A, class T>
void check_aggregator(const Scenario& scenario, const ExperimentSpec& spec,
                      const Expected& expected, double tolerance, const A& aggregator = {}) {
  SCOPED_TRACE(std::string(A::name) + " of " + type_name<T>());
  run_experiment<ValueInserter<T>, T>(
      scenario, spec, [&](sc::SensorCloud& c) { c.register_aggregator<A>({"v"}, aggregator); },
      [&](const sc::Pipeline& p, const ref::ReferenceModel& r) {
        expect_field<typename A::template Output<T>>(p, r, "v", expected, tolerance);
      });
}

ref::Value count_of(const Observations& o) {
  return {static_cast<double>(ref::count(o)), 0.0, 0.0};
}
ref::Value min_of(const Observations& o) {
  return {ref::minimum(o), 0.0, 0.0};
}
ref::Value max_of(const Observations& o) {
  return {ref::maximum(o), 0.0, 0.0};
}

// --- the tests -----------------------------------------------------------------------------------

class AggregatorReferenceTest : public ::testing::TestWithParam<Scenario> {};

TEST_P(AggregatorReferenceTest, MeanOfWorldPositionsMatchesReference) {
  // Listing 1's use: the x, y, z that PointsInserter writes, moved by each device's pose, fused by
  // one mean (the devices' different trust must not matter).
  run_experiment<sc::PointsInserter>(
      GetParam(), {.seed = 101},
      [](sc::SensorCloud& c) {
        c.register_aggregator<sc::Mean>({"x", "y", "z"});
      },
      [](const sc::Pipeline& p, const ref::ReferenceModel& r) { expect_xyz(p, r, ref::mean); });
}

TEST_P(AggregatorReferenceTest, MeanMatchesReferenceForF32F64AndVec3f) {
  const ExperimentSpec spec{.seed = 102, .spread = Spread::narrow};
  check_aggregator<sc::Mean, float>(GetParam(), spec, ref::mean, kFloatTolerance);
  check_aggregator<sc::Mean, double>(GetParam(), spec, ref::mean,
                                     kDoubleTolerance);  // sums in double
  check_aggregator<sc::Mean, sc::Vec3f>(GetParam(), spec, ref::mean, kFloatTolerance);
}

TEST_P(AggregatorReferenceTest, CountMatchesReferenceForEveryValueType) {
  const ExperimentSpec spec{.seed = 103};
  check_aggregator<sc::Count, float>(GetParam(), spec, count_of, kExact);
  check_aggregator<sc::Count, double>(GetParam(), spec, count_of, kExact);
  check_aggregator<sc::Count, std::int32_t>(GetParam(), spec, count_of, kExact);
  check_aggregator<sc::Count, std::uint8_t>(GetParam(), spec, count_of, kExact);
  check_aggregator<sc::Count, std::uint16_t>(GetParam(), spec, count_of, kExact);
  check_aggregator<sc::Count, std::uint32_t>(GetParam(), spec, count_of, kExact);
  check_aggregator<sc::Count, sc::Vec3f>(GetParam(), spec, count_of, kExact);
}

TEST_P(AggregatorReferenceTest, MinMatchesReferenceExactlyAndSkipsNaN) {
  // Float values include NaN, which carries no reading: a voxel of NaNs only has no minimum.
  const ExperimentSpec spec{.seed = 104};
  check_aggregator<sc::Min, float>(GetParam(), spec, min_of, kExact);
  check_aggregator<sc::Min, double>(GetParam(), spec, min_of, kExact);
  check_aggregator<sc::Min, std::int32_t>(GetParam(), spec, min_of, kExact);
  check_aggregator<sc::Min, std::uint8_t>(GetParam(), spec, min_of, kExact);
  check_aggregator<sc::Min, std::uint16_t>(GetParam(), spec, min_of, kExact);
  check_aggregator<sc::Min, std::uint32_t>(GetParam(), spec, min_of, kExact);
}

TEST_P(AggregatorReferenceTest, MaxMatchesReferenceExactlyAndSkipsNaN) {
  const ExperimentSpec spec{.seed = 105};
  check_aggregator<sc::Max, float>(GetParam(), spec, max_of, kExact);
  check_aggregator<sc::Max, double>(GetParam(), spec, max_of, kExact);
  check_aggregator<sc::Max, std::int32_t>(GetParam(), spec, max_of, kExact);
  check_aggregator<sc::Max, std::uint8_t>(GetParam(), spec, max_of, kExact);
  check_aggregator<sc::Max, std::uint16_t>(GetParam(), spec, max_of, kExact);
  check_aggregator<sc::Max, std::uint32_t>(GetParam(), spec, max_of, kExact);
}

TEST_P(AggregatorReferenceTest, LatestIsTheLastValueInDeviceThenFrameOrder) {
  // Insertion order: devices in registration order, each frame's points in order. NaN is a
  // value like any other here.
  const ExperimentSpec spec{.seed = 106};
  check_aggregator<sc::Latest, float>(GetParam(), spec, ref::latest, kExact);
  check_aggregator<sc::Latest, double>(GetParam(), spec, ref::latest, kExact);
  check_aggregator<sc::Latest, std::int32_t>(GetParam(), spec, ref::latest, kExact);
  check_aggregator<sc::Latest, std::uint8_t>(GetParam(), spec, ref::latest, kExact);
  check_aggregator<sc::Latest, std::uint16_t>(GetParam(), spec, ref::latest, kExact);
  check_aggregator<sc::Latest, std::uint32_t>(GetParam(), spec, ref::latest, kExact);
  check_aggregator<sc::Latest, sc::Vec3f>(GetParam(), spec, ref::latest, kExact);
}

TEST_P(AggregatorReferenceTest, TrustMeanWeighsEachValueByItsDevicesTrust) {
  // Devices trusted 0.3 and 1.7 share many voxels. f64 must keep double precision: its weighted
  // sum and its sum of weights are both kept in double.
  const ExperimentSpec spec{.seed = 107, .spread = Spread::narrow};
  {
    SCOPED_TRACE("trust_mean of world positions");
    run_experiment<sc::PointsInserter>(
        GetParam(), spec,
        [](sc::SensorCloud& c) {
          c.register_aggregator<sc::TrustMean>({"x", "y", "z"});
        },
        [](const sc::Pipeline& p, const ref::ReferenceModel& r) {
          expect_xyz(p, r, ref::trust_mean);
        });
  }
  check_aggregator<sc::TrustMean, float>(GetParam(), spec, ref::trust_mean, kFloatTolerance);
  check_aggregator<sc::TrustMean, double>(GetParam(), spec, ref::trust_mean, kDoubleTolerance);
  check_aggregator<sc::TrustMean, sc::Vec3f>(GetParam(), spec, ref::trust_mean, kFloatTolerance);
}

TEST_P(AggregatorReferenceTest, LogOddsOfHitsAccumulatesAcrossCyclesUpToTheClamp) {
  // HitsInserter marks every point a hit; the same clusters are hit cycle after cycle, so their
  // voxels climb to the upper clamp, while voxels no longer touched keep their log-odds.
  const ExperimentSpec spec{.seed = 108, .cycles = 6};
  const Outcome out = run_experiment<sc::HitsInserter>(
      GetParam(), spec,
      [](sc::SensorCloud& c) { c.register_aggregator<sc::LogOddsOccupancy>({"occupancy"}); },
      [](const sc::Pipeline& p, const ref::ReferenceModel& r) {
        expect_log_odds(p, r, "occupancy");
      });
  const double l_max = ref::logit(ref::LogOddsParams{}.clamp_max);
  const auto clamped =
      std::count_if(out.reference.log_odds().begin(), out.reference.log_odds().end(),
                    [&](const auto& kv) { return kv.second == l_max; });
  EXPECT_GE(clamped, 50) << "too few voxels reach the clamp for the test to check it";
}

TEST_P(AggregatorReferenceTest, LogOddsUpdatesAVoxelOncePerCycleAndAHitWins) {
  // Occupancy values are mostly 0 (miss) with some non-zero (hit): a voxel with any hit in a
  // cycle takes one hit update, however many values it got; one with only misses takes one miss.
  // Non-default probabilities, to check registration prepares them.
  ExperimentSpec spec{.seed = 109, .spread = Spread::mostly_zero, .cycles = 6};
  spec.log_odds = {.prob_hit = 0.8, .prob_miss = 0.3, .clamp_min = 0.15, .clamp_max = 0.95};
  sc::LogOddsOccupancy occupancy;
  occupancy.prob_hit = spec.log_odds.prob_hit;
  occupancy.prob_miss = spec.log_odds.prob_miss;
  occupancy.clamp_min = spec.log_odds.clamp_min;
  occupancy.clamp_max = spec.log_odds.clamp_max;
  const Outcome out = run_experiment<ValueInserter<std::uint8_t>, std::uint8_t>(
      GetParam(), spec,
      [&](sc::SensorCloud& c) { c.register_aggregator<sc::LogOddsOccupancy>({"v"}, occupancy); },
      [](const sc::Pipeline& p, const ref::ReferenceModel& r) { expect_log_odds(p, r, "v"); });
  const auto& lo = out.reference.log_odds();
  EXPECT_GE(std::count_if(lo.begin(), lo.end(), [](const auto& kv) { return kv.second < 0.0; }),
            1000);
  EXPECT_GE(std::count_if(lo.begin(), lo.end(), [](const auto& kv) { return kv.second > 0.0; }),
            1000);
}

TEST_P(AggregatorReferenceTest, DroppedPointsAreCountedByCause) {
  // run_experiment compares every cycle's and the running counts with the reference; here, that
  // the clouds really carry both kinds of dropped point, on every device.
  const Outcome out = run_experiment<ValueInserter<float>, float>(
      GetParam(), {.seed = 110},
      [](sc::SensorCloud& c) { c.register_aggregator<sc::Count>({"v"}); },
      [](const sc::Pipeline& p, const ref::ReferenceModel& r) {
        expect_field<std::uint32_t>(p, r, "v", count_of, kExact);
      });
  for (const ref::FrameCounts& t : out.totals) {
    EXPECT_GT(t.non_finite, 0u);
    EXPECT_GT(t.out_of_grid, 0u);
    EXPECT_EQ(t.overflow, 0u);
    EXPECT_EQ(t.points, t.inserted + t.non_finite + t.out_of_grid);
  }
}

TEST_P(AggregatorReferenceTest, PointsBeyondTheActiveSetCapacityOverflowFirstComeFirstServed) {
  // About 10800 voxels are touched per cycle, 6000 fit: points into voxels already active are
  // kept, points into new voxels are dropped as overflow once the set is full, in insertion
  // order (the insert switches from its unchecked to its checked path on the way).
  ExperimentSpec spec{.seed = 114};
  spec.options.active_capacity = 6000;
  const Outcome out = run_experiment<ValueInserter<float>, float>(
      GetParam(), spec, [](sc::SensorCloud& c) { c.register_aggregator<sc::Latest>({"v"}); },
      [](const sc::Pipeline& p, const ref::ReferenceModel& r) {
        EXPECT_EQ(p.active_voxels(), 6000u);
        expect_field<float>(p, r, "v", ref::latest, kExact);
      });
  EXPECT_GT(out.totals[1].overflow, 1000u) << "the second device should find the active set full";
}

TEST_P(AggregatorReferenceTest, PointsBeyondTheBlockPoolOverflowAndIdleBlocksAreReclaimed) {
  // 600 of the grid's 4096 blocks, three cycles over fresh clouds: without a persistent field a
  // block the current cycle has not touched holds nothing, so the pool must give it to new
  // blocks rather than overflow -- only the blocks this cycle touches count.
  ExperimentSpec spec{.seed = 115, .cycles = 3};
  spec.options.block_capacity = 600;
  const Outcome out = run_experiment<ValueInserter<std::uint16_t>, std::uint16_t>(
      GetParam(), spec, [](sc::SensorCloud& c) { c.register_aggregator<sc::Count>({"v"}); },
      [](const sc::Pipeline& p, const ref::ReferenceModel& r) {
        expect_field<std::uint32_t>(p, r, "v", count_of, kExact);
      });
  EXPECT_GT(out.totals[0].overflow, 1000u);
}

TEST_P(AggregatorReferenceTest, PointsBeyondTheBlockPoolOverflowAndPersistentBlocksStay) {
  // With a persistent field (log-odds) blocks are never returned: the pool fills over the cycles
  // and points into blocks not yet held overflow, while held blocks keep their log-odds.
  ExperimentSpec spec{.seed = 116, .cycles = 3};
  spec.options.block_capacity = 600;
  const Outcome out = run_experiment<sc::HitsInserter>(
      GetParam(), spec,
      [](sc::SensorCloud& c) { c.register_aggregator<sc::LogOddsOccupancy>({"occupancy"}); },
      [](const sc::Pipeline& p, const ref::ReferenceModel& r) {
        expect_log_odds(p, r, "occupancy");
      });
  EXPECT_GT(out.totals[0].overflow, 1000u);
}

/// A frame field at a voxel the last cycle did not touch reads as no value: NaN for floats, 0
/// for integers. With a persistent field in the model the voxel's block stays, so the value is
/// there to read; without one the block may have gone back to the pool (no value at all).
template <class T>
bool reads_as_no_value(const std::optional<T>& v, bool block_kept) {
  if (!v) return !block_kept;
  if constexpr (std::is_floating_point_v<T>) {
    return std::isnan(*v);
  } else {
    return *v == T{0};
  }
}

/// Two cycles on one device with PointsInserter (x, y, z: mean), value inserters for "w" (u16:
/// count) and "i" (i32: latest), and, with_log_odds, HitsInserter (occupancy: log-odds). The
/// second cycle's clusters are half the first's, half new. After it, voxels touched in cycle 2
/// hold cycle 2's values only; voxels touched only in cycle 1 read as no value in every frame
/// field, and keep their log-odds.
void check_frame_fields_across_cycles(const Scenario& scenario, bool with_log_odds) {
  const ref::GridGeometry g = geometry_of(scenario.grid);
  std::mt19937 rng(with_log_odds ? 111 : 112);
  const std::vector<Eigen::Vector3d> centres_1 = cluster_centres(g, kClusters, rng);
  std::vector<Eigen::Vector3d> centres_2(centres_1.begin(), centres_1.begin() + kClusters / 2);
  for (const Eigen::Vector3d& c : cluster_centres(g, kClusters / 2, rng)) centres_2.push_back(c);
  const DeviceSetup cam = two_devices().front();

  std::vector<std::unique_ptr<Rig>> rigs = rigs_for(scenario.grid);
  for (auto& rig : rigs) {
    sc::Device& d =
        rig->add_device(cam, xyz_and({{"w", sc::FieldType::u16}, {"i", sc::FieldType::i32}}));
    d.register_inserter<sc::PointsInserter>();
    if (with_log_odds) d.register_inserter<sc::HitsInserter>();
    d.register_inserter<ValueInserter<std::uint16_t, "w">>();
    d.register_inserter<ValueInserter<std::int32_t, "i">>();
    rig->cloud()
        .register_aggregator<sc::Mean>({"x", "y", "z"})
        .register_aggregator<sc::Count>({"w"})
        .register_aggregator<sc::Latest>({"i"});
    if (with_log_odds) rig->cloud().register_aggregator<sc::LogOddsOccupancy>({"occupancy"});
    rig->cloud().build_pipeline();
  }

  ref::ReferenceModel xyz(g), hits(g), w(g), i(g);
  std::set<ref::VoxelKey> touched_in_cycle_1;
  for (int cycle = 0; cycle < 2; ++cycle) {
    SCOPED_TRACE("cycle " + std::to_string(cycle));
    const Eigen::Isometry3d T = pose_in_cycle(cam, cycle);
    const std::vector<Eigen::Vector3f> points =
        make_cloud(g, T, cycle == 0 ? centres_1 : centres_2, CloudShape{}, rng);
    const std::vector<std::uint16_t> w_values =
        random_values<std::uint16_t>(points.size(), rng, Spread::wide);
    const std::vector<std::int32_t> i_values =
        random_values<std::int32_t>(points.size(), rng, Spread::wide);
    for (ref::ReferenceModel* r : {&xyz, &hits, &w, &i}) r->begin_cycle();
    xyz.insert_positions(0, T, cam.weight, points);
    feed_reference<sc::HitsInserter>(hits, 0, T, cam.weight, points, w_values);
    feed_reference<ValueInserter<std::uint16_t, "w">>(w, 0, T, cam.weight, points, w_values);
    feed_reference<ValueInserter<std::int32_t, "i">>(i, 0, T, cam.weight, points, i_values);
    for (ref::ReferenceModel* r : {&xyz, &hits, &w, &i}) r->end_cycle();

    OwnedFrame frame(points);
    frame.add_column("w", w_values);
    frame.add_column("i", i_values);
    const sc::PointFrame submitted = frame.frame(static_cast<std::uint64_t>(cycle));
    for (auto& rig : rigs) {
      SCOPED_TRACE(rig->label());
      rig->device(0).set_pose(T);
      rig->device(0).submit(submitted);
      rig->cloud().execute_pipeline();
      const sc::Pipeline& p = rig->pipeline();
      expect_active_set(p, xyz);
      expect_xyz(p, xyz, ref::mean);
      expect_field<std::uint32_t>(p, w, "w", count_of, kExact);
      expect_field<std::int32_t>(p, i, "i", ref::latest, kExact);
      if (with_log_odds) expect_log_odds(p, hits, "occupancy");
      if (cycle == 0) continue;

      Mismatches stale;
      std::size_t only_in_cycle_1 = 0;
      for (const ref::VoxelKey& k : touched_in_cycle_1) {
        if (xyz.frame().count(k) != 0) continue;
        ++only_in_cycle_1;
        const sc::VoxelIndex v = index_of(k);
        const bool kept = with_log_odds;
        if (!reads_as_no_value(p.value<float>("x", v), kept) ||
            !reads_as_no_value(p.value<float>("y", v), kept) ||
            !reads_as_no_value(p.value<float>("z", v), kept) ||
            !reads_as_no_value(p.value<std::uint32_t>("w", v), kept) ||
            !reads_as_no_value(p.value<std::int32_t>("i", v), kept)) {
          stale.add(describe(k) + " still reads a value of cycle 1");
        }
      }
      EXPECT_EQ(stale.count(), 0u) << "frame fields kept values of the previous cycle:\n"
                                   << stale.text();
      EXPECT_GE(only_in_cycle_1, 1000u)
          << "too few voxels left untouched for the test to mean much";
      EXPECT_GE(touched_in_cycle_1.size() - only_in_cycle_1, 100u)
          << "too few voxels touched in both cycles";
    }
    if (cycle == 0) {
      for (const auto& [k, obs] : xyz.frame()) touched_in_cycle_1.insert(k);
    }
    expect_identical_models(rigs[0]->pipeline(), rigs[1]->pipeline(), Extent::whole_grid);
  }
}

TEST_P(AggregatorReferenceTest, FrameFieldsForgetThePreviousCycleWhileLogOddsPersists) {
  check_frame_fields_across_cycles(GetParam(), true);
}

TEST_P(AggregatorReferenceTest, FrameFieldsForgetThePreviousCycleWithoutPersistentFields) {
  // No persistent field: blocks the cycle does not touch go back to the pool, which must not
  // bring back old values either.
  check_frame_fields_across_cycles(GetParam(), false);
}

TEST_P(AggregatorReferenceTest, OneAndTwoThreadsBuildIdenticalModels) {
  // Every aggregator in one pipeline, over every value type, for three cycles: the 2-thread
  // model equals the 1-thread one bit for bit over the whole grid. (run_experiment compares the
  // two on the active voxels of each single-aggregator experiment too.)
  const ref::GridGeometry g = geometry_of(GetParam().grid);
  std::mt19937 rng(113);
  const std::vector<Eigen::Vector3d> centres = cluster_centres(g, kClusters, rng);
  const std::vector<DeviceSetup> devices = two_devices();
  const std::vector<sc::FieldDecl> fields = xyz_and({{"a", sc::FieldType::f32},
                                                     {"b", sc::FieldType::f64},
                                                     {"c", sc::FieldType::vec3f},
                                                     {"d", sc::FieldType::i32},
                                                     {"e", sc::FieldType::u16},
                                                     {"f", sc::FieldType::u8},
                                                     {"g", sc::FieldType::u32}});

  std::vector<std::unique_ptr<Rig>> rigs = rigs_for(GetParam().grid);
  for (auto& rig : rigs) {
    for (const DeviceSetup& setup : devices) {
      rig->add_device(setup, fields)
          .register_inserter<sc::PointsInserter>()
          .register_inserter<sc::HitsInserter>()
          .register_inserter<ValueInserter<float, "a">>()
          .register_inserter<ValueInserter<double, "b">>()
          .register_inserter<ValueInserter<sc::Vec3f, "c">>()
          .register_inserter<ValueInserter<std::int32_t, "d">>()
          .register_inserter<ValueInserter<std::uint16_t, "e">>()
          .register_inserter<ValueInserter<std::uint8_t, "f">>()
          .register_inserter<ValueInserter<std::uint32_t, "g">>();
    }
    rig->cloud()
        .register_aggregator<sc::Mean>({"x", "y", "z"})
        .register_aggregator<sc::LogOddsOccupancy>({"occupancy"})
        .register_aggregator<sc::Min>({"a"})
        .register_aggregator<sc::Max>({"b"})
        .register_aggregator<sc::TrustMean>({"c"})
        .register_aggregator<sc::Latest>({"d"})
        .register_aggregator<sc::Count>({"e"})
        .register_aggregator<sc::Max>({"f"})
        .register_aggregator<sc::Min>({"g"})
        .build_pipeline();
  }

  for (int cycle = 0; cycle < 3; ++cycle) {
    SCOPED_TRACE("cycle " + std::to_string(cycle));
    std::vector<OwnedFrame> frames;
    for (std::size_t d = 0; d < devices.size(); ++d) {
      const std::vector<Eigen::Vector3f> points =
          make_cloud(g, pose_in_cycle(devices[d], cycle), centres, CloudShape{}, rng);
      const std::size_t n = points.size();
      frames.emplace_back(points);
      frames.back().add_column("a", random_values<float>(n, rng, Spread::wide));
      frames.back().add_column("b", random_values<double>(n, rng, Spread::wide));
      frames.back().add_column("c", random_values<sc::Vec3f>(n, rng, Spread::narrow));
      frames.back().add_column("d", random_values<std::int32_t>(n, rng, Spread::wide));
      frames.back().add_column("e", random_values<std::uint16_t>(n, rng, Spread::wide));
      frames.back().add_column("f", random_values<std::uint8_t>(n, rng, Spread::wide));
      frames.back().add_column("g", random_values<std::uint32_t>(n, rng, Spread::wide));
    }
    std::vector<sc::PointFrame> submitted;
    for (std::size_t d = 0; d < frames.size(); ++d)
      submitted.push_back(frames[d].frame(static_cast<std::uint64_t>(cycle)));
    for (auto& rig : rigs) {
      for (std::size_t d = 0; d < devices.size(); ++d) {
        rig->device(d).set_pose(pose_in_cycle(devices[d], cycle));
        rig->device(d).submit(submitted[d]);
      }
      rig->cloud().execute_pipeline();
      // More than two ranges of 4096 active voxels: the second thread really finalizes some.
      EXPECT_GT(rig->pipeline().active_voxels(), 2u * 4096u);
    }
    expect_identical_models(rigs[0]->pipeline(), rigs[1]->pipeline(), Extent::whole_grid);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Origins, AggregatorReferenceTest,
    ::testing::Values(Scenario{"Center", {64, 0.05, sc::Origin::center()}},
                      Scenario{"Corner", {64, 0.05, sc::Origin::corner()}},
                      // -24.69, 6.434 and -15.402 voxels from the world origin: not aligned.
                      Scenario{"ExplicitPoint",
                               {64, 0.05, sc::Origin::at({-1.2345, 0.3217, -0.7701})}}),
    [](const ::testing::TestParamInfo<Scenario>& param_info) { return param_info.param.name; });

TEST(TrustMeanPrecision, TrustMeanOfF64EqualValuesIsThatValue) {
  // A trust mean of values that are all 1.0 is 1.0, whatever the trusts. For f64 the weighted
  // sum is kept in double, so the weight sum must be too: summed in float it is off by float
  // rounding, and so is the mean.
  const sc::GridConfig grid{16, 0.1, sc::Origin::corner()};
  Rig rig(grid, sc::PipelineOptions{});
  const std::vector<DeviceSetup> setups = {{"a", Eigen::Isometry3d::Identity(), 0.3f},
                                           {"b", Eigen::Isometry3d::Identity(), 1.7f}};
  for (const DeviceSetup& s : setups) {
    rig.add_device(s, xyz_and({{"v", sc::FieldType::f64}}))
        .register_inserter<ValueInserter<double>>();
  }
  rig.cloud().register_aggregator<sc::TrustMean>({"v"}).build_pipeline();

  const std::vector<Eigen::Vector3f> points(
      5, Eigen::Vector3f(0.55f, 0.55f, 0.55f));  // all in voxel (5, 5, 5)
  OwnedFrame frame(points);
  frame.add_column("v", std::vector<double>(points.size(), 1.0));
  const sc::PointFrame submitted = frame.frame(0);
  rig.device(0).submit(submitted);
  rig.device(1).submit(submitted);
  rig.cloud().execute_pipeline();

  const std::optional<double> mean = rig.pipeline().value<double>("v", {5, 5, 5});
  ASSERT_TRUE(mean.has_value());
  EXPECT_NEAR(*mean, 1.0, kDoubleTolerance) << std::setprecision(17) << "trust mean " << *mean;
}

TEST(BlockPool, ACycleMayFillThePoolExactly) {
  // A pool of one block and two points in two voxels of that block: both are kept. The cycle
  // touches every block of the pool, the edge where the active set's list of touched blocks is
  // full (run it under SC_SANITIZE=address: a write past that list shows up there).
  Rig rig({8, 0.1, sc::Origin::corner()}, {.block_capacity = 1, .active_capacity = 64});
  rig.add_device({"d", Eigen::Isometry3d::Identity()}, sc::xyz_fields())
      .register_inserter<sc::HitsInserter>();
  rig.cloud().register_aggregator<sc::Count>({"occupancy"}).build_pipeline();

  const std::vector<Eigen::Vector3f> points = {{0.05f, 0.05f, 0.05f}, {0.15f, 0.05f, 0.05f}};
  OwnedFrame frame(points);
  const sc::PointFrame submitted = frame.frame(0);
  rig.device(0).submit(submitted);
  rig.cloud().execute_pipeline();

  const sc::Pipeline& p = rig.pipeline();
  EXPECT_EQ(p.inserter_stats()[0].cycle.overflow, 0u);
  EXPECT_EQ(p.active_voxels(), 2u);
  EXPECT_EQ(p.value<std::uint32_t>("occupancy", {0, 0, 0}), 1u);
  EXPECT_EQ(p.value<std::uint32_t>("occupancy", {1, 0, 0}), 1u);
}

}  // namespace
