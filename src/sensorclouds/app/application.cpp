#include "sensorclouds/app/application.hpp"

#include <fmt/core.h>

#include <cmath>
#include <fstream>
#include <numbers>
#include <set>
#include <sstream>

#include "sensorclouds/app/frame_stamps.hpp"
#include "sensorclouds/app/ros2_bridge.hpp"
#include "sensorclouds/app/safety_config.hpp"
#include "sensorclouds/io/pcd.hpp"
#include "sensorclouds/io/world_file.hpp"

namespace sc::app {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;

std::optional<FieldType> field_type_named(const std::string& s) {
  for (FieldType t : {FieldType::f32, FieldType::f64, FieldType::i32, FieldType::u8, FieldType::u16,
                      FieldType::u32, FieldType::vec3f}) {
    if (name_of(t) == s) return t;
  }
  return std::nullopt;
}

FieldType parse_field_type(const YamlValue& v) {
  const std::string s = v.as_string();
  const auto t = field_type_named(s);
  if (!t)
    v.fail(
        fmt::format("unknown field type '{}' (expected f32, f64, i32, u8, u16, u32 or vec3f)", s));
  return *t;
}

FrameKind parse_kind(const YamlValue& v) {
  const std::string s = v.as_string();
  for (FrameKind k :
       {FrameKind::points, FrameKind::depth_image, FrameKind::laser_scan, FrameKind::image}) {
    if (name_of(k) == s) return k;
  }
  v.fail(fmt::format("unknown kind '{}' (expected points, depth_image, laser_scan or image)", s));
}

/// `{x: f32, rgb: vec3f}` or `[x, y, z]` (f32).
std::vector<FieldDecl> parse_fields(const YamlValue& v) {
  std::vector<FieldDecl> out;
  if (v.is_map()) {
    for (auto it = v.node().begin(); it != v.node().end(); ++it) {
      const YamlValue type(it->second, v.file_ptr(), v.key() + "." + it->first.Scalar());
      out.push_back({it->first.Scalar(), parse_field_type(type)});
    }
  } else {
    for (const YamlValue& item : v.items()) out.push_back({item.as_string(), FieldType::f32});
  }
  std::set<std::string> seen;
  for (const FieldDecl& f : out) {
    if (!seen.insert(f.name).second) v.fail(fmt::format("field '{}' is listed twice", f.name));
  }
  if (out.empty()) v.fail("a device has at least one field");
  return out;
}

PinholeIntrinsics parse_intrinsics(const YamlValue& v) {
  const YamlMap m(v, {"width", "height", "fx", "fy", "cx", "cy"});
  PinholeIntrinsics k;
  k.width = static_cast<std::uint32_t>(m.at("width").as_int(1, 1 << 16));
  k.height = static_cast<std::uint32_t>(m.at("height").as_int(1, 1 << 16));
  k.fx = m.at("fx").as_double();
  k.fy = m.at("fy").as_double();
  k.cx = m.at("cx").as_double();
  k.cy = m.at("cy").as_double();
  if (!(k.fx > 0.0)) m.at("fx").fail("focal lengths must be positive");
  if (!(k.fy > 0.0)) m.at("fy").fail("focal lengths must be positive");
  return k;
}

double angle_param(const YamlMap& m, const std::string& name) {
  const bool deg = m.has(name + "_deg"), rad = m.has(name + "_rad");
  if (deg && rad) m.at(name + "_rad").fail(fmt::format("give {0}_deg or {0}_rad, not both", name));
  if (rad) return m.at(name + "_rad").as_double();
  return m.at(name + "_deg").as_double() * kDeg;
}

LaserGeometry parse_laser(const YamlValue& v) {
  const YamlMap m(v, {"angle_min_deg", "angle_min_rad", "angle_increment_deg",
                      "angle_increment_rad", "beams", "range_min", "range_max"});
  LaserGeometry g;
  g.angle_min_rad = angle_param(m, "angle_min");
  g.angle_increment_rad = angle_param(m, "angle_increment");
  g.beams = static_cast<std::uint32_t>(m.at("beams").as_int(1, 1 << 20));
  g.range_min_m = m.number("range_min", 0.0);
  g.range_max_m = m.number("range_max", 0.0);
  if (!(g.angle_increment_rad > 0.0)) v.fail("the angle increment must be positive");
  if (g.range_max_m > 0.0 && !(g.range_max_m > g.range_min_m))
    m.at("range_max").fail("range_max must be greater than range_min");
  return g;
}

Eigen::Isometry3d parse_pose_matrix(const YamlValue& v) {
  const std::vector<double> m = v.as_doubles(12);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) T.matrix()(r, c) = m[static_cast<std::size_t>(4 * r + c)];
  }
  return T;
}

/// position + rpy_deg (roll about x, then pitch about y, then yaw about z, all in the parent
/// frame) or quaternion [w, x, y, z].

std::string fmt_vec(const Eigen::Vector3d& v) {
  return fmt::format("({:.3f}, {:.3f}, {:.3f})", v.x(), v.y(), v.z());
}

std::string fields_text(std::span<const FieldDecl> fields) {
  std::string s;
  for (const FieldDecl& f : fields) {
    if (!s.empty()) s.append(", ");
    s.append(fmt::format("{} {}", f.name, name_of(f.type)));
  }
  return s;
}

std::string read_text(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw io::FileError(file, "cannot open the file");
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw io::FileError(file, "cannot read the file");
  return s.str();
}

