// The `dds` workloads of `sensorclouds bench`: what the DDS transport costs, between two
// processes on loopback (the bench and a publisher it starts: `sensorclouds bench-dds-peer`).
//   dds-latency   300,000-point PointCloud2s (x, y, z, intensity: 4.8 MB) at 10 Hz, best effort
//                 and reliable: the time from the publisher's write to our reader's callback
//                 with the message decoded (both on this machine's clock), beside one memcpy of
//                 the same bytes (the floor of any copy)
//   dds-streams   three 640 x 480 depth streams (Image 32FC1, 1.2 MB) at 30 Hz each, reliable
//                 (keep last 10), for `stream_s` seconds: frames sent, received, lost
#pragma once

#include <string>
#include <vector>

#include "sensorclouds/cli/bench_progress.hpp"
#include "sensorclouds/cli/bench_report.hpp"

namespace sc::cli {

inline constexpr double kDdsStreamS = 60.0;
inline constexpr int kDdsLatencyMessages = 300;
inline constexpr std::size_t kDdsLatencyPoints = 300000;

std::vector<WorkloadResult> dds_workloads(int messages, double stream_s, Progress& progress,
                                          std::vector<TargetCheck>& targets);

/// The publisher's side, run as `sensorclouds bench-dds-peer ROLE ...` (a hidden subcommand).
int run_dds_peer(const std::vector<std::string>& args);

}  // namespace sc::cli
