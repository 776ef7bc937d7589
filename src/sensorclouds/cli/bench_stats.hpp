// Summaries of repeated measurements: median, p99 and max of a set of samples.
#pragma once

#include <cstddef>
#include <span>
#include <vector>

namespace sc::cli {

struct Summary {
  std::size_t samples = 0;
  double median = 0.0;
  double p99 = 0.0;
  double max = 0.0;
  double min = 0.0;
};

/// Nearest-rank percentile of sorted samples: the smallest sample such that at least q of all
/// samples are <= it (q in [0, 1]; q = 0 gives the minimum). 0 for no samples.
double percentile_sorted(std::span<const double> sorted, double q);

/// Median (mean of the two middle samples for an even count), nearest-rank p99, max and min.
/// All zero for no samples.
Summary summarize(std::vector<double> samples);

/// The process's peak resident set so far, in bytes.
std::size_t peak_rss_bytes();

}  // namespace sc::cli
