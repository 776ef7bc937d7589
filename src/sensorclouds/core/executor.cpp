#include "sensorclouds/core/executor.hpp"

#include <tbb/task_scheduler_observer.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <thread>

#if defined(__linux__)
#include <sched.h>
#endif

namespace sc {

// Sets each worker's affinity as it joins the arena (workers join for every parallel call that
// finds them asleep, so a change reaches them at their next one).
class Executor::WorkerPlacement final : public tbb::task_scheduler_observer {
 public:
  explicit WorkerPlacement(tbb::task_arena& arena) : tbb::task_scheduler_observer(arena) {
#if defined(__linux__)
    started_ = ::sched_getaffinity(0, sizeof(allowed_), &allowed_) == 0;
    placed_ = allowed_;
#endif
    observe(true);
  }
  ~WorkerPlacement() override { observe(false); }
  WorkerPlacement(const WorkerPlacement&) = delete;
  WorkerPlacement& operator=(const WorkerPlacement&) = delete;

  void keep_off(int cpu) {
#if defined(__linux__)
    if (!started_) return;
    cpu_set_t placed = allowed_;
    if (cpu >= 0 && cpu < CPU_SETSIZE) CPU_CLR(cpu, &placed);
    if (CPU_COUNT(&placed) == 0) return;  // no other CPU to run on
    const std::lock_guard lock(mutex_);
    placed_ = placed;
    stamp_ = next_stamp();
#else
    (void)cpu;
#endif
  }

  void on_scheduler_entry(bool is_worker) override {
#if defined(__linux__)
    if (!is_worker) return;
    // Once per worker and placement: joining is frequent, and a system call each time is not
    // free. Placements are numbered across executors (a later one may be built where this one
    // was), so a worker's last number tells whether it has this one.
    thread_local std::uint64_t seen = 0;
    const std::lock_guard lock(mutex_);
    if (seen == stamp_) return;
    seen = stamp_;
    (void)::sched_setaffinity(0, sizeof(placed_), &placed_);
#else
    (void)is_worker;
#endif
  }

 private:
  static std::uint64_t next_stamp() {
    static std::atomic<std::uint64_t> last{0};
    return last.fetch_add(1, std::memory_order_relaxed) + 1;
  }

  std::mutex mutex_;
  std::uint64_t stamp_ = next_stamp();
#if defined(__linux__)
  bool started_ = false;
  cpu_set_t allowed_{};
  cpu_set_t placed_{};
#endif
};

Executor::Executor(int threads) : threads_(threads < 1 ? 1 : threads) {
  if (threads_ == 1) return;
  arena_ = std::make_unique<tbb::task_arena>(threads_);
  arena_->initialize();
  placement_ = std::make_unique<WorkerPlacement>(*arena_);
}

Executor::~Executor() = default;

void Executor::keep_workers_off(int cpu) {
  if (!placement_) return;
  placement_->keep_off(cpu);
  // Each worker placed now, rather than at the first parallel call that finds it: until then a
  // worker may wait for work on that CPU, beside the caller. One task per thread, each waiting
  // (a bounded time) until all have started, so that the workers join.
  const auto tasks = static_cast<std::size_t>(threads_);
  std::atomic<std::size_t> started{0};
  parallel_for(tasks, 1, [&](std::size_t, std::size_t) {
    started.fetch_add(1, std::memory_order_relaxed);
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::milliseconds(20);
    while (started.load(std::memory_order_relaxed) < tasks &&
           std::chrono::steady_clock::now() < give_up) {
      std::this_thread::yield();
    }
  });
}

}  // namespace sc
