// Tests of `sensorclouds bench`'s logic: no timings are asserted.
#include <gtest/gtest.h>
#include <oneapi/tbb/cache_aligned_allocator.h>
#include <oneapi/tbb/tbb_allocator.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "sensorclouds/cli/alloc_counter.hpp"
#include "sensorclouds/cli/bench_occupancy.hpp"
#include "sensorclouds/cli/bench_progress.hpp"
#include "sensorclouds/cli/bench_report.hpp"
#include "sensorclouds/cli/bench_stats.hpp"
#include "sensorclouds/cli/bench_workloads.hpp"

namespace sc::cli {
namespace {

// --- statistics ---------------------------------------------------------------------------------

// The nearest-rank percentile by its definition: the smallest sample v such that at least
// ceil(q n) samples are <= v.
double brute_percentile(const std::vector<double>& s, double q) {
  const auto need = static_cast<std::size_t>(std::ceil(q * static_cast<double>(s.size())));
  double best = INFINITY;
  for (double v : s) {
    const auto at_most = static_cast<std::size_t>(
        std::count_if(s.begin(), s.end(), [&](double w) { return w <= v; }));
    if (at_most >= std::max<std::size_t>(need, 1) && v < best) best = v;
  }
  return best;
}

// The k-th smallest sample (1-based) by its definition: the smallest v with at least k samples
// <= v.
double brute_kth(const std::vector<double>& s, std::size_t k) {
  double best = INFINITY;
  for (double v : s) {
    const auto at_most = static_cast<std::size_t>(
        std::count_if(s.begin(), s.end(), [&](double w) { return w <= v; }));
    if (at_most >= k && v < best) best = v;
  }
  return best;
}

double brute_median(const std::vector<double>& s) {
  const std::size_t n = s.size();
  return n % 2 == 1 ? brute_kth(s, (n + 1) / 2)
                    : 0.5 * (brute_kth(s, n / 2) + brute_kth(s, n / 2 + 1));
}

// The peers the README promises are in the bench: a build configured to require them (the
// default wherever the tests are built) that lacks one fails here, not silently in a skip.
TEST(BenchPeers, TheBuildComparesWithPclAndOctoMap) {
  if (!SC_PEERS_REQUIRED) GTEST_SKIP() << "configured with SC_REQUIRE_PEERS=OFF";
  EXPECT_TRUE(bench_has_pcl());
  EXPECT_TRUE(bench_has_octomap());
}

TEST(BenchStats, PercentilesMatchBruteForceOnRandomSamples) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const std::size_t n = 1 + rng() % 300;
    std::vector<double> s(n);
    std::lognormal_distribution<double> d(3.0, 1.0);
    const bool ties = trial % 3 == 0;
    for (double& v : s) v = ties ? std::round(d(rng) / 10.0) : d(rng);
    const Summary sum = summarize(s);
    ASSERT_EQ(sum.samples, n);
    EXPECT_EQ(sum.p99, brute_percentile(s, 0.99));
    EXPECT_EQ(sum.max, *std::max_element(s.begin(), s.end()));
    EXPECT_EQ(sum.min, *std::min_element(s.begin(), s.end()));
    EXPECT_DOUBLE_EQ(sum.median, brute_median(s));
    std::vector<double> sorted = s;
    std::sort(sorted.begin(), sorted.end());
    for (double q : {0.0, 0.1, 0.5, 0.9, 0.99, 1.0}) {
      EXPECT_EQ(percentile_sorted(sorted, q), brute_percentile(s, q)) << "q " << q << " n " << n;
    }
  }
}

TEST(BenchStats, SmallCasesByHand) {
  EXPECT_EQ(summarize({}).samples, 0u);
  const Summary one = summarize({5.0});
  EXPECT_EQ(one.median, 5.0);
  EXPECT_EQ(one.p99, 5.0);
  const Summary two = summarize({4.0, 2.0});
  EXPECT_EQ(two.median, 3.0);
  EXPECT_EQ(two.p99, 4.0);
  // 100 samples 1..100: p99 is the 99th smallest.
  std::vector<double> hundred;
  for (int i = 100; i >= 1; --i) hundred.push_back(i);
  EXPECT_EQ(summarize(hundred).p99, 99.0);
  EXPECT_EQ(summarize(hundred).median, 50.5);
}

