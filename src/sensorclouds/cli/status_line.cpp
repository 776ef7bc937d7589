#include "sensorclouds/cli/status_line.hpp"

#include <fmt/core.h>

namespace sc::cli {

std::string status_line(const Pipeline& p, double cycles_per_s, const std::string& found) {
  const auto t = [&](StageId s) { return p.timing(s).summary(); };
  const DurationSummary ins = t(StageId::insert), agg = t(StageId::aggregate),
                        pro = t(StageId::process), cyc = t(StageId::cycle);
  std::uint64_t points = 0, dropped = 0;
  for (const InserterStats& s : p.inserter_stats()) {
    points += s.cycle.points;
    dropped += s.cycle.dropped();
  }
  return fmt::format(
      "cycle {} | {:.1f} Hz | cycle p50 {:.0f} p99 {:.0f} us | insert {:.0f}/{:.0f} aggregate "
      "{:.0f}/{:.0f} "
      "process {:.0f}/{:.0f} us | points {} | voxels {} | dropped {} | {}",
      p.cycles(), cycles_per_s, cyc.p50_us, cyc.p99_us, ins.p50_us, ins.p99_us, agg.p50_us,
      agg.p99_us, pro.p50_us, pro.p99_us, points, p.active_voxels(), dropped, found);
}

}  // namespace sc::cli
