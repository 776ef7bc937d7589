// The thread pool a pipeline runs on: passed in, so tests choose the thread count.
#pragma once

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cstddef>
#include <memory>

namespace sc {

class Executor {
 public:
  /// threads == 1 runs everything on the calling thread; otherwise a oneTBB arena of that size.
  ///
  /// The arena starts here, not at the first parallel call: the scheduler sizes itself, and
  /// starts its workers, with the affinity the constructing thread has now (a caller that later
  /// pins itself to one core would otherwise get workers pinned there too, or none at all).
  explicit Executor(int threads = 1);
  ~Executor();
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;

  int threads() const { return threads_; }

  /// Keeps the arena's worker threads off one CPU, for a caller that runs there beside threads
  /// it shares that CPU with (a negative cpu: on any of the CPUs the executor started with).
  /// Each worker is placed before this returns if it joins within 20 ms, else at its next
  /// parallel call. Linux only, and best effort: nothing happens where no other CPU is
  /// allowed, or the system refuses.
  void keep_workers_off(int cpu);
  /// The calling thread's number in [0, threads()) inside parallel_for.
  int thread_index() const {
    if (threads_ == 1) return 0;
    const int i = tbb::this_task_arena::current_thread_index();
    return i < 0 ? 0 : i;
  }

  /// Runs f(begin, end) over [0, n) in ranges of at least `grain`. Each index is visited once;
  /// callers keep results independent of how ranges are split.
  template <class F>
  void parallel_for(std::size_t n, std::size_t grain, const F& f) {
    if (threads_ == 1 || n <= grain) {
      if (n > 0) f(std::size_t{0}, n);
      return;
    }
    arena_->execute([&] {
      tbb::parallel_for(
          tbb::blocked_range<std::size_t>(0, n, grain),
          [&](const tbb::blocked_range<std::size_t>& r) { f(r.begin(), r.end()); },
          tbb::simple_partitioner{});
    });
  }

 private:
  class WorkerPlacement;

  int threads_;
  std::unique_ptr<tbb::task_arena> arena_;
  std::unique_ptr<WorkerPlacement> placement_;
};

}  // namespace sc
