#include "sensorclouds/view/messages.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <cmath>
#include <iterator>

namespace sc::view {

void append_base64(std::string& out, std::span<const std::byte> bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const std::size_t n = bytes.size();
  const std::size_t start = out.size();
  out.resize(start + (n + 2) / 3 * 4);
  char* o = out.data() + start;
  std::size_t i = 0;
  const auto b = [&](std::size_t k) { return static_cast<std::uint32_t>(bytes[k]); };
  for (; i + 3 <= n; i += 3) {
    const std::uint32_t v = b(i) << 16 | b(i + 1) << 8 | b(i + 2);
    *o++ = kAlphabet[v >> 18];
    *o++ = kAlphabet[(v >> 12) & 63];
    *o++ = kAlphabet[(v >> 6) & 63];
    *o++ = kAlphabet[v & 63];
  }
  if (i + 1 == n) {
    const std::uint32_t v = b(i) << 16;
    *o++ = kAlphabet[v >> 18];
    *o++ = kAlphabet[(v >> 12) & 63];
    *o++ = '=';
    *o++ = '=';
  } else if (i + 2 == n) {
    const std::uint32_t v = b(i) << 16 | b(i + 1) << 8;
    *o++ = kAlphabet[v >> 18];
    *o++ = kAlphabet[(v >> 12) & 63];
    *o++ = kAlphabet[(v >> 6) & 63];
    *o++ = '=';
  }
}

std::string time_json(double stamp_s) {
  const double t = std::isfinite(stamp_s) ? std::max(stamp_s, 0.0) : 0.0;
  auto sec = static_cast<std::uint64_t>(std::floor(t));
  auto nsec = static_cast<std::uint64_t>(std::llround((t - std::floor(t)) * 1e9));
  if (nsec >= 1000000000u) {
    ++sec;
    nsec -= 1000000000u;
  }
  return fmt::format(R"({{"sec":{},"nsec":{}}})", sec, nsec);
}

std::string json_string(std::string_view text) {
  std::string s = "\"";
  for (const char c : text) {
    switch (c) {
      case '"':
        s += "\\\"";
        break;
      case '\\':
        s += "\\\\";
        break;
      case '\n':
        s += "\\n";
        break;
      case '\t':
        s += "\\t";
        break;
      case '\r':
        s += "\\r";
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          s += fmt::format("\\u{:04x}", static_cast<unsigned>(c));
        } else {
          s += c;
        }
    }
  }
  s += '"';
  return s;
}

namespace {

// Numbers as JSON: finite always (a NaN would make the message invalid).
double num(double v) {
  return std::isfinite(v) ? v : 0.0;
}

std::string vec_json(const Eigen::Vector3d& v) {
  return fmt::format(R"({{"x":{},"y":{},"z":{}}})", num(v.x()), num(v.y()), num(v.z()));
}

std::string color_json(const Rgba& c) {
  return fmt::format(R"({{"r":{},"g":{},"b":{},"a":{}}})", c.r, c.g, c.b, c.a);
}

void append_item(std::string& list, const std::string& item) {
  if (!list.empty()) list += ',';
  list += item;
}

}  // namespace

std::string pose_json(const Eigen::Isometry3d& pose) {
  Eigen::Quaterniond q(pose.linear());
  q.normalize();
  return fmt::format(R"({{"position":{},"orientation":{{"x":{},"y":{},"z":{},"w":{}}}}})",
                     vec_json(pose.translation()), num(q.x()), num(q.y()), num(q.z()), num(q.w()));
}

std::string point_cloud_json(double stamp_s, std::span<const PackedField> fields,
                             std::uint32_t stride, std::span<const std::byte> data) {
  std::string out;
  out.reserve(256 + data.size() / 3 * 4 + 4);
  out += R"({"timestamp":)";
  out += time_json(stamp_s);
  out += R"(,"frame_id":"world","pose":)";
  out += pose_json(Eigen::Isometry3d::Identity());
  out += fmt::format(R"(,"point_stride":{},"fields":[)", stride);
  for (std::size_t i = 0; i < fields.size(); ++i) {
    if (i > 0) out += ',';
    out += fmt::format(R"({{"name":{},"offset":{},"type":{}}})", json_string(fields[i].name),
                       fields[i].offset, static_cast<int>(fields[i].type));
  }
  out += R"(],"data":")";
  append_base64(out, data);
  out += "\"}";
  return out;
}