/// The arm's frames a device can be mounted on: base, link1..link5, flange (link6), tool.
std::optional<int> link_index(const std::string& name) {
  if (name == "base") return 0;
  if (name == "flange" || name == "link6") return 6;
  if (name == "tool") return 7;
  if (name.size() == 5 && name.starts_with("link") && name[4] >= '1' && name[4] <= '5')
    return name[4] - '0';
  return std::nullopt;
}

}  // namespace

// Everything the loader needs while it reads one file.
struct Application::Loader {
  Loader(Application& a, const LoadOptions& o, std::filesystem::path base, const ModuleRegistry& r)
      : app(a), options(o), base_dir(std::move(base)), registry(r) {}

  Application& app;
  const LoadOptions& options;
  std::filesystem::path base_dir;
  const ModuleRegistry& registry;
  std::uint64_t seed = 1;
  std::shared_ptr<const io::FrameLogReader> replay_log;
  std::map<std::string, SourceGeometry> replay_geometry;
  std::filesystem::path replay_geometry_dir;
  std::set<std::string> sim_used;
  std::size_t active_capacity = 0;  // the default capacity of export buffers

  std::filesystem::path input_path(const std::string& p) const {
    const std::filesystem::path path(p);
    return path.is_absolute() ? path : base_dir / path;
  }

  CellDevices& cell() {
    if (!app.cell_devices_) {
      sim::CellOptions cell = options.scenario ? options.scenario->cell : sim::CellOptions{};
      if (options.empty_cell) cell.person_present = false;
      app.robot_cell_ = std::make_unique<sim::RobotCell>(cell);
      app.cell_devices_ = std::make_unique<CellDevices>(*app.robot_cell_, seed);
      if (options.scenario) {
        for (const SensorFault& f : options.scenario->faults) app.cell_devices_->inject(f);
      }
    }
    return *app.cell_devices_;
  }

  const SourceGeometry& log_geometry(const std::filesystem::path& dir, const std::string& device,
                                     const YamlValue& where) {
    if (replay_geometry_dir != dir) {
      try {
        replay_geometry = read_log_devices(dir);
        replay_log = std::make_shared<const io::FrameLogReader>(dir);
      } catch (const ConfigError&) {
        throw;
      } catch (const std::exception& e) {
        where.fail(e.what());
      }
      replay_geometry_dir = dir;
    }
    const auto it = replay_geometry.find(device);
    if (it == replay_geometry.end())
      where.fail(fmt::format("the frame log {} holds no device '{}'", dir.string(), device));
    return it->second;
  }

  void grid_and_options(const YamlMap& root) {
    GridConfig grid;
    std::optional<YamlValue> grid_value = root.find("grid");
    if (grid_value) {
      const YamlMap g(*grid_value, {"voxels", "resolution", "origin"});
      grid.voxels_per_axis = static_cast<int>(g.integer("voxels", 256, 8, 4096));
      grid.resolution_m = g.number("resolution", 0.025);
      if (!(grid.resolution_m > 0.0)) g.at("resolution").fail("the resolution must be positive");
      if (const auto o = g.find("origin")) {
        if (o->is_sequence()) {
          const std::vector<double> c = o->as_doubles(3);
          grid.origin = Origin::at({c[0], c[1], c[2]});
        } else {
          const std::string s = o->as_string();
          if (s == "center") {
            grid.origin = Origin::center();
          } else if (s == "corner") {
            grid.origin = Origin::corner();
          } else {
            o->fail(fmt::format("expected center, corner or [x, y, z], got '{}'", s));
          }
        }
      }
    }
    PipelineOptions po;
    po.block_capacity = 32768;
    po.active_capacity = 262144;
    if (const auto o = root.find("options")) {
      const YamlMap m(*o, {"threads", "block_capacity", "active_capacity", "rate", "seed"});
      po.threads = static_cast<int>(m.integer("threads", po.threads, 1, 256));
      po.block_capacity = static_cast<std::size_t>(
          m.integer("block_capacity", static_cast<std::int64_t>(po.block_capacity), 1, 1 << 24));
      po.active_capacity = static_cast<std::size_t>(
          m.integer("active_capacity", static_cast<std::int64_t>(po.active_capacity), 1, 1 << 28));
      app.rate_hz_ = m.number("rate", 30.0);
      if (!(app.rate_hz_ > 0.0)) m.at("rate").fail("the rate must be positive");
      seed = static_cast<std::uint64_t>(m.integer("seed", 1, 0, INT64_MAX));
    }
    if (options.threads) po.threads = *options.threads;
    active_capacity = po.active_capacity;
    if (options.seed) seed = *options.seed;
    try {
      app.cloud_ = std::make_unique<SensorCloud>(grid, po);
    } catch (const std::invalid_argument& e) {
      (grid_value ? *grid_value : root.value()).fail(e.what());
    }
  }

