// The live status line of real-time runs: cycle rate, per-stage p50/p99, points, voxels, drops.
#pragma once

#include <string>

#include "sensorclouds/core/pipeline.hpp"

namespace sc::cli {

/// One line summarising the pipeline's recent cycles; `found` describes what the processors
/// found (e.g. "band 1,204 voxels").
std::string status_line(const Pipeline& pipeline, double cycles_per_s, const std::string& found);

}  // namespace sc::cli
