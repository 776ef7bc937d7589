#include "sensorclouds/cli/bench_report.hpp"

#include <fmt/core.h>
#include <unistd.h>

#include <cmath>
#include <fstream>
#include <string_view>

namespace sc::cli {
namespace {

std::string trim(std::string_view s) {
  const auto b = s.find_first_not_of(" \t\"");
  const auto e = s.find_last_not_of(" \t\"\r\n");
  return b == std::string_view::npos ? std::string() : std::string(s.substr(b, e - b + 1));
}

// A JSON number, or null when not finite.
std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  if (v == std::floor(v) && std::fabs(v) < 1e15) return fmt::format("{:.0f}", v);
  return fmt::format("{:.6g}", v);
}

std::string summary_us(const Summary& s) {
  return fmt::format("{{\"median_us\": {}, \"p99_us\": {}, \"max_us\": {}}}", num(s.median),
                     num(s.p99), num(s.max));
}

std::string us_text(double us) {
  if (us >= 100000.0) return fmt::format("{:.0f} ms", us / 1000.0);
  if (us >= 10000.0) return fmt::format("{:.1f} ms", us / 1000.0);
  if (us >= 1000.0) return fmt::format("{:.2f} ms", us / 1000.0);
  if (us >= 100.0) return fmt::format("{:.0f} us", us);
  return fmt::format("{:.1f} us", us);
}

}  // namespace

std::string json_string(const std::string& s) {
  std::string out;
  out.reserve(s.size() + 2);
  out.push_back('"');
  for (const char c : s) {
    switch (c) {
      case '"':
        out.append("\\\"");
        break;
      case '\\':
        out.append("\\\\");
        break;
      case '\n':
        out.append("\\n");
        break;
      case '\t':
        out.append("\\t");
        break;
      default:
        if (static_cast<unsigned char>(c) < 0x20) {
          out.append(fmt::format("\\u{:04x}", static_cast<int>(c)));
        } else {
          out.push_back(c);
        }
    }
  }
  out.push_back('"');
  return out;
}

MachineInfo read_machine_info() {
  MachineInfo m;
  std::ifstream cpuinfo("/proc/cpuinfo");
  std::string line;
  std::string flags;
  while (std::getline(cpuinfo, line)) {
    const auto colon = line.find(':');
    if (colon == std::string::npos) continue;
    const std::string key = trim(std::string_view(line).substr(0, colon));
    const std::string value = trim(std::string_view(line).substr(colon + 1));
    if (key == "model name" && m.cpu.empty()) m.cpu = value;
    if (key == "cpu MHz" && m.mhz == 0.0) m.mhz = std::atof(value.c_str());
    if (key == "flags" && flags.empty()) flags = " " + value + " ";
  }
  if (flags.find(" avx512f ") != std::string::npos) {
    m.simd = "AVX-512";
  } else if (flags.find(" avx2 ") != std::string::npos) {
    m.simd = "AVX2";
  } else if (flags.find(" sse4_2 ") != std::string::npos) {
    m.simd = "SSE4.2";
  }
  const long n = sysconf(_SC_NPROCESSORS_ONLN);
  m.logical_cpus = n > 0 ? static_cast<int>(n) : 0;
  std::ifstream os("/etc/os-release");
  while (std::getline(os, line)) {
    if (line.rfind("PRETTY_NAME=", 0) == 0) m.os = trim(std::string_view(line).substr(12));
  }
#if defined(__clang__)
  m.compiler = fmt::format("clang {}.{}", __clang_major__, __clang_minor__);
#elif defined(__GNUC__)
  m.compiler = fmt::format("GCC {}.{}", __GNUC__, __GNUC_MINOR__);
#endif
  return m;
}