  // `{pcd: [a.pcd, b.pcd], rate: 10, loop: true}`, or a recording: `{pcd: {files: PATTERN,
  // stamps: CSV}}` (or `rate:` instead of stamps; played once unless `loop: true`).
  std::unique_ptr<CloudFilesSource> cloud_files(const std::string& kind, const YamlValue& what,
                                                const YamlMap& source) const {
    const auto format =
        kind == "pcd" ? CloudFilesSource::Format::pcd : CloudFilesSource::Format::ply;
    const auto expand = [&](const YamlValue& v) {
      std::vector<std::filesystem::path> files;
      for (const std::string& f : v.as_strings()) {
        try {
          for (std::filesystem::path& p : match_files(input_path(f))) files.push_back(std::move(p));
        } catch (const std::invalid_argument& e) {
          v.fail(e.what());
        }
      }
      if (files.empty()) v.fail("expected at least one file");
      return files;
    };
    const auto rate_in = [](const YamlMap& m) {
      const double rate = m.number("rate", 10.0);
      if (!(rate > 0.0)) m.at("rate").fail("the rate must be positive");
      return rate;
    };
    if (!what.is_map()) {
      return std::make_unique<CloudFilesSource>(format, expand(what), rate_in(source),
                                                source.flag("loop", true));
    }
    const YamlMap rec(what, {"files", "stamps", "rate", "loop"});
    for (const char* k : {"rate", "loop"}) {
      if (rec.has(k) && source.has(k))
        rec.at(k).fail(fmt::format("{} is given twice, here and beside {}:", k, kind));
    }
    const YamlMap& rate_map = source.has("rate") ? source : rec;
    const YamlMap& loop_map = source.has("loop") ? source : rec;
    std::vector<std::filesystem::path> files = expand(rec.at("files"));
    const std::optional<YamlValue> stamps = rec.find("stamps");
    if (!stamps) {
      return std::make_unique<CloudFilesSource>(format, std::move(files), rate_in(rate_map),
                                                loop_map.flag("loop", false));
    }
    if (rate_map.has("rate")) rate_map.at("rate").fail("give stamps or a rate, not both");
    if (loop_map.flag("loop", false))
      loop_map.at("loop").fail("a stamped recording plays once (its stamps do not repeat)");
    StampedFiles stamped;
    try {
      stamped = read_stamps_csv(input_path(stamps->as_string()), files);
    } catch (const io::FileError& e) {
      stamps->fail(e.what());
    }
    return std::make_unique<CloudFilesSource>(format, std::move(stamped.files),
                                              std::move(stamped.stamps_s));
  }

  // `mount: viewpoint`: each frame's pose is its PCD file's VIEWPOINT; one fixed pose where
  // every file states the same. A replayed recording takes the poses it recorded (poses.csv).
  void mount_by_viewpoint(const YamlValue& v, AppDevice& d) const {
    if (v.as_string() != "viewpoint") {
      v.fail(fmt::format("expected viewpoint, or a map of position, rpy_deg, quaternion, link; "
                         "got {}",
                         v.shown()));
    }
    Device& dev = *d.device;
    if (dynamic_cast<const ReplaySource*>(d.source.get()) != nullptr) {
      d.mount = fmt::format("its files' VIEWPOINT as recorded, fixed at {}",
                            fmt_vec(dev.T_world_sensor().translation()));
      return;
    }
    const auto* files = dynamic_cast<const CloudFilesSource*>(d.source.get());
    if (files == nullptr) {
      v.fail("mount: viewpoint takes each frame's pose from its PCD file's VIEWPOINT, and this "
             "device's frames come from no PCD files");
    }
    std::vector<Eigen::Isometry3d> poses;
    try {
      poses = files->viewpoints();
    } catch (const io::FileError& e) {
      v.fail(fmt::format("{} (mount: viewpoint needs one in every file)", e.what()));
    }
    bool fixed = true;
    for (const Eigen::Isometry3d& T : poses) fixed = fixed && T.matrix() == poses.front().matrix();
    dev.set_pose(poses.front());
    if (fixed) {
      d.mount = fmt::format("at its files' VIEWPOINT, fixed at {}",
                            fmt_vec(poses.front().translation()));
    } else {
      dev.set_pose_source(files->viewpoint_poses());
      d.mount = fmt::format("at each file's VIEWPOINT ({} files, first at {})", poses.size(),
                            fmt_vec(poses.front().translation()));
    }
  }

