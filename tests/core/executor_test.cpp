// The pipeline's thread pool: every index once in ranges of the grain, nested loops and
// concurrent callers; with several threads its workers really run, also for a caller that pins
// itself to one CPU after building it (as the real-time runner does), and keep_workers_off()
// keeps them off that CPU.
#include "sensorclouds/core/executor.hpp"

#include <gtest/gtest.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

namespace sc {
namespace {

// Pins the calling thread to one CPU for the scope; restores its affinity after.
class PinnedToOneCpu {
 public:
  PinnedToOneCpu() {
    if (::sched_getaffinity(0, sizeof(saved_), &saved_) != 0) return;
    cpu_ = ::sched_getcpu();
    if (cpu_ < 0) return;
    cpu_set_t one;
    CPU_ZERO(&one);
    CPU_SET(cpu_, &one);
    pinned_ = ::sched_setaffinity(0, sizeof(one), &one) == 0;
  }
  ~PinnedToOneCpu() {
    if (pinned_) (void)::sched_setaffinity(0, sizeof(saved_), &saved_);
  }
  bool pinned() const { return pinned_; }
  int cpu() const { return cpu_; }

 private:
  cpu_set_t saved_{};
  int cpu_ = -1;
  bool pinned_ = false;
};

int allowed_cpus() {
  cpu_set_t s;
  return ::sched_getaffinity(0, sizeof(s), &s) == 0 ? CPU_COUNT(&s) : 1;
}

struct Seen {
  std::mutex mutex;
  std::set<int> thread_indices;
  std::set<int> worker_cpus;  // the CPUs the ranges run by workers (index > 0) ran on
};

// Ranges that each wait until some range has run on another thread than the caller's (2 s at
// most for the whole call), so that a worker that exists takes part however late it wakes.
void run_ranges(Executor& ex, Seen& seen) {
  std::atomic<bool> worker_ran{false};
  const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  ex.parallel_for(64, 1, [&](std::size_t, std::size_t) {
    const int index = ex.thread_index();
    if (index > 0) worker_ran = true;
    while (!worker_ran && std::chrono::steady_clock::now() < give_up) std::this_thread::yield();
    const std::lock_guard lock(seen.mutex);
    seen.thread_indices.insert(index);
    if (index > 0) seen.worker_cpus.insert(::sched_getcpu());
  });
}

TEST(Executor, ItsWorkersRunForACallerThatPinsItselfAfterBuildingIt) {
  if (allowed_cpus() < 2) GTEST_SKIP() << "needs two CPUs";
  Executor ex(2);
  const PinnedToOneCpu pin;
  ASSERT_TRUE(pin.pinned());
  Seen seen;
  run_ranges(ex, seen);
  EXPECT_EQ(seen.thread_indices, (std::set<int>{0, 1}));
}

TEST(Executor, KeepsItsWorkersOffTheCpuItIsTold) {
  if (allowed_cpus() < 2) GTEST_SKIP() << "needs two CPUs";
  Executor ex(2);
  const PinnedToOneCpu pin;
  ASSERT_TRUE(pin.pinned());
  ex.keep_workers_off(pin.cpu());
  Seen seen;
  for (int round = 0; round < 5; ++round) run_ranges(ex, seen);
  EXPECT_EQ(seen.thread_indices, (std::set<int>{0, 1}));
  ASSERT_FALSE(seen.worker_cpus.empty());
  EXPECT_EQ(seen.worker_cpus.count(pin.cpu()), 0u) << "a worker ran on the caller's CPU";

  // Released: the workers may run anywhere again, and still run.
  ex.keep_workers_off(-1);
  Seen after;
  run_ranges(ex, after);
  EXPECT_EQ(after.thread_indices, (std::set<int>{0, 1}));
}

// Every index visited exactly once, in ranges of `grain` (the last one shorter), whatever the
// thread count, range length and grain: counted per index against the plain loop's answer.
TEST(Executor, EveryIndexOnceInRangesOfTheGrain) {
  for (const int threads : {2, 3, 5}) {
    Executor ex(threads);
    for (const std::size_t n : {std::size_t{0}, std::size_t{1}, std::size_t{7}, std::size_t{64},
                                std::size_t{1000}, std::size_t{100003}}) {
      for (const std::size_t grain : {std::size_t{1}, std::size_t{3}, std::size_t{64},
                                      std::size_t{5000}}) {
        std::vector<std::atomic<int>> visits(n);
        std::atomic<std::size_t> bad_ranges{0};
        std::atomic<int> bad_index{0};
        ex.parallel_for(n, grain, [&](std::size_t b, std::size_t e) {
          // A range starts on a multiple of the grain and is one grain long, the last excepted.
          if (b % grain != 0 || e <= b || (e - b != grain && e != n)) ++bad_ranges;
          const int t = ex.thread_index();
          if (t < 0 || t >= threads) ++bad_index;
          for (std::size_t i = b; i < e; ++i) visits[i].fetch_add(1, std::memory_order_relaxed);
        });
        std::size_t wrong = 0;
        for (std::size_t i = 0; i < n; ++i) wrong += visits[i].load() != 1;
        EXPECT_EQ(wrong, 0u) << threads << " threads, n " << n << ", grain " << grain;
        if (n > grain) {
          EXPECT_EQ(bad_ranges.load(), 0u) << threads << " threads, n " << n << ", grain " << grain;
        }
        EXPECT_EQ(bad_index.load(), 0);
      }
    }
  }
}

// A parallel_for inside one of the executor's ranges runs on the thread that calls it, whole.
TEST(Executor, ANestedLoopRunsOnItsCaller) {
  Executor ex(2);
  std::atomic<std::size_t> inner{0}, foreign{0};
  ex.parallel_for(16, 1, [&](std::size_t, std::size_t) {
    const auto me = std::this_thread::get_id();
    ex.parallel_for(100, 1, [&](std::size_t b, std::size_t e) {
      if (std::this_thread::get_id() != me) ++foreign;
      inner += e - b;
    });
  });
  EXPECT_EQ(inner.load(), 1600u);
  EXPECT_EQ(foreign.load(), 0u);
}

// Two threads calling the same executor at once: their jobs run one after the other, each
// whole and each once.
TEST(Executor, CallersOnTwoThreadsTakeTurns) {
  Executor ex(2);
  std::vector<std::atomic<int>> a(20000), b(20000);
  const auto fill = [&](std::vector<std::atomic<int>>& v) {
    for (int round = 0; round < 50; ++round) {
      ex.parallel_for(v.size(), 100, [&](std::size_t lo, std::size_t hi) {
        for (std::size_t i = lo; i < hi; ++i) v[i].fetch_add(1, std::memory_order_relaxed);
      });
    }
  };
  std::thread other([&] { fill(b); });
  fill(a);
  other.join();
  std::size_t wrong = 0;
  for (std::size_t i = 0; i < a.size(); ++i) wrong += a[i].load() != 50 || b[i].load() != 50;
  EXPECT_EQ(wrong, 0u);
}

TEST(Executor, OneThreadRunsEverythingOnTheCaller) {
  Executor ex(1);
  ex.keep_workers_off(0);  // nothing to place
  Seen seen;
  const auto caller = std::this_thread::get_id();
  bool elsewhere = false;
  ex.parallel_for(64, 1, [&](std::size_t, std::size_t) {
    elsewhere |= std::this_thread::get_id() != caller;
    seen.thread_indices.insert(ex.thread_index());
  });
  EXPECT_FALSE(elsewhere);
  EXPECT_EQ(seen.thread_indices, (std::set<int>{0}));
}

}  // namespace
}  // namespace sc
