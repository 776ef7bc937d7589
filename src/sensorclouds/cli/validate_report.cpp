#include "sensorclouds/cli/validate_report.hpp"

#include <fmt/core.h>

#include <algorithm>
#include <map>

namespace sc::cli {
namespace {

std::string json_text(const std::string& s) {
  std::string out = "\"";
  for (const char c : s) {
    if (c == '"' || c == '\\') out.push_back('\\');
    out.push_back(c);
  }
  return out + "\"";
}

}  // namespace

ValidateSummary summarize(const app::ValidateRun& run) {
  ValidateSummary s;
  s.allowed_ms = 1e3 * run.allowed_s;
  std::map<app::ScenarioKind, std::vector<double>> responses, detections;
  std::vector<double> all_detections;
  std::map<app::ScenarioKind, ValidateSummary::Approaches> kinds;
  std::vector<double> all_responses;
  ValidateSummary::Approaches all;
  all.name = "all approaches";
  std::map<std::pair<std::string, std::string>, ValidateSummary::Faults> faults;
  for (const app::ScenarioResult& r : run.results) {
    const app::Scenario& sc = run.scenarios[r.index];
    if (r.kind == app::ScenarioKind::fault) {
      ValidateSummary::Faults& f = faults[{sc.sensor, sc.fault}];
      f.sensor = sc.sensor.empty() ? "joints" : sc.sensor;
      f.fault = sc.fault;
      f.persistent = app::fault_lasts(sc.fault);
      f.limit_ms = 1e3 * sc.fault_limit_s;
      ++f.runs;
      f.in_time += r.fault_in_time;
      f.held += r.fault_held;
      f.false_stops += r.false_stops > 0;
      if (r.fault_latency_s) f.max_latency_ms = std::max(f.max_latency_ms, 1e3 * *r.fault_latency_s);
      else f.max_latency_ms = std::max(f.max_latency_ms, 1e9);  // never stopped
      continue;
    }
    for (ValidateSummary::Approaches* a : {&kinds[r.kind], &all}) {
      ++a->runs;
      a->entered += r.entered;
      a->misses += r.missed;
      a->false_stops += r.false_stops > 0;
      a->not_ready += !r.ran;
      a->longest_unstopped_ms = std::max(a->longest_unstopped_ms, 1e3 * r.longest_unstopped_s);
    }
    kinds[r.kind].name = std::string(app::name_of(r.kind));
    if (r.detection_s) {
      detections[r.kind].push_back(1e3 * *r.detection_s);
      all_detections.push_back(1e3 * *r.detection_s);
    }
    if (r.response_s) {
      responses[r.kind].push_back(1e3 * *r.response_s);
      all_responses.push_back(1e3 * *r.response_s);
    }
  }
  for (auto& [kind, a] : kinds) {
    a.response_ms = cli::summarize(responses[kind]);
    a.detection_ms = cli::summarize(detections[kind]);
    s.kinds.push_back(a);
  }
  all.response_ms = cli::summarize(all_responses);
  all.detection_ms = cli::summarize(all_detections);
  if (all.runs > 0) s.kinds.push_back(all);
  for (auto& [key, f] : faults) s.faults.push_back(f);
  s.passed = all.misses == 0 && all.false_stops == 0 && all.not_ready == 0 &&
             all.response_ms.p99 <= s.allowed_ms + 1e-6;
  for (const ValidateSummary::Faults& f : s.faults) {
    s.passed = s.passed && f.in_time == f.runs && f.false_stops == 0 &&
               (!f.persistent || f.held == f.runs);
  }
  return s;
}

std::string validation_table(const app::ValidateRun& run, const ValidateSummary& s) {
  std::string out = fmt::format(
      "approaches: a miss is the body inside a protective region below STOP for more than "
      "{:.0f} ms (the slowest safety sensor's period + 10 ms); response from the exact entry to "
      "the cycle that decided STOP, plus its compute time\n",
      s.allowed_ms);
  (void)run;
  out += fmt::format(
      "(0 ms: STOP came before the body entered); detection from entering the watched zone (the "
      "region grown by the monitor's detection margin) to STOP\n");
  out += fmt::format("{:<22} {:>5} {:>7} {:>6} {:>6} {:>9} {:>9} {:>9} {:>9} {:>9}\n", "kind",
                     "runs", "entered", "misses", "false", "resp p50", "resp p99", "resp max",
                     "det p50", "det p99");
  for (const ValidateSummary::Approaches& a : s.kinds) {
    out += fmt::format("{:<22} {:>5} {:>7} {:>6} {:>6} {:>6.1f} ms {:>6.1f} ms {:>6.1f} ms {:>6.1f} ms {:>6.1f} ms{}\n",
                       a.name, a.runs, a.entered, a.misses, a.false_stops, a.response_ms.median,
                       a.response_ms.p99, a.response_ms.max, a.detection_ms.median,
                       a.detection_ms.p99,
                       a.not_ready > 0 ? fmt::format("  ({} still in STOP as the walk began)", a.not_ready)
                                       : "");
  }
  if (!s.faults.empty()) {
    out += "faults: STOP within two of the sensor's periods (joints: of the fastest sensor's), "
           "held while the fault lasts\n";
    out += fmt::format("{:<8} {:<11} {:>5} {:>8} {:>6} {:>12} {:>9}\n", "sensor", "fault", "runs",
                       "in time", "held", "latency max", "limit");
    for (const ValidateSummary::Faults& f : s.faults) {
      out += fmt::format("{:<8} {:<11} {:>5} {:>8} {:>6} {:>9.1f} ms {:>6.1f} ms\n", f.sensor,
                         f.fault, f.runs, f.in_time, f.persistent ? fmt::format("{}", f.held) : "-",
                         f.max_latency_ms, f.limit_ms);
    }
  }
  out += fmt::format("{} scenarios in {:.1f} s: {}\n", run.results.size(), run.wall_s,
                     s.passed ? "PASSED" : "FAILED");
  return out;
}

std::string validation_json(const app::ValidateRun& run, const ValidateSummary& s,
                            std::uint64_t seed) {
  std::string out = fmt::format("{{\"seed\":{},\"passed\":{},\"allowed_ms\":{:.3f},\"kinds\":[", seed,
                                s.passed, s.allowed_ms);
  for (std::size_t i = 0; i < s.kinds.size(); ++i) {
    const ValidateSummary::Approaches& a = s.kinds[i];
    out += fmt::format(
        "{}{{\"kind\":{},\"runs\":{},\"entered\":{},\"misses\":{},\"false_stops\":{},"
        "\"not_ready\":{},\"response_ms\":{{\"p50\":{:.3f},\"p99\":{:.3f},\"max\":{:.3f}}},"
        "\"detection_ms\":{{\"p50\":{:.3f},\"p99\":{:.3f},\"max\":{:.3f}}},"
        "\"longest_unstopped_ms\":{:.3f}}}",
        i == 0 ? "" : ",", json_text(a.name), a.runs, a.entered, a.misses, a.false_stops,
        a.not_ready, a.response_ms.median, a.response_ms.p99, a.response_ms.max,
        a.detection_ms.median, a.detection_ms.p99, a.detection_ms.max, a.longest_unstopped_ms);
  }
  out += "],\"faults\":[";
  for (std::size_t i = 0; i < s.faults.size(); ++i) {
    const ValidateSummary::Faults& f = s.faults[i];
    out += fmt::format("{}{{\"sensor\":{},\"fault\":{},\"runs\":{},\"in_time\":{},\"held\":{},"
                       "\"latency_max_ms\":{:.3f},\"limit_ms\":{:.3f}}}",
                       i == 0 ? "" : ",", json_text(f.sensor), json_text(f.fault), f.runs,
                       f.in_time, f.held, f.max_latency_ms, f.limit_ms);
  }
  out += "],\"scenarios\":[";
  for (std::size_t i = 0; i < run.results.size(); ++i) {
    const app::ScenarioResult& r = run.results[i];
    const app::Scenario& sc = run.scenarios[r.index];
    out += fmt::format(
        "{}{{\"index\":{},\"kind\":{},\"note\":{},\"entered\":{},\"entered_s\":{:.4f},"
        "\"response_ms\":{},\"detection_ms\":{},\"longest_unstopped_ms\":{:.3f},\"missed\":{},"
        "\"false_stops\":{}",
        i == 0 ? "" : ",", r.index, json_text(std::string(app::name_of(r.kind))),
        json_text(sc.note), r.entered, r.entered_s,
        r.response_s ? fmt::format("{:.3f}", 1e3 * *r.response_s) : "null",
        r.detection_s ? fmt::format("{:.3f}", 1e3 * *r.detection_s) : "null",
        1e3 * r.longest_unstopped_s, r.missed, r.false_stops);
    if (r.kind == app::ScenarioKind::fault) {
      out += fmt::format(",\"onset_s\":{:.4f},\"latency_ms\":{},\"in_time\":{},\"held\":{},\"reason\":{}",
                         sc.fault_onset_s,
                         r.fault_latency_s ? fmt::format("{:.3f}", 1e3 * *r.fault_latency_s) : "null",
                         r.fault_in_time, r.fault_held, json_text(r.stop_reason));
    } else if (!r.false_stop_reason.empty()) {
      out += fmt::format(",\"false_stop_reason\":{}", json_text(r.false_stop_reason));
    }
    out += "}";
  }
  out += "]}";
  return out;
}

}  // namespace sc::cli