  void device(const YamlValue& entry) {
    const YamlMap m(entry, {"name", "kind", "fields", "source", "mount", "intrinsics", "laser",
                            "weight", "inserters", "pose", "icp"});
    const YamlValue source_value = m.at("source");
    const YamlMap source(source_value, {"sim", "replay", "pcd", "ply", "depth_sequence", "mcap",
                                        "rate", "loop", "topic", "camera_info", "field"});
    std::vector<std::string> which;
    for (const char* k : {"sim", "replay", "pcd", "ply", "depth_sequence", "mcap"}) {
      if (source.has(k)) which.emplace_back(k);
    }
    if (which.size() != 1) {
      source_value.fail("expected exactly one of sim, replay, pcd, ply, depth_sequence, mcap");
    }
    for (const char* k : {"topic", "camera_info", "field"}) {
      if (source.has(k) && which.front() != "mcap")
        source.at(k).fail(fmt::format("{} belongs to an mcap source", k));
    }
    const std::string kind = which.front();
    const YamlValue what = source.at(kind);
    const double rate = source.number("rate", kind == "pcd" || kind == "ply" ? 10.0 : 30.0);
    if (!(rate > 0.0)) source.at("rate").fail("the rate must be positive");
    const bool loop = source.flag("loop", true);

    AppDevice d;
    std::optional<SourceGeometry> geometry;  // null for the simulated cell's own devices
    const std::optional<YamlValue> name_value = m.find("name");
    std::string name = name_value ? name_value->as_string() : std::string();

    if (!options.replay_dir.empty() || kind == "replay") {
      const std::filesystem::path dir =
          options.replay_dir.empty() ? input_path(what.as_string()) : options.replay_dir;
      if (name.empty() && kind == "sim") name = what.as_string();
      if (name.empty()) m.at("name").fail("missing key 'name'");
      const SourceGeometry& g = log_geometry(dir, name, name_value ? *name_value : entry);
      geometry = g;
      d.source = std::make_unique<ReplaySource>(replay_log, name, g);
    } else if (kind == "sim") {
      const std::string sensor = what.as_string();
      CellDevices& c = cell();
      Device* dev = sensor == "rgbd"      ? &c.rgbd()
                    : sensor == "laser"   ? &c.laser()
                    : sensor == "thermal" ? &c.thermal()
                                          : nullptr;
      if (dev == nullptr)
        what.fail(
            fmt::format("unknown simulated sensor '{}' (expected rgbd, laser or thermal)", sensor));
      if (!sim_used.insert(sensor).second)
        what.fail(fmt::format("the simulated sensor '{}' feeds two devices", sensor));
      if (!name.empty() && name != sensor) {
        name_value->fail(fmt::format(
            "a simulated sensor keeps its own name: '{}' (leave the name out or write it so)",
            sensor));
      }
      name = sensor;
      for (const char* k : {"intrinsics", "laser"}) {
        if (const auto v = m.find(k))
          v->fail("taken from the simulated cell (its renders use their own); remove this key");
      }
      if (const auto v = m.find("kind"); v && parse_kind(*v) != dev->kind())
        v->fail(fmt::format("the simulated {} delivers {} frames", sensor, name_of(dev->kind())));
      if (const auto v = m.find("fields")) {
        const std::vector<FieldDecl> f = parse_fields(*v);
        bool same = f.size() == dev->fields().size();
        for (std::size_t i = 0; same && i < f.size(); ++i)
          same = f[i].name == dev->fields()[i].name && f[i].type == dev->fields()[i].type;
        if (!same)
          v->fail(fmt::format("the simulated {} delivers {}", sensor, fields_text(dev->fields())));
      }
      d.device = dev;
      d.simulated = true;
      d.source = std::make_unique<SimSource>(c, *dev);
    } else {
      if (name.empty()) m.at("name").fail("missing key 'name'");
      try {
        if (kind == "pcd" || kind == "ply") {
          auto s = cloud_files(kind, what, source);
          geometry = s->geometry();
          d.source = std::move(s);
        } else if (kind == "mcap") {
          BagSourceOptions b;
          b.file = input_path(what.as_string());
          b.topic = source.at("topic").as_string();
          if (const auto v = source.find("camera_info")) b.camera_info = v->as_string();
          if (const auto v = source.find("field")) b.field = v->as_string();
          b.loop = source.flag("loop", false);
          auto s = std::make_unique<BagSource>(std::move(b));
          geometry = s->geometry();
          d.source = std::move(s);
        } else {
          std::optional<PinholeIntrinsics> k;
          if (const auto v = m.find("intrinsics")) k = parse_intrinsics(*v);
          auto s =
              std::make_unique<DepthSequenceSource>(input_path(what.as_string()), rate, loop, k);
          geometry = s->geometry();
          d.source = std::move(s);
        }
      } catch (const ConfigError&) {
        throw;
      } catch (const std::exception& e) {
        what.fail(e.what());
      }
    }

    if (geometry) {
      // A device of our own: what the file states, else what the source says.
      std::vector<FieldDecl> fields = geometry->fields;
      if (const auto v = m.find("fields")) {
        fields = parse_fields(*v);
        for (const FieldDecl& f : fields) {
          const auto it = std::find_if(geometry->fields.begin(), geometry->fields.end(),
                                       [&](const FieldDecl& g) { return g.name == f.name; });
          if (it == geometry->fields.end() || it->type != f.type) {
            v->fail(fmt::format("the source delivers {} (no {} {})", fields_text(geometry->fields),
                                f.name, name_of(f.type)));
          }
        }
      }
      auto dev = std::make_unique<Device>(
          name, fields, geometry->T_world_sensor.value_or(Eigen::Isometry3d::Identity()));
      dev->set_kind(geometry->kind);
      if (const auto v = m.find("kind")) dev->set_kind(parse_kind(*v));
      if (geometry->intrinsics) dev->set_intrinsics(*geometry->intrinsics);
      if (const auto v = m.find("intrinsics")) dev->set_intrinsics(parse_intrinsics(*v));
      if (geometry->laser) dev->set_laser(*geometry->laser);
      if (const auto v = m.find("laser")) dev->set_laser(parse_laser(*v));
      d.device = dev.get();
      app.owned_devices_.push_back(std::move(dev));
    }
    Device& dev = *d.device;
    if (options.replace_source) d.source = options.replace_source(dev, std::move(d.source));

    d.mount = fmt::format("fixed at {}", fmt_vec(dev.T_world_sensor().translation()));
    if (const auto mv = m.find("mount"); mv && mv->is_scalar()) {
      mount_by_viewpoint(*mv, d);
    } else if (mv) {
      const YamlMap mount(*mv, {"position", "rpy_deg", "quaternion", "link"});
      const Eigen::Isometry3d offset = parse_offset(mount);
      if (const auto link = mount.find("link")) {
        const std::string link_name = link->as_string();
        const auto index = link_index(link_name);
        const sim::RobotCell* rc = &cell().cell();
        const auto urdf_link = rc->arm().model().link_index(link_name);
        if (!index && !urdf_link) {
          link->fail(fmt::format(
              "unknown link '{}' (expected base, link1 .. link5, flange, tool or a link of the "
              "arm's URDF: shoulder_link, upper_arm_link, forearm_link, wrist_1_link, "
              "wrist_2_link, wrist_3_link)",
              link_name));
        }
        // The arm's pose at the frame's time, from the cell's controller (so a device on the
        // arm slows and stops with it).
        if (index) {
          const int i = *index;
          dev.set_pose_source([rc, i, offset](double t) -> Eigen::Isometry3d {
            if (i == 7) return rc->arm().T_world_tool(rc->joint_angles(t)) * offset;
            return rc->arm_link_poses(t)[static_cast<std::size_t>(i)] * offset;
          });
        } else {
          const std::size_t k = *urdf_link;
          dev.set_pose_source([rc, k, offset](double t) -> Eigen::Isometry3d {
            const sim::JointAngles q = rc->joint_angles(t);
            return rc->arm().spec().T_world_base * rc->arm().model().link_pose(q, k) * offset;
          });
        }
        d.mount =
            fmt::format("on the arm's {}, offset {}", link_name, fmt_vec(offset.translation()));
      } else {
        dev.set_pose(offset);
        d.mount = fmt::format("fixed at {}", fmt_vec(offset.translation()));
      }
    }
    if (geometry && geometry->poses && !geometry->poses->poses.empty()) {
      // A replayed moving device: each frame where the recorded run placed it, whatever the
      // mount would compute now (the arm replays no motion of its own).
      std::shared_ptr<const RecordedPoses> poses = geometry->poses;
      dev.set_pose(poses->poses.front());
      dev.set_pose_source([poses](double t) { return poses->at(t); });
      d.mount = fmt::format("as recorded, per frame ({} poses, first at {})", poses->poses.size(),
                            fmt_vec(poses->poses.front().translation()));
    }
    d.icp = parse_pose(m, dev);
    if (d.icp) d.mount += ", registered by ICP in the scan (the mount is the first guess)";
    if (const auto w = m.find("weight")) {
      const float weight = w->as_float();
      if (!(weight > 0.0f)) w->fail("the weight must be positive");
      dev.set_weight(weight);
    }
    const YamlValue inserters = m.at("inserters");
    const std::vector<YamlValue> items = inserters.items();
    if (items.empty()) inserters.fail("a device needs at least one inserter");
    for (const YamlValue& item : items) registry.make_inserter(item, dev);
    app.cloud_->add_device(dev);
    app.devices_.push_back(std::move(d));
  }

