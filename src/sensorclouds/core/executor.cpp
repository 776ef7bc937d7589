#include "sensorclouds/core/executor.hpp"

#include <chrono>

#if defined(__linux__)
#include <pthread.h>
#include <sched.h>
#endif
#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#endif

namespace sc {
namespace {

inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
  _mm_pause();
#elif defined(__aarch64__)
  asm volatile("yield");
#endif
}

// How long a worker looks for the next job before it sleeps.
constexpr auto kSpin = std::chrono::microseconds(1000);

}  // namespace

thread_local const Executor* Executor::tls_owner = nullptr;
thread_local int Executor::tls_index = 0;
thread_local const Executor* Executor::tls_busy = nullptr;

// The job in flight lives in one of two slots (by its generation's parity). Its chunks are
// split into one contiguous part per thread; each part's word holds the generation and the
// part's next chunk, on a cache line of its own, so that a thread claims its own chunks
// without contention and takes another's only when its own are done. A thread that claims
// chunk k of generation G with a compare-and-swap knows G is still current, so the slot still
// holds G's job: the slot is only rewritten for G + 2, after G and G + 1 have finished, and G
// cannot finish before the claimed chunk is done. Each thread counts the chunks it ran on a
// line of its own; the caller waits until the counts have grown by the job's chunks.
class Executor::Pool {
 public:
  Pool(const Executor& owner, int threads)
      : owner_(owner),
        threads_(static_cast<std::size_t>(threads)),
        parts_(new Line[threads_]),
        done_(new Line[threads_]) {
#if defined(__linux__)
    started_ = ::sched_getaffinity(0, sizeof(allowed_), &allowed_) == 0;
#endif
    workers_.reserve(threads_ - 1);
    for (std::size_t i = 1; i < threads_; ++i) workers_.emplace_back([this, i] { work(i); });
  }
  ~Pool() {
    stop_.store(true, std::memory_order_release);
    epoch_.fetch_add(1, std::memory_order_release);
    epoch_.notify_all();
    for (std::thread& t : workers_) t.join();
  }

  void run(std::size_t n, std::size_t grain, Fn fn, const void* ctx) {
    const std::lock_guard lock(caller_);  // one job at a time, whoever calls
    if ((n + grain - 1) / grain > 0xffffffffu) grain = n / 0xffffffffu + 1;  // 32-bit chunk numbers
    const std::uint64_t chunks = (n + grain - 1) / grain;
    const std::uint64_t gen = gen_.load(std::memory_order_relaxed) + 1;
    Slot& s = slots_[gen & 1];
    s.fn.store(fn, std::memory_order_relaxed);
    s.ctx.store(ctx, std::memory_order_relaxed);
    s.n.store(n, std::memory_order_relaxed);
    s.grain.store(grain, std::memory_order_relaxed);
    s.chunks.store(chunks, std::memory_order_relaxed);
    std::uint64_t base = 0;  // every chunk of the jobs before has been counted
    for (std::size_t t = 0; t < threads_; ++t) {
      base += done_[t].value.load(std::memory_order_relaxed);
      parts_[t].value.store(gen << 32 | part_begin(chunks, t), std::memory_order_relaxed);
    }
    gen_.store(gen, std::memory_order_release);
    epoch_.fetch_add(1, std::memory_order_release);
    epoch_.notify_all();
    const Executor* was_busy = tls_busy;
    tls_busy = &owner_;
    run_chunks(gen, 0);
    tls_busy = was_busy;
    // The last chunks still running elsewhere: spin, and give the CPU up now and then in case
    // their thread waits for it.
    for (unsigned spins = 0;; ++spins) {
      std::uint64_t ran = 0;
      for (std::size_t t = 0; t < threads_; ++t)
        ran += done_[t].value.load(std::memory_order_acquire);
      if (ran >= base + chunks) break;
      cpu_relax();
      if ((spins & 1023) == 1023) std::this_thread::yield();
    }
  }

  void keep_off(int cpu) {
#if defined(__linux__)
    if (!started_) return;
    cpu_set_t placed = allowed_;
    if (cpu >= 0 && cpu < CPU_SETSIZE) CPU_CLR(cpu, &placed);
    if (CPU_COUNT(&placed) == 0) return;  // no other CPU to run on
    for (std::thread& t : workers_)
      (void)::pthread_setaffinity_np(t.native_handle(), sizeof(placed), &placed);
#else
    (void)cpu;
#endif
  }