SceneBuilder::SceneBuilder(double stamp_s) : stamp_(time_json(stamp_s)) {
  out_ = R"({"deletions":[],"entities":[)";
}

void SceneBuilder::entity(std::string_view id,
                          std::span<const std::pair<std::string_view, std::string>> meta) {
  close_entity();
  if (!first_) out_ += ',';
  first_ = false;
  open_ = true;
  out_ +=
      fmt::format(R"({{"timestamp":{},"frame_id":"world","id":{},"lifetime":{{"sec":0,"nsec":0}},)"
                  R"("frame_locked":false,"metadata":[)",
                  stamp_, json_string(id));
  for (std::size_t i = 0; i < meta.size(); ++i) {
    if (i > 0) out_ += ',';
    out_ += fmt::format(R"({{"key":{},"value":{}}})", json_string(meta[i].first),
                        json_string(meta[i].second));
  }
  out_ += "],";
}

void SceneBuilder::close_entity() {
  if (!open_) return;
  out_ += fmt::format(
      R"("arrows":[],"cubes":[{}],"spheres":[{}],"cylinders":[{}],"lines":[{}],"triangles":[],)"
      R"("texts":[{}],"models":[]}})",
      cubes_, spheres_, cylinders_, lines_, texts_);
  cubes_.clear();
  spheres_.clear();
  cylinders_.clear();
  lines_.clear();
  texts_.clear();
  open_ = false;
}

void SceneBuilder::cylinder(const Eigen::Isometry3d& pose, const Eigen::Vector3d& size,
                            const Rgba& color) {
  append_item(cylinders_,
              fmt::format(R"({{"pose":{},"size":{},"bottom_scale":1,"top_scale":1,"color":{}}})",
                          pose_json(pose), vec_json(size), color_json(color)));
}

void SceneBuilder::cube(const Eigen::Isometry3d& pose, const Eigen::Vector3d& size,
                        const Rgba& color) {
  append_item(cubes_, fmt::format(R"({{"pose":{},"size":{},"color":{}}})", pose_json(pose),
                                  vec_json(size), color_json(color)));
}

void SceneBuilder::sphere(const Eigen::Vector3d& centre, double diameter, const Rgba& color) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = centre;
  append_item(spheres_,
              fmt::format(R"({{"pose":{},"size":{},"color":{}}})", pose_json(pose),
                          vec_json(Eigen::Vector3d::Constant(diameter)), color_json(color)));
}

void SceneBuilder::capsule(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double radius,
                           const Rgba& color) {
  const Eigen::Vector3d d = b - a;
  const double length = d.norm();
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = 0.5 * (a + b);
  if (length > 1e-9) {
    pose.linear() =
        Eigen::Quaterniond::FromTwoVectors(Eigen::Vector3d::UnitZ(), d / length).toRotationMatrix();
  }
  cylinder(pose, {2 * radius, 2 * radius, length}, color);
  sphere(a, 2 * radius, color);
  sphere(b, 2 * radius, color);
}

void SceneBuilder::lines(std::span<const Eigen::Vector3d> points, double thickness,
                         const Rgba& color) {
  std::string pts;
  for (const Eigen::Vector3d& p : points) append_item(pts, vec_json(p));
  append_item(lines_, fmt::format(R"({{"type":2,"pose":{},"thickness":{},"scale_invariant":true,)"
                                  R"("points":[{}],"color":{},"colors":[],"indices":[]}})",
                                  pose_json(Eigen::Isometry3d::Identity()), thickness, pts,
                                  color_json(color)));
}

void SceneBuilder::text(const Eigen::Vector3d& at, std::string_view text, double size,
                        const Rgba& color) {
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = at;
  append_item(texts_, fmt::format(R"({{"pose":{},"billboard":true,"font_size":{},)"
                                  R"("scale_invariant":true,"color":{},"text":{}}})",
                                  pose_json(pose), size, color_json(color), json_string(text)));
}

std::string SceneBuilder::finish() {
  close_entity();
  out_ += "]}";
  return std::move(out_);
}

}  // namespace sc::view