  // `pose: icp` and its options: the scan registers the device's frames; only a fixed device
  // whose frames hold points (as points, a depth image or a laser scan) can be.
  static std::optional<IcpRegistration> parse_pose(const YamlMap& m, const Device& dev) {
    const auto pose = m.find("pose");
    const auto options = m.find("icp");
    if (!pose) {
      if (options) options->fail("ICP options belong to a device with pose: icp");
      return std::nullopt;
    }
    if (const std::string p = pose->as_string(); p != "icp")
      pose->fail(
          fmt::format("expected icp, got '{}' (leave pose out to take the mount as it is)", p));
    if (dev.moving())
      pose->fail("a device on the arm takes its pose from the chain; ICP registers fixed devices");
    const bool points = dev.kind() == FrameKind::points ||
                        (dev.kind() == FrameKind::depth_image && dev.intrinsics() &&
                         dev.intrinsics()->valid()) ||
                        (dev.kind() == FrameKind::laser_scan && dev.laser().has_value());
    if (!points) {
      pose->fail(fmt::format("ICP registers points: {} frames{} hold none", name_of(dev.kind()),
                             dev.kind() == FrameKind::depth_image ? " without intrinsics" : ""));
    }
    IcpRegistration r;
    if (!options) return r;
    const YamlMap o(*options,
                    {"fitness", "max_distance", "initial_distance", "iterations", "voxel"});
    safety::IcpParams& p = r.params;
    const auto positive = [&o](std::string_view key, double fallback) {
      const double v = o.number(key, fallback);
      if (!(v > 0.0)) o.at(key).fail("must be positive");
      return v;
    };
    p.max_fitness_m2 = positive("fitness", p.max_fitness_m2);
    p.max_correspondence_m = positive("max_distance", p.max_correspondence_m);
    p.initial_correspondence_m = positive("initial_distance", std::max(p.initial_correspondence_m,
                                                                       p.max_correspondence_m));
    if (p.initial_correspondence_m < p.max_correspondence_m)
      o.at("initial_distance").fail("must not be below max_distance");
    p.max_iterations = static_cast<int>(o.integer("iterations", p.max_iterations, 1, 10000));
    r.voxel_m = positive("voxel", r.voxel_m);
    return r;
  }

