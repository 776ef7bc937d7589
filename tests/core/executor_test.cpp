// The pipeline's thread pool: with several threads its workers really run, also for a caller
// that pins itself to one CPU after building it (as the real-time runner does), and
// keep_workers_off() keeps them off that CPU.
#include "sensorclouds/core/executor.hpp"

#include <gtest/gtest.h>
#include <sched.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <thread>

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