 private:
  struct Slot {
    std::atomic<Fn> fn{nullptr};
    std::atomic<const void*> ctx{nullptr};
    std::atomic<std::size_t> n{0}, grain{1};
    std::atomic<std::uint64_t> chunks{0};
  };
  struct alignas(64) Line {
    std::atomic<std::uint64_t> value{0};
  };

  std::uint64_t part_begin(std::uint64_t chunks, std::size_t part) const {
    return chunks * part / threads_;
  }

  // Runs chunks of generation `gen` until none is left: its own part first, then the others'.
  void run_chunks(std::uint64_t gen, std::size_t self) {
    for (std::size_t i = 0; i < threads_; ++i) {
      const std::size_t part = (self + i) % threads_;
      while (claim_and_run(gen, part, self)) {
      }
    }
  }

  // Claims the next chunk of `part` in generation `gen` and runs it; false when there is none
  // (the generation is over, or the part is used up).
  bool claim_and_run(std::uint64_t gen, std::size_t part, std::size_t self) {
    std::atomic<std::uint64_t>& word = parts_[part].value;
    std::uint64_t c = word.load(std::memory_order_acquire);
    for (;;) {
      if (c >> 32 != gen) return false;
      const Slot& s = slots_[gen & 1];
      const std::uint64_t k = c & 0xffffffffu;
      if (k >= part_begin(s.chunks.load(std::memory_order_relaxed), part + 1)) return false;
      if (word.compare_exchange_weak(c, c + 1, std::memory_order_acq_rel,
                                     std::memory_order_acquire)) {
        const std::size_t n = s.n.load(std::memory_order_relaxed);
        const std::size_t grain = s.grain.load(std::memory_order_relaxed);
        const std::size_t begin = static_cast<std::size_t>(k) * grain;
        const std::size_t end = begin + grain < n ? begin + grain : n;
        s.fn.load(std::memory_order_relaxed)(s.ctx.load(std::memory_order_relaxed), begin, end);
        std::atomic<std::uint64_t>& ran = done_[self].value;  // written by this thread only
        ran.store(ran.load(std::memory_order_relaxed) + 1, std::memory_order_release);
        return true;
      }
    }
  }

  void work(std::size_t index) {
    tls_owner = &owner_;
    tls_index = static_cast<int>(index);
    tls_busy = &owner_;
    std::uint64_t finished = 0;  // the last generation this worker ran out of chunks in
    for (;;) {
      const std::uint32_t epoch = epoch_.load(std::memory_order_acquire);
      if (stop_.load(std::memory_order_acquire)) return;
      const std::uint64_t gen = gen_.load(std::memory_order_acquire);
      if (gen != finished) {
        run_chunks(gen, index);
        finished = gen;
        continue;
      }
      // Nothing new: look again for a while, then sleep until the next job is published.
      const auto until = std::chrono::steady_clock::now() + kSpin;
      bool changed = false;
      while (!changed && std::chrono::steady_clock::now() < until) {
        for (int i = 0; i < 64 && !changed; ++i) {
          cpu_relax();
          changed = epoch_.load(std::memory_order_acquire) != epoch;
        }
      }
      if (!changed) epoch_.wait(epoch, std::memory_order_acquire);
    }
  }

  const Executor& owner_;
  const std::size_t threads_;
  std::mutex caller_;
  std::unique_ptr<Line[]> parts_;  // per thread's part: generation << 32 | next chunk
  std::unique_ptr<Line[]> done_;   // per thread: chunks run, ever
  alignas(64) std::atomic<std::uint64_t> gen_{0};
  std::atomic<std::uint32_t> epoch_{0};  // bumped per job, for sleeping workers
  std::atomic<bool> stop_{false};
  Slot slots_[2];
  std::vector<std::thread> workers_;
#if defined(__linux__)
  bool started_ = false;
  cpu_set_t allowed_{};
#endif
};

Executor::Executor(int threads) : threads_(threads < 1 ? 1 : threads) {
  if (threads_ > 1) pool_ = std::make_unique<Pool>(*this, threads_);
}

Executor::~Executor() = default;

void Executor::keep_workers_off(int cpu) {
  if (pool_) pool_->keep_off(cpu);
}

void Executor::run(std::size_t n, std::size_t grain, Fn fn, const void* ctx) {
  pool_->run(n, grain, fn, ctx);
}

}  // namespace sc