  // The robot the monitor watches: the simulated cell's arm and controller, or none.
  safety::MonitorRobot monitor_robot(const RobotConfig& rc) {
    safety::MonitorRobot mr;
    if (rc.connection == "none") {
      if (rc.urdf_value)
        rc.urdf_value->fail("connection: none has no robot for a URDF to describe");
      return mr;
    }
    const sim::RobotCell& rcell = cell().cell();  // the only robot connection so far
    const robot::RobotModel* model = &rcell.arm().model();
    if (!rc.urdf.empty()) {
      try {
        app.robot_model_ = std::make_unique<robot::RobotModel>(
            robot::RobotModel::from_urdf_file(rc.urdf));
      } catch (const robot::RobotModelError& e) {
        rc.urdf_value->fail(e.what());
      }
      if (app.robot_model_->joint_count() != rcell.controller().joint_count()) {
        rc.urdf_value->fail(fmt::format(
            "{}: the chain has {} movable joints, the robot connection {}", rc.urdf.string(),
            app.robot_model_->joint_count(), rcell.controller().joint_count()));
      }
      model = app.robot_model_.get();
    }
    mr.model = model;
    mr.connection = &rcell.controller();
    if (options.scenario && options.scenario->nan_joints_from_s) {
      app.faulty_joints_ =
          std::make_unique<NanJointsFrom>(rcell.controller(), *options.scenario->nan_joints_from_s);
      mr.connection = app.faulty_joints_.get();
    }
    if (options.wrap_robot) {
      app.wrapped_robot_ = options.wrap_robot(*mr.connection);
      mr.connection = app.wrapped_robot_.get();
    }
    mr.T_world_base = rcell.arm().spec().T_world_base;
    mr.link_radius_m = rc.link_radius_m;
    mr.tool_length_m = rc.tool_length_m;
    mr.margin_m = rc.margin_m;
    mr.max_speed_mps = rc.max_speed_mps;
    return mr;
  }

  // The robot and the safety monitor: its Deviation processors join the pipeline before it is
  // built, and it finds their fields after.
  void safety(const YamlMap& root) {
    const auto section = root.find("safety");
    if (!section) {
      if (const auto r = root.find("robot")) r->fail("a robot is watched by a safety: section");
      return;
    }
    const auto path = [this](const std::string& p) { return input_path(p); };
    const RobotConfig rc = root.find("robot") ? parse_robot(*root.find("robot"), path) : RobotConfig{};
    const SafetyConfig sc = parse_safety(*section, path);
    const safety::MonitorRobot mr = monitor_robot(rc);

    // The world first: a device registered by ICP in the scan sits where the scan found it.
    std::optional<io::WorldFile> world_file;
    const std::filesystem::path world_path = options.world.empty() ? sc.world : options.world;
    if (!world_path.empty()) {
      world_file = io::read_world(world_path, app.cloud_->grid());  // FileError says why not
      for (AppDevice& d : app.devices_) {
        if (!d.icp) continue;
        const io::RegisteredPose* p = world_file->pose_of(d.device->name());
        if (p == nullptr) {
          throw ConfigError(
              world_path.string(),
              fmt::format("holds no pose for device '{}', which is marked pose: icp (the scan "
                          "that made it registered none of its frames, or the world was made "
                          "before the scan kept poses); scan again",
                          d.device->name()));
        }
        d.device->set_pose(p->T_world_sensor);
        d.mount = fmt::format("at the pose the scan registered by ICP, {} (the world file's)",
                              fmt_vec(p->T_world_sensor.translation()));
      }
    }

    std::vector<safety::MonitorSensor> sensors;
    for (const SafetySensorConfig& s : sc.sensors) {
      std::optional<std::size_t> index;
      for (std::size_t i = 0; i < app.devices_.size(); ++i) {
        if (app.devices_[i].device->name() == s.device) index = i;
      }
      if (!index) s.where.fail(fmt::format("no device is named '{}'", s.device));
      double period = s.period_s.value_or(0.0);
      if (!s.period_s) {
        const std::optional<double> rate = app.devices_[*index].source->rate_hz();
        if (!rate) s.where.fail(fmt::format("give the period of '{}': its source has no rate", s.device));
        period = 1.0 / *rate;
      }
      safety::MonitorSensor ms{s.device, s.points_field, "roi_" + s.device, period, {}, {}, {}, {},
                               Eigen::Isometry3d::Identity()};
      const Device& dev = *app.devices_[*index].device;
      ms.position_m = dev.pose_at(0.0).translation();
      if (dev.intrinsics() && dev.intrinsics()->valid()) {
        const PinholeIntrinsics& k = *dev.intrinsics();
        ms.camera = safety::CameraGeometry{
            static_cast<double>(k.width), static_cast<double>(k.height),
            2.0 * std::atan(0.5 * k.width / k.fx), 2.0 * std::atan(0.5 * k.height / k.fy)};
      } else if (dev.laser()) {
        ms.laser_increment_rad = dev.laser()->angle_increment_rad;
      }
      if (dev.kind() == FrameKind::depth_image && !dev.moving() && dev.intrinsics() &&
          dev.intrinsics()->valid()) {
        ms.depth_intrinsics = *dev.intrinsics();
        ms.T_world_sensor = dev.T_world_sensor();
      }
      sensors.push_back(std::move(ms));
      app.monitor_devices_.push_back(*index);
    }
    // A detection capability becomes a point count from a camera's intrinsics or a laser's
    // increment; a sensor with neither counts against the region's density, which the region
    // must then state (never a threshold the file does not show).
    for (std::size_t r = 0; r < sc.regions.size(); ++r) {
      if (!sc.regions[r].detect_m || sc.density_given[r]) continue;
      for (const safety::MonitorSensor& ms : sensors) {
        if (ms.camera || ms.laser_increment_rad) continue;
        sc.region_values[r].fail(fmt::format(
            "region '{}' gives detect: {:g}, but safety sensor '{}' has no intrinsics or laser "
            "geometry to count that object's points from; give the region a density ({{points: "
            "N, cluster: 0.1}}), which such a sensor must reach, or the device its intrinsics",
            sc.regions[r].name, *sc.regions[r].detect_m, ms.device));
      }
    }
    app.monitor_frames_.resize(sensors.size());

    std::shared_ptr<const safety::StaticWorld> world;
    if (world_file) {
      world = std::make_shared<const safety::StaticWorld>(app.cloud_->grid(), world_file->voxels,
                                                          sc.tolerance_m);
    }
    try {
      app.monitor_ = std::make_unique<safety::Monitor>(sc.regions, std::move(sensors), mr,
                                                      std::move(world), sc.params);
    } catch (const std::invalid_argument& e) {
      section->fail(e.what());
    }
    for (std::size_t s = 0; s < sc.sensors.size(); ++s)
      app.cloud_->register_processor(app.monitor_->deviation(s));
  }