// --- allocation counter -----------------------------------------------------------------------

void* volatile g_sink = nullptr;  // keeps the compiler from eliding the controls' allocations

TEST(AllocCounter, CatchesAControlThatAllocates) {
  if (!alloc_counter_active()) GTEST_SKIP() << "sanitizer build: the counter is compiled out";
  // operator new
  alloc_counter_start();
  auto p = std::make_unique<std::vector<int>>(1000);
  g_sink = p.get();
  EXPECT_GE(alloc_counter_stop(), 2u);  // the vector and its elements
  // malloc
  alloc_counter_start();
  g_sink = std::malloc(64);
  EXPECT_EQ(alloc_counter_stop(), 1u);
  std::free(g_sink);
  // aligned operator new
  alloc_counter_start();
  struct alignas(64) Line {
    char bytes[64];
  };
  auto line = std::make_unique<Line>();
  g_sink = line.get();
  EXPECT_EQ(alloc_counter_stop(), 1u);
  // another thread's allocation counts too (the thread exists before counting starts)
  std::atomic<int> step{0};
  std::thread worker([&] {
    while (step.load() == 0) std::this_thread::yield();
    g_sink = new int(1);
    step.store(2);
  });
  alloc_counter_start();
  step.store(1);
  while (step.load() != 2) std::this_thread::yield();
  const std::uint64_t threaded = alloc_counter_stop();
  worker.join();
  delete static_cast<int*>(g_sink);
  EXPECT_EQ(threaded, 1u);
}