std::string to_json(const BenchReport& r) {
  std::string o;
  o.append("{\n");
  o.append(fmt::format(
      "  \"machine\": {{\"cpu\": {}, \"logical_cpus\": {}, \"mhz\": {}, \"simd\": {}, \"os\": {}, "
      "\"compiler\": {}}},\n",
      json_string(r.machine.cpu), r.machine.logical_cpus, num(r.machine.mhz),
      json_string(r.machine.simd), json_string(r.machine.os), json_string(r.machine.compiler)));
  o.append(fmt::format("  \"date_utc\": {},\n  \"threads\": {},\n  \"cloud\": {},\n",
                       json_string(r.date_utc), r.threads, json_string(r.cloud)));
  o.append("  \"workloads\": [");
  for (std::size_t w = 0; w < r.workloads.size(); ++w) {
    const WorkloadResult& x = r.workloads[w];
    o.append(w == 0 ? "\n" : ",\n");
    o.append(fmt::format("    {{\"workload\": {}, \"label\": {}, \"points\": {}, \"voxels\": {},\n",
                         json_string(x.workload), json_string(x.label), x.points, x.voxels));
    o.append("     \"phases\": {");
    for (std::size_t p = 0; p < x.phases.size(); ++p) {
      o.append(fmt::format("{}{}: {}", p == 0 ? "" : ", ", json_string(x.phases[p].name),
                           summary_us(x.phases[p].us)));
    }
    o.append("},\n");
    o.append(fmt::format(
        "     \"cycle_us\": {{\"median\": {}, \"p99\": {}, \"max\": {}}}, "
        "\"samples\": {},\n",
        num(x.cycle_us.median), num(x.cycle_us.p99), num(x.cycle_us.max), x.cycle_us.samples));
    o.append(fmt::format(
        "     \"model_bytes\": {}, \"peak_rss_bytes\": {}, \"timed_allocations\": {},\n",
        x.model_bytes, x.peak_rss_bytes, x.timed_allocations));
    o.append("     \"peers\": {");
    for (std::size_t p = 0; p < x.peers.size(); ++p) {
      const PeerResult& peer = x.peers[p];
      o.append(fmt::format(
          "{}{}: {{\"label\": {}, \"median_us\": {}, \"p99_us\": {}, \"max_us\": {}, "
          "\"voxels\": {}, \"samples\": {}, \"ours_median_us\": {}, \"ratio_to_ours\": {}{}}}",
          p == 0 ? "" : ",\n               ", json_string(peer.key), json_string(peer.label),
          num(peer.us.median), num(peer.us.p99), num(peer.us.max), peer.voxels, peer.us.samples,
          num(peer.baseline_us > 0.0 ? peer.baseline_us : x.cycle_us.median),
          num((peer.baseline_us > 0.0 ? peer.us.median / peer.baseline_us
                                      : peer.us.median / x.cycle_us.median)),
          peer.note.empty() ? std::string() : ", \"note\": " + json_string(peer.note)));
    }
    o.append("}");
    for (const auto& [k, v] : x.numbers)
      o.append(fmt::format(",\n     {}: {}", json_string(k), num(v)));
    for (const auto& [k, v] : x.strings)
      o.append(fmt::format(",\n     {}: {}", json_string(k), json_string(v)));
    o.append("}");
  }
  o.append("\n  ],\n  \"targets\": [");
  for (std::size_t t = 0; t < r.targets.size(); ++t) {
    const TargetCheck& c = r.targets[t];
    o.append(fmt::format(
        "{}\n    {{\"what\": {}, \"value\": {}, \"relation\": {}, \"limit\": {}, \"unit\": {}, "
        "\"met\": {}}}",
        t == 0 ? "" : ",", json_string(c.what), num(c.value), json_string(c.relation), num(c.limit),
        json_string(c.unit), c.met() ? "true" : "false"));
  }
  o.append("\n  ]\n}\n");
  return o;
}

std::string human_table(const BenchReport& r) {
  std::string o;
  o.append(fmt::format("Machine: {} ({} logical CPUs, {:.0f} MHz, {}), {}; {} thread(s)\n",
                       r.machine.cpu, r.machine.logical_cpus, r.machine.mhz, r.machine.simd,
                       r.machine.os, r.threads));
  const auto row = [&](const std::string& who, const Summary& s, std::size_t voxels,
                       const std::string& ratio) {
    o.append(fmt::format("  {:<44} {:>10} {:>10} {:>10} {:>10}  {}\n", who, us_text(s.median),
                         us_text(s.p99), us_text(s.max),
                         voxels == 0 ? std::string() : std::to_string(voxels), ratio));
  };
  for (const WorkloadResult& w : r.workloads) {
    o.append(fmt::format("\n{} — {}: {} points, model {:.1f} MiB, peak RSS {:.0f} MiB\n",
                         w.workload, w.label, w.points,
                         static_cast<double>(w.model_bytes) / 1048576.0,
                         static_cast<double>(w.peak_rss_bytes) / 1048576.0));
    o.append(fmt::format("  {:<44} {:>10} {:>10} {:>10} {:>10}  {}\n", "", "median", "p99", "max",
                         "voxels", "peer / ours"));
    for (const PhaseResult& p : w.phases) {
      if (p.name == "cycle") continue;
      row("  " + p.name, p.us, 0, "");
    }
    row("SensorClouds", w.cycle_us, w.voxels, "");
    for (const PeerResult& p : w.peers) {
      const double base = p.baseline_us > 0.0 ? p.baseline_us : w.cycle_us.median;
      const double ratio = base > 0.0 ? p.us.median / base : 0.0;
      row(p.label, p.us, p.voxels,
          fmt::format("{:.1f}x{}", ratio, p.note.empty() ? "" : "  (" + p.note + ")"));
    }
    for (const auto& [k, v] : w.numbers) {
      const bool integral = std::isfinite(v) && v == std::floor(v) && std::fabs(v) < 1e15;
      o.append(integral ? fmt::format("  {} = {:.0f}\n", k, v)
                        : fmt::format("  {} = {:.4g}\n", k, v));
    }
    for (const auto& [k, v] : w.strings) o.append(fmt::format("  {}: {}\n", k, v));
  }
  if (!r.targets.empty()) {
    o.append("\nTargets:\n");
    for (const TargetCheck& t : r.targets) {
      o.append(fmt::format("  [{}] {}: {:.3g}{} (target {} {:.3g}{})\n", t.met() ? "met " : "MISS",
                           t.what, t.value, t.unit, t.relation, t.limit, t.unit));
    }
  }
  return o;
}

}  // namespace sc::cli