  void outputs(const YamlMap& root) {
    const auto o = root.find("outputs");
    if (!o) return;
    const YamlMap m(*o, {"events", "exports"});
    if (const auto e = m.find("events")) app.outputs_.events = e->as_string();
    const auto exports = m.find("exports");
    if (!exports) return;
    const Pipeline& p = app.cloud_->pipeline();
    for (const YamlValue& item : exports->items()) {
      const YamlMap x(item, {"path", "every", "fields", "select", "from", "format"});
      ExportOutput out;
      out.path = x.at("path").as_string();
      const std::string ext = std::filesystem::path(out.path).extension().string();
      const std::string format = x.text("format", ext == ".ply" ? "ply" : "pcd");
      if (format == "ply") {
        out.format = ExportOutput::Format::ply;
      } else if (format != "pcd") {
        x.at("format").fail(fmt::format("expected pcd or ply, got '{}'", format));
      }
      out.every_s = x.number("every", 1.0);
      if (!(out.every_s >= 0.0)) x.at("every").fail("every must not be negative");
      out.from = x.text("from", "");
      out.select = x.text("select", "");
      if (!out.from.empty()) {
        if (x.has("fields") || x.has("select"))
          x.at("from").fail("an export processor's buffer has its own fields and selection");
        bool found = false;
        for (const NamedExport& n : app.exports_) found = found || n.name == out.from;
        if (!found) x.at("from").fail(fmt::format("no export processor is named '{}'", out.from));
      }
      out.fields = x.texts("fields", {});
      for (std::size_t i = 0; i < out.fields.size(); ++i) {
        if (p.field(out.fields[i]) == nullptr)
          x.at("fields").fail(fmt::format("the model has no field '{}'", out.fields[i]));
      }
      if (!out.select.empty()) {
        const FieldInfo* f = p.field(out.select);
        if (f == nullptr || f->type != FieldType::u8)
          x.at("select").fail(fmt::format("the model has no u8 field '{}'", out.select));
      }
      app.outputs_.exports.push_back(std::move(out));
    }
  }

  void load(const YamlValue& root_value) {
    if (root_value.node().IsNull()) root_value.fail("the file is empty");
    const YamlMap root(
        root_value, {"name", "grid", "options", "devices", "aggregators", "processors", "outputs",
                     "robot", "safety"});
    grid_and_options(root);
    const YamlValue devices = root.at("devices");
    const std::vector<YamlValue> items = devices.items();
    if (items.empty()) devices.fail("an application needs at least one device");
    for (const YamlValue& item : items) device(item);
    app.cloud_->complete_device_registration();
    if (const auto a = root.find("aggregators")) {
      for (const YamlValue& item : a->items()) registry.make_aggregator(item, *app.cloud_);
    }
    if (const auto p = root.find("processors")) {
      ProcessorContext context{*app.cloud_, app.exports_, active_capacity};
      for (const YamlValue& item : p->items()) registry.make_processor(item, context);
    }
    safety(root);
    try {
      app.cloud_->build_pipeline();
    } catch (const BuildError& e) {
      throw ConfigError(app.file_, fmt::format("the pipeline cannot be built: {}", e.what()));
    }
    if (app.monitor_) {
      try {
        app.monitor_->attach(app.cloud_->pipeline());
      } catch (const std::invalid_argument& e) {
        root.at("safety").fail(e.what());
      }
    }
    outputs(root);
  }
};

Application::~Application() = default;

std::unique_ptr<Application> Application::load_file(const std::filesystem::path& file,
                                                    const LoadOptions& options) {
  std::string text;
  try {
    text = read_text(file);
  } catch (const io::FileError&) {
    throw ConfigError(file.string(), "cannot read the file");
  }
  return load_text(std::move(text), file.string(), file.parent_path(), options);
}

std::unique_ptr<Application> Application::load_text(std::string text, std::string file,
                                                    std::filesystem::path base_dir,
                                                    const LoadOptions& options) {
  std::unique_ptr<Application> app(new Application());
  app->file_ = std::move(file);
  app->text_ = std::move(text);
  Loader loader(*app, options, std::move(base_dir),
                options.registry != nullptr ? *options.registry : ModuleRegistry::builtin());
  loader.load(YamlValue::parse(app->text_, app->file_));
  return app;
}

std::optional<double> Application::next_frame_time() const {
  std::optional<double> t;
  for (const AppDevice& d : devices_) {
    const std::optional<double> n = d.source->next_time();
    if (n && (!t || *n < *t)) t = n;
  }
  return t;
}