// Allocators that bypass malloc: oneTBB's (libtbbmalloc serves a 1 MiB block from memory it
// mapped itself, or from its cache), and a plain anonymous mapping.
TEST(AllocCounter, SeesTbbsAllocatorsAndTheKernelsMemoryCalls) {
  if (!alloc_counter_active()) GTEST_SKIP() << "sanitizer build: the counter is compiled out";
  tbb::cache_aligned_allocator<char> cache_aligned;
  for (int round = 0; round < 3; ++round) {
    alloc_counter_start();
    char* block = cache_aligned.allocate(std::size_t{1} << 20);
    g_sink = block;
    const std::uint64_t n = alloc_counter_stop();
    if (round == 0) {
      EXPECT_GE(n, 1u);  // the first also loads libtbbmalloc and maps its memory
    } else {
      EXPECT_EQ(n, 1u) << "round " << round;  // from tbbmalloc's cache: only the entry point
    }
    cache_aligned.deallocate(block, std::size_t{1} << 20);
  }
  tbb::tbb_allocator<double> plain;
  alloc_counter_start();
  double* d = plain.allocate(1000);
  g_sink = d;
  EXPECT_EQ(alloc_counter_stop(), 1u);
  plain.deallocate(d, 1000);

  alloc_counter_start();
  void* m = ::mmap(nullptr, std::size_t{1} << 20, PROT_READ | PROT_WRITE,
                   MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  const std::uint64_t mapped = alloc_counter_stop();
  ASSERT_NE(m, MAP_FAILED);
  static_cast<char*>(m)[4096] = 1;  // the mapping really works
  alloc_counter_start();
  void* grown = ::mremap(m, std::size_t{1} << 20, std::size_t{2} << 20, MREMAP_MAYMOVE);
  const std::uint64_t remapped = alloc_counter_stop();
  ASSERT_NE(grown, MAP_FAILED);
  EXPECT_EQ(static_cast<char*>(grown)[4096], 1);
  ::munmap(grown, std::size_t{2} << 20);
  EXPECT_EQ(mapped, 1u);
  EXPECT_EQ(remapped, 1u);
  alloc_counter_start();
  void* top = ::sbrk(0);  // asks, grows nothing
  EXPECT_EQ(alloc_counter_stop(), 0u);
  EXPECT_NE(top, reinterpret_cast<void*>(-1));
}

TEST(AllocCounter, CountsNothingWithoutAllocation) {
  if (!alloc_counter_active()) GTEST_SKIP() << "sanitizer build: the counter is compiled out";
  std::vector<int> v;
  v.reserve(100);
  alloc_counter_start();
  for (int i = 0; i < 100; ++i) v.push_back(i);
  EXPECT_EQ(alloc_counter_stop(), 0u);
}

TEST(AllocCounter, StopsCountingWhenStopped) {
  if (!alloc_counter_active()) GTEST_SKIP() << "sanitizer build: the counter is compiled out";
  AllocCount c;
  const std::uint64_t n = c.stop();
  auto p = std::make_unique<int>(3);
  EXPECT_EQ(alloc_counter_count(), n);
  EXPECT_EQ(*p, 3);
}

// --- OctoMap agreement --------------------------------------------------------------------------

TEST(OccupancyAgreement, TinyHandMadeCase) {
  // Ours: 5 voxels; theirs: 5 voxels; 4 in common, of which 3 agree.
  const std::vector<ClassifiedVoxel> ours = {{0, 0, 0, true},      // both occupied
                                             {1, 0, 0, false},     // both free
                                             {2, 0, 0, false},     // both free
                                             {0, 1, 0, true},      // ours occupied, theirs free
                                             {5, 5, 5, true}};     // ours only
  const std::vector<ClassifiedVoxel> theirs = {{-1, 0, 0, false},  // theirs only
                                               {0, 1, 0, false},
                                               {2, 0, 0, false},
                                               {0, 0, 0, true},
                                               {1, 0, 0, false}};
  const OccupancyAgreement a = compare_occupancy(ours, theirs);
  EXPECT_EQ(a.both, 4u);
  EXPECT_EQ(a.agree, 3u);
  EXPECT_EQ(a.occupied_both, 1u);
  EXPECT_EQ(a.free_both, 2u);
  EXPECT_EQ(a.only_ours, 1u);
  EXPECT_EQ(a.only_theirs, 1u);
  EXPECT_DOUBLE_EQ(a.percent(), 75.0);
}

TEST(OccupancyAgreement, NegativeKeysAndRepeatsAndEmpty) {
  EXPECT_DOUBLE_EQ(compare_occupancy({}, {}).percent(), 100.0);
  const OccupancyAgreement a =
      compare_occupancy({{-3, -2, -1, false}, {-3, -2, -1, true}}, {{-3, -2, -1, false}});
  EXPECT_EQ(a.both, 1u);  // the repeat counts once, its first entry wins
  EXPECT_EQ(a.agree, 1u);
}

// --- progress -----------------------------------------------------------------------------------

TEST(Progress, EtaScalesTheEstimateByTheTimeSpent) {
  EXPECT_DOUBLE_EQ(Progress::eta_s(10.0, 5.0, 10.0), 10.0);  // twice as slow as estimated
  EXPECT_DOUBLE_EQ(Progress::eta_s(10.0, 10.0, 3.0), 0.0);
  EXPECT_DOUBLE_EQ(Progress::eta_s(10.0, 0.0, 0.0), 10.0);
  EXPECT_DOUBLE_EQ(Progress::eta_s(100.0, 1.0, 50.0), 99.0);  // too little done: the plan
}

// --- JSON ---------------------------------------------------------------------------------------

// A minimal JSON reader, enough to walk the report: objects, arrays, strings, numbers, literals.
struct Json {
  enum Kind { null, boolean, number, string, array, object } kind = null;
  double num = 0.0;
  bool b = false;
  std::string str;
  std::vector<Json> items;
  std::vector<std::pair<std::string, Json>> members;
  const Json* find(const std::string& k) const {
    for (const auto& [key, v] : members) {
      if (key == k) return &v;
    }
    return nullptr;
  }
};

class JsonParser {
 public:
  explicit JsonParser(std::string s) : s_(std::move(s)) {}
  Json parse() {
    Json v = value();
    ws();
    if (i_ != s_.size()) fail("trailing characters");
    return v;
  }

 private:
  [[noreturn]] void fail(const std::string& what) {
    throw std::runtime_error("JSON: " + what + " at offset " + std::to_string(i_));
  }
  void ws() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  char peek() {
    ws();
    if (i_ >= s_.size()) fail("unexpected end");
    return s_[i_];
  }
  void expect(char c) {
    if (peek() != c) fail(std::string("expected ") + c);
    ++i_;
  }
  std::string string_literal() {
    expect('"');
    std::string out;
    while (i_ < s_.size() && s_[i_] != '"') {
      if (s_[i_] == '\\') {
        ++i_;
        if (i_ >= s_.size()) fail("bad escape");
        const char e = s_[i_];
        if (e == 'u') {
          out.push_back('?');
          i_ += 4;
        } else {
          out.push_back(e == 'n' ? '\n' : e == 't' ? '\t' : e);
        }
      } else {
        if (static_cast<unsigned char>(s_[i_]) < 0x20) fail("control character in string");
        out.push_back(s_[i_]);
      }
      ++i_;
    }
    expect('"');
    return out;
  }
  Json value() {
    Json v;
    const char c = peek();
    if (c == '{') {
      v.kind = Json::object;
      ++i_;
      if (peek() == '}') {
        ++i_;
        return v;
      }
      while (true) {
        std::string k = string_literal();
        expect(':');
        v.members.emplace_back(std::move(k), value());
        if (peek() == ',') {
          ++i_;
          continue;
        }
        expect('}');
        return v;
      }
    }
    if (c == '[') {
      v.kind = Json::array;
      ++i_;
      if (peek() == ']') {
        ++i_;
        return v;
      }
      while (true) {
        v.items.push_back(value());
        if (peek() == ',') {
          ++i_;
          continue;
        }
        expect(']');
        return v;
      }
    }
    if (c == '"') {
      v.kind = Json::string;
      v.str = string_literal();
      return v;
    }
    for (const auto& [lit, kind, bval] :
         {std::tuple{"true", Json::boolean, true}, std::tuple{"false", Json::boolean, false},
          std::tuple{"null", Json::null, false}}) {
      const std::string l = lit;
      if (s_.compare(i_, l.size(), l) == 0) {
        i_ += l.size();
        v.kind = kind;
        v.b = bval;
        return v;
      }
    }
    std::size_t used = 0;
    try {
      v.num = std::stod(s_.substr(i_, 40), &used);
    } catch (const std::exception&) {
      fail("bad value");
    }
    if (used == 0) fail("bad number");
    i_ += used;
    v.kind = Json::number;
    return v;
  }

  std::string s_;
  std::size_t i_ = 0;
};

void expect_number(const Json& o, const std::string& key) {
  const Json* v = o.find(key);
  ASSERT_NE(v, nullptr) << "missing key " << key;
  EXPECT_EQ(v->kind, Json::number) << key;
}

// The documented keys of one workload object.
void expect_workload_keys(const Json& w) {
  ASSERT_EQ(w.kind, Json::object);
  ASSERT_NE(w.find("workload"), nullptr);
  EXPECT_EQ(w.find("workload")->kind, Json::string);
  expect_number(w, "points");
  expect_number(w, "voxels");
  expect_number(w, "model_bytes");
  expect_number(w, "peak_rss_bytes");
  const Json* phases = w.find("phases");
  ASSERT_NE(phases, nullptr);
  ASSERT_EQ(phases->kind, Json::object);
  ASSERT_FALSE(phases->members.empty());
  for (const auto& [name, p] : phases->members) {
    expect_number(p, "median_us");
    expect_number(p, "p99_us");
  }
  const Json* cycle = w.find("cycle_us");
  ASSERT_NE(cycle, nullptr);
  for (const char* k : {"median", "p99", "max"}) expect_number(*cycle, k);
  const Json* peers = w.find("peers");
  ASSERT_NE(peers, nullptr);
  ASSERT_EQ(peers->kind, Json::object);
  for (const auto& [name, p] : peers->members) {
    expect_number(p, "median_us");
    expect_number(p, "voxels");
  }
}

BenchReport sample_report() {
  BenchReport r;
  r.machine = read_machine_info();
  r.date_utc = "2024-01-01T00:00:00Z";
  r.cloud = "a \"quoted\" name\\with\ttab";
  WorkloadResult w;
  w.workload = "insert-small";
  w.label = "label";
  w.points = 10;
  w.voxels = 7;
  w.phases = {{"insert", summarize({1.0, 2.0, 3.0})}, {"cycle", summarize({2.0, 3.0, 4.0})}};
  w.cycle_us = summarize({2.0, 3.0, 4.0});
  w.model_bytes = 1234;
  w.peak_rss_bytes = 5678;
  w.peers.push_back({"pcl_voxelgrid", "PCL VoxelGrid", summarize({10.0, 12.0}), 7, ""});
  w.numbers.push_back({"not_finite", NAN});
  w.numbers.push_back({"agreement_pct", 99.25});
  r.workloads.push_back(w);
  r.targets.push_back({"x", 2.0, ">=", 6.0, "x"});
  return r;
}

TEST(BenchJson, ReportHasTheDocumentedKeys) {
  const BenchReport r = sample_report();
  const Json doc = JsonParser(to_json(r)).parse();
  ASSERT_EQ(doc.kind, Json::object);
  const Json* machine = doc.find("machine");
  ASSERT_NE(machine, nullptr);
  ASSERT_NE(machine->find("cpu"), nullptr);
  expect_number(*machine, "logical_cpus");
  EXPECT_EQ(doc.find("cloud")->str, r.cloud);
  const Json* workloads = doc.find("workloads");
  ASSERT_NE(workloads, nullptr);
  ASSERT_EQ(workloads->items.size(), 1u);
  const Json& w = workloads->items[0];
  expect_workload_keys(w);
  EXPECT_EQ(w.find("workload")->str, "insert-small");
  EXPECT_EQ(w.find("points")->num, 10.0);
  EXPECT_EQ(w.find("cycle_us")->find("median")->num, 3.0);
  EXPECT_EQ(w.find("peers")->find("pcl_voxelgrid")->find("median_us")->num, 11.0);
  EXPECT_EQ(w.find("not_finite")->kind, Json::null);
  EXPECT_DOUBLE_EQ(w.find("agreement_pct")->num, 99.25);
  const Json* targets = doc.find("targets");
  ASSERT_EQ(targets->items.size(), 1u);
  EXPECT_FALSE(targets->items[0].find("met")->b);
}

TEST(BenchJson, MachineIsRead) {
  const MachineInfo m = read_machine_info();
  EXPECT_GT(m.logical_cpus, 0);
}

// --- one short run
// --------------------------------------------------------------------------------

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

TEST(BenchRun, InsertSmallWithThreeRepsThroughTheCommandLine) {
  const std::string json = ::testing::TempDir() + "sc_bench_test.json";
  std::remove(json.c_str());
  const std::string cmd = std::string(SC_SENSORCLOUDS_EXE) +
                          " bench insert-small --reps 3 --json " + json + " > " + json +
                          ".out 2>&1";
  const int rc = std::system(cmd.c_str());
  ASSERT_EQ(rc, 0) << read_file(json + ".out");
  const Json doc = JsonParser(read_file(json)).parse();
  const Json* workloads = doc.find("workloads");
  ASSERT_NE(workloads, nullptr);
  ASSERT_EQ(workloads->items.size(), 1u);
  const Json& w = workloads->items[0];
  expect_workload_keys(w);
  EXPECT_EQ(w.find("workload")->str, "insert-small");
  EXPECT_EQ(w.find("points")->num, 43941.0);
  EXPECT_EQ(w.find("samples")->num, 3.0);
  EXPECT_EQ(w.find("timed_allocations")->num, 0.0);
  for (const char* phase : {"insert", "aggregate", "reset", "cycle"})
    EXPECT_NE(w.find("phases")->find(phase), nullptr) << phase;
  if (bench_has_pcl()) {
    // PCL's VoxelGrid sees the same points and the same voxel boundaries as ours.
    const Json* pcl = w.find("peers")->find("pcl_voxelgrid");
    ASSERT_NE(pcl, nullptr);
    EXPECT_EQ(pcl->find("voxels")->num, w.find("voxels")->num);
  }
  const std::string table = read_file(json + ".out");
  EXPECT_NE(table.find("SensorClouds"), std::string::npos);
}

TEST(BenchRun, UnknownWorkloadIsBadInput) {
  const std::string cmd =
      std::string(SC_SENSORCLOUDS_EXE) + " bench no-such-workload > /dev/null 2>&1";
  const int rc = std::system(cmd.c_str());
  ASSERT_TRUE(WIFEXITED(rc));
  EXPECT_EQ(WEXITSTATUS(rc), 2);
}

TEST(BenchRun, UnknownWorkloadThrowsInTheLibrary) {
  BenchOptions o;
  o.workloads = {"cell_cycle"};
  EXPECT_THROW(run_bench(o, nullptr), std::invalid_argument);
}

// The full cell: one result per thread count, every timed cycle counted, the three sensors'
// frames inserted (RGB-D pixels plus laser beams, a thermal image every third or fourth
// cycle), nothing allocated inside the cycles, and a p99 target per result.
TEST(BenchRun, CellCycleTimesTheThreeSensorCellWithOneAndTwoThreads) {
  BenchOptions o;
  o.workloads = {"cell-cycle"};
  o.reps = 12;
  const BenchReport report = run_bench(o, nullptr);
  ASSERT_EQ(report.workloads.size(), 2U);
  for (std::size_t i = 0; i < 2; ++i) {
    const WorkloadResult& w = report.workloads[i];
    EXPECT_EQ(w.workload, "cell-cycle");
    EXPECT_EQ(w.cycle_us.samples, 12U);
    EXPECT_GT(w.cycle_us.median, 0.0);
    EXPECT_LE(w.cycle_us.median, w.cycle_us.p99);
    EXPECT_EQ(w.timed_allocations, 0U);
    // 640 x 480 pixels each cycle, 541 beams on 25 of every 30 cycles.
    EXPECT_GE(w.points, 640U * 480U);
    EXPECT_LE(w.points, 640U * 480U + 541U);
    EXPECT_GT(w.voxels, 10000U);
    double threads = 0.0, thermal = 0.0;
    for (const auto& [key, value] : w.numbers) {
      if (key == "threads") threads = value;
      if (key == "thermal_cycles") thermal = value;
    }
    EXPECT_EQ(threads, static_cast<double>(i + 1));
    EXPECT_GE(thermal, 3.0);  // 9 Hz of 30: 3 or 4 of 12 cycles
    EXPECT_LE(thermal, 4.0);
  }
  std::size_t cell_targets = 0;
  for (const TargetCheck& t : report.targets) cell_targets += t.what.rfind("cell-cycle", 0) == 0;
  EXPECT_EQ(cell_targets, 2U);
}

// The ICP race: ours and PCL's on the same starts, each with its errors against the camera's
// true pose, and our accuracy targets; a build without PCL cannot race, and says so.
TEST(BenchRun, IcpRacesPclFromTheSameStartsAndChecksOurAccuracy) {
  BenchOptions o;
  o.workloads = {"icp"};
  o.reps = 2;
  if (!bench_has_pcl()) {
    EXPECT_THROW(run_bench(o, nullptr), std::runtime_error);
    return;
  }
  const BenchReport report = run_bench(o, nullptr);
  ASSERT_EQ(report.workloads.size(), 1U);
  const WorkloadResult& w = report.workloads[0];
  EXPECT_EQ(w.workload, "icp");
  EXPECT_EQ(w.cycle_us.samples, 2U);
  ASSERT_EQ(w.peers.size(), 2U);
  EXPECT_EQ(w.peers[0].key, "pcl_icp_with_normals");
  for (const PeerResult& p : w.peers) EXPECT_EQ(p.us.samples, 2U);
  std::map<std::string, double> n(w.numbers.begin(), w.numbers.end());
  for (const std::string who : {"ours", "pcl", "pcl_two_stage"}) {
    ASSERT_TRUE(n.contains(who + "_translation_error_max_mm")) << who;
    EXPECT_LE(n[who + "_translation_error_median_mm"], n[who + "_translation_error_max_mm"]);
    EXPECT_LE(n[who + "_rotation_error_median_deg"], n[who + "_rotation_error_max_deg"]);
  }
  EXPECT_EQ(n["ours_converged"], 2.0);
  EXPECT_LE(n["ours_translation_error_max_mm"], 10.0);
  EXPECT_LE(n["ours_rotation_error_max_deg"], 0.5);
  std::size_t icp_targets = 0;
  for (const TargetCheck& t : report.targets) {
    if (t.what.rfind("icp:", 0) != 0) continue;
    ++icp_targets;
    EXPECT_TRUE(t.met()) << t.what;
  }
  EXPECT_EQ(icp_targets, 2U);
}

}  // namespace
}  // namespace sc::cli
