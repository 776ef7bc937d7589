// The thread pool a pipeline runs on: passed in, so tests choose the thread count.
//
// A fork-join pool of its own, because a cycle must not allocate: oneTBB's parallel_for takes
// each of its tasks from a per-thread pool that grows, through libtbbmalloc, whenever a thread
// runs short (tasks freed on another thread return to their owner later), which the allocation
// counter caught under load. Here the workers are started once; a parallel_for publishes one
// job (a function pointer, its context, the range), split into one contiguous part per thread;
// every thread claims chunks of `grain` indices from its own part (one compare-and-swap each,
// on a cache line of its own), then from the others', and the caller takes part and waits for
// the last chunk. Nothing is allocated after construction. Between jobs a worker spins for up
// to 1 ms (a cycle's parallel loops follow each other closely), then sleeps on a futex.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

namespace sc {

class Executor {
 public:
  /// threads == 1 runs everything on the calling thread; otherwise threads - 1 workers start
  /// here, with the affinity the constructing thread has now (a caller that later pins itself
  /// to one core keeps its workers where they were).
  explicit Executor(int threads = 1);
  ~Executor();
  Executor(const Executor&) = delete;
  Executor& operator=(const Executor&) = delete;

  int threads() const { return threads_; }

  /// Keeps the workers off one CPU, for a caller that runs there beside threads it shares that
  /// CPU with (a negative cpu: back on every CPU the executor started with). Linux only, and
  /// best effort: nothing happens where no other CPU is allowed, or the system refuses.
  void keep_workers_off(int cpu);
  /// The calling thread's number in [0, threads()) inside parallel_for: 0 for the caller,
  /// 1 .. threads() - 1 for the workers.
  int thread_index() const { return threads_ == 1 || tls_owner != this ? 0 : tls_index; }

  /// Runs f(begin, end) over [0, n) in ranges of `grain` indices (the last one shorter), or as
  /// one range on one thread or when n <= grain. Each index is visited once; callers keep
  /// results independent of how the range is split and which thread runs which part.
  /// A call from inside one of this executor's ranges runs on the calling thread alone.
  template <class F>
  void parallel_for(std::size_t n, std::size_t grain, const F& f) {
    if (grain == 0) grain = 1;
    if (threads_ == 1 || n <= grain || tls_busy == this) {
      if (n > 0) f(std::size_t{0}, n);
      return;
    }
    run(n, grain, &call<F>, &f);
  }

 private:
  using Fn = void (*)(const void*, std::size_t, std::size_t);
  template <class F>
  static void call(const void* f, std::size_t begin, std::size_t end) {
    (*static_cast<const F*>(f))(begin, end);
  }
  void run(std::size_t n, std::size_t grain, Fn fn, const void* ctx);
  class Pool;

  static thread_local const Executor* tls_owner;  // the executor whose worker this thread is
  static thread_local int tls_index;
  static thread_local const Executor* tls_busy;  // inside a range of this executor

  int threads_;
  std::unique_ptr<Pool> pool_;
};

}  // namespace sc