std::string Application::describe() const {
  std::string s = fmt::format("application: {}\n", file_);
  s.append(fmt::format("cycle rate: {:g} Hz\n", rate_hz_));
  s.append("devices:\n");
  for (const AppDevice& d : devices_) {
    const Device& dev = *d.device;
    s.append(fmt::format("  {}  {}  fields {}\n", dev.name(), name_of(dev.kind()),
                         fields_text(dev.fields())));
    if (dev.intrinsics()) {
      const PinholeIntrinsics& k = *dev.intrinsics();
      s.append(fmt::format("    intrinsics {} x {}, fx {:g} fy {:g} cx {:g} cy {:g}\n", k.width,
                           k.height, k.fx, k.fy, k.cx, k.cy));
    }
    if (dev.laser()) {
      const LaserGeometry& g = *dev.laser();
      s.append(fmt::format("    laser {} beams from {:g} deg every {:g} deg, range {:g}-{:g} m\n",
                           g.beams, g.angle_min_rad / kDeg, g.angle_increment_rad / kDeg,
                           g.range_min_m, g.range_max_m));
    }
    s.append(fmt::format("    source: {}\n", d.source->describe()));
    s.append(fmt::format("    mount: {}\n", d.mount));
    std::string ins;
    for (const auto& n : dev.inserters()) ins.append(ins.empty() ? "" : ", ").append(n->module());
    for (const auto& n : dev.projections()) ins.append(ins.empty() ? "" : ", ").append(n->module());
    s.append(fmt::format("    inserters: {}\n", ins));
  }
  s.append(cloud_->pipeline().describe());
  if (!outputs_.events.empty() || !outputs_.exports.empty()) {
    s.append("outputs:\n");
    if (!outputs_.events.empty())
      s.append(fmt::format("  events (JSON lines) -> {}\n", outputs_.events.string()));
    for (const ExportOutput& x : outputs_.exports) {
      std::string f;
      for (const std::string& n : x.fields) f.append(f.empty() ? "" : ", ").append(n);
      s.append(fmt::format("  every {:g} s: {} -> {}{}{}\n", x.every_s,
                           x.from.empty() ? "active voxels" : "export " + x.from, x.path,
                           f.empty() ? "" : " (" + f + ")",
                           x.select.empty() ? "" : " where " + x.select));
    }
  }
  return s;
}

// --- the recorded devices -------------------------------------------------------------------

std::string log_devices_yaml(const Application& app) {
  std::string s = "# The devices of this recording as the model saw them.\ndevices:\n";
  for (const AppDevice& d : app.devices()) {
    const Device& dev = *d.device;
    s.append(
        fmt::format("  - name: {}\n    kind: {}\n    fields: {{", dev.name(), name_of(dev.kind())));
    for (std::size_t i = 0; i < dev.fields().size(); ++i) {
      s.append(fmt::format("{}{}: {}", i == 0 ? "" : ", ", dev.fields()[i].name,
                           name_of(dev.fields()[i].type)));
    }
    s.append("}\n");
    if (dev.intrinsics()) {
      const PinholeIntrinsics& k = *dev.intrinsics();
      s.append(
          fmt::format("    intrinsics: {{width: {}, height: {}, fx: {}, fy: {}, cx: {}, cy: {}}}\n",
                      k.width, k.height, k.fx, k.fy, k.cx, k.cy));
    }
    if (dev.laser()) {
      const LaserGeometry& g = *dev.laser();
      s.append(fmt::format(
          "    laser: {{angle_min_rad: {}, angle_increment_rad: {}, beams: {}, range_min: {}, "
          "range_max: {}}}\n",
          g.angle_min_rad, g.angle_increment_rad, g.beams, g.range_min_m, g.range_max_m));
    }
    s.append("    pose: [");
    const Eigen::Matrix4d& T = dev.T_world_sensor().matrix();
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) s.append(fmt::format("{}{}", r + c == 0 ? "" : ", ", T(r, c)));
    }
    s.append("]\n");
  }
  return s;
}

std::map<std::string, SourceGeometry> read_log_devices(const std::filesystem::path& dir) {
  const std::filesystem::path file = dir / "devices.yaml";
  std::string text;
  try {
    text = read_text(file);
  } catch (const io::FileError&) {
    throw ConfigError(file.string(), "cannot read the file (is this a recording folder?)");
  }
  const YamlValue root = YamlValue::parse(text, file.string());
  const YamlMap m(root, {"devices"});
  std::map<std::string, SourceGeometry> out;
  for (const YamlValue& item : m.at("devices").items()) {
    const YamlMap d(item, {"name", "kind", "fields", "intrinsics", "laser", "pose"});
    SourceGeometry g;
    g.kind = parse_kind(d.at("kind"));
    g.fields = parse_fields(d.at("fields"));
    if (const auto k = d.find("intrinsics")) g.intrinsics = parse_intrinsics(*k);
    if (const auto l = d.find("laser")) g.laser = parse_laser(*l);
    g.T_world_sensor = parse_pose_matrix(d.at("pose"));
    out[d.at("name").as_string()] = std::move(g);
  }
  for (auto& [name, poses] : read_recorded_poses(dir)) {
    const auto it = out.find(name);
    if (it == out.end()) {
      throw ConfigError(
          (dir / "poses.csv").string(),
          fmt::format("poses of a device '{}' that devices.yaml does not list", name));
    }
    it->second.poses = std::make_shared<const RecordedPoses>(std::move(poses));
  }
  return out;
}

}  // namespace sc::app
