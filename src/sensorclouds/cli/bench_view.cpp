#include "sensorclouds/cli/bench_view.hpp"

#include <fmt/core.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>

#include "sensorclouds/cli/bench_monitor.hpp"
#include "sensorclouds/view/cell_feed.hpp"
#include "sensorclouds/view/client.hpp"
#include "sensorclouds/view/server.hpp"

namespace sc::cli {
namespace {

constexpr int kClients = 5;

// The process's resident memory now (/proc/self/statm), bytes.
std::size_t rss_bytes() {
  std::FILE* f = std::fopen("/proc/self/statm", "r");
  if (f == nullptr) return 0;
  unsigned long size = 0, resident = 0;
  const int n = std::fscanf(f, "%lu %lu", &size, &resident);
  std::fclose(f);
  return n == 2 ? resident * static_cast<std::size_t>(::sysconf(_SC_PAGESIZE)) : 0;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// The viewer as `--view` runs it (default caps), on a free loopback port, with clients.
class Viewer : public CycleObserver {
 public:
  Viewer(const app::Application& a, int clients, bool stalled, double stall_s)
      : stalled_(stalled), stall_s_(stall_s) {
    view::ServerOptions o;
    o.port = 0;
    o.log = [](std::string_view) {};
    server_ = std::make_unique<view::ViewServer>(o);
    feed_ = std::make_unique<view::CellFeed>(a, *server_);
    server_->start();
    feed_->start();
    for (int i = 0; i < clients; ++i) {
      clients_.push_back(
          std::make_unique<view::ViewClient>("127.0.0.1", server_->port(), 10.0, false));
      clients_.back()->subscribe_all();
      if (stalled) clients_.back()->pause(true);
    }
    start_ = std::chrono::steady_clock::now();
    next_sample_s_ = 0.0;
  }
  void after_cycle(const app::Application& a, const app::CycleReport& report) override {
    feed_->on_cycle(a, report);
    if (!stalled_) return;
    const double s = seconds();
    if (s >= next_sample_s_) {
      rss_.push_back(rss_bytes());
      queued_.push_back(server_->stats().queued_bytes);
      next_sample_s_ += 1.0;
    }
  }
  bool done() const override { return stalled_ && seconds() >= stall_s_; }
  void finish(WorkloadResult& r) override {
    const view::ServerStats s = server_->stats();
    const view::FeedStats f = feed_->stats();
    std::uint64_t received = 0, bytes = 0;
    for (const auto& c : clients_) {
      const view::ClientCounts k = c->counts();
      for (const auto& [topic, n] : k.messages) received += n;
      bytes += k.bytes;
    }
    r.numbers.push_back({"clients", static_cast<double>(clients_.size())});
    r.numbers.push_back({"captures", static_cast<double>(f.encoded)});
    r.numbers.push_back({"voxels_sent_per_capture", static_cast<double>(f.last_sent)});
    r.numbers.push_back({"frames_sent", static_cast<double>(s.sent)});
    r.numbers.push_back({"frames_dropped", static_cast<double>(s.dropped)});
    r.numbers.push_back({"messages_received", static_cast<double>(received)});
    r.numbers.push_back({"mib_received", static_cast<double>(bytes) / (1 << 20)});
    r.numbers.push_back({"seconds", seconds()});
    if (stalled_ && rss_.size() >= 3) {
      // From the second sample on: the first second starts the connection and the feed.
      const auto [lo, hi] = std::minmax_element(rss_.begin() + 1, rss_.end());
      r.numbers.push_back({"rss_first_mib", static_cast<double>(rss_[1]) / (1 << 20)});
      r.numbers.push_back({"rss_last_mib", static_cast<double>(rss_.back()) / (1 << 20)});
      r.numbers.push_back({"rss_spread_mib", static_cast<double>(*hi - *lo) / (1 << 20)});
      r.numbers.push_back(
          {"queued_max_mib",
           static_cast<double>(*std::max_element(queued_.begin(), queued_.end())) / (1 << 20)});
      std::string series;
      for (const std::size_t v : rss_)
        series +=
            fmt::format("{}{:.1f}", series.empty() ? "" : " ", static_cast<double>(v) / (1 << 20));
      r.strings.push_back({"rss_mib_each_second", series});
    }
  }

 private:
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  }
  bool stalled_;
  double stall_s_;
  std::unique_ptr<view::ViewServer> server_;
  std::unique_ptr<view::CellFeed> feed_;
  std::vector<std::unique_ptr<view::ViewClient>> clients_;
  std::chrono::steady_clock::time_point start_;
  double next_sample_s_ = 0.0;
  std::vector<std::size_t> rss_, queued_;
};

}  // namespace

std::vector<WorkloadResult> view_workloads(int warmup, int reps, int rounds, double stall_s,
                                           Progress& progress, std::vector<TargetCheck>& targets) {
  const ScannedWorld world(progress);
  constexpr int kThreads = 2;
  std::vector<double> alone_p99, viewed_p99;
  std::vector<WorkloadResult> alone, viewed;
  for (int round = 0; round < rounds; ++round) {
    alone.push_back(monitor_cycle(world, kThreads, warmup, reps, progress, {}, true));
    alone_p99.push_back(alone.back().cycle_us.p99);
    viewed.push_back(monitor_cycle(
        world, kThreads, warmup, reps, progress,
        [](const app::Application& a) { return std::make_unique<Viewer>(a, kClients, false, 0.0); },
        true));
    viewed_p99.push_back(viewed.back().cycle_us.p99);
  }
  // The round whose p99 is the median stands for each; every round's p99 is listed.
  const auto pick = [](std::vector<WorkloadResult>& runs, const std::vector<double>& p99,
                       const std::string& label) {
    const double m = median(p99);
    std::size_t i = 0;
    while (i + 1 < p99.size() && p99[i] != m) ++i;
    WorkloadResult r = std::move(runs[i]);
    r.workload = "view";
    r.label = label;
    std::string list;
    for (const double v : p99) list += fmt::format("{}{:.0f}", list.empty() ? "" : " ", v);
    r.strings.push_back({"p99_us_each_round", list});
    r.numbers.push_back({"p99_us_median_of_rounds", m});
    return r;
  };
  std::vector<WorkloadResult> out;
  out.push_back(pick(alone, alone_p99,
                     fmt::format("monitored cell, 2 threads, no viewer (median of {} rounds of {} "
                                 "cycles)",
                                 rounds, reps)));
  out.push_back(pick(viewed, viewed_p99,
                     fmt::format("monitored cell, 2 threads, viewer with {} clients reading every "
                                 "channel (median of {} rounds)",
                                 kClients, rounds)));
  const double change = 100.0 * (median(viewed_p99) / median(alone_p99) - 1.0);
  targets.push_back({fmt::format("view: cycle p99 with {} viewer clients against none", kClients),
                     change, "<=", 10.0, "%"});

  // A client that stops reading: the cycles go on for stall_s seconds.
  WorkloadResult s = monitor_cycle(
      world, kThreads, warmup, 0, progress,
      [&](const app::Application& a) { return std::make_unique<Viewer>(a, 1, true, stall_s); },
      true);
  s.workload = "view";
  s.label =
      fmt::format("monitored cell, 2 threads, one viewer client not reading for {:.0f} s", stall_s);
  double spread = 0.0;
  for (const auto& [k, v] : s.numbers)
    if (k == "rss_spread_mib") spread = v;
  targets.push_back(
      {fmt::format("view: server memory spread over {:.0f} s with a client not reading", stall_s),
       spread, "<=", 4.0, "MiB"});
  out.push_back(std::move(s));
  return out;
}

}  // namespace sc::cli
