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
  explicit Executor(int threads = 1) : threads_(threads < 1 ? 1 : threads) {
    if (threads_ > 1) arena_ = std::make_unique<tbb::task_arena>(threads_);
  }
  int threads() const { return threads_; }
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
  int threads_;
  std::unique_ptr<tbb::task_arena> arena_;
};

}  // namespace sc
