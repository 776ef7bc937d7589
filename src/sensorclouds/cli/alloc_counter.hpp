// Counts heap allocations while enabled, for checking that a timed real-time cycle allocates
// nothing. Linking alloc_counter.cpp into an executable replaces, for the whole process, the
// C++ allocation operators, the C allocator (malloc, calloc, realloc, posix_memalign,
// aligned_alloc, memalign), the kernel's memory calls that other allocators use (mmap, mremap,
// sbrk; oneTBB's scalable allocator maps its memory so) and oneTBB's allocation entry points
// (tbb::cache_aligned_allocator, tbb::tbb_allocator: they draw on libtbbmalloc's caches, which
// need neither malloc nor mmap) with counting versions; counting is off until enabled, and costs
// one relaxed load per allocation while off. Every thread's allocations count.
#pragma once

#include <cstdint>

namespace sc::cli {

/// False where the replacement is compiled out (sanitizer builds bring their own allocator):
/// then nothing is ever counted.
bool alloc_counter_active();

/// Starts counting from zero.
void alloc_counter_start();
/// Stops counting; returns the allocations counted since the last start.
std::uint64_t alloc_counter_stop();
/// The allocations counted since the last start (counting or not).
std::uint64_t alloc_counter_count();
/// Bytes allocated less bytes released while counting, since the last start: the allocator's
/// usable sizes of the C and C++ heaps, and the lengths of mappings (mmap, mremap, munmap).
/// oneTBB's allocations are counted (alloc_counter_count) but not sized.
std::int64_t alloc_counter_bytes();

/// Counts the allocations of one scope: `AllocCount c; cycle(); c.stop() == 0`.
class AllocCount {
 public:
  AllocCount() { alloc_counter_start(); }
  ~AllocCount() {
    if (running_) alloc_counter_stop();
  }
  AllocCount(const AllocCount&) = delete;
  AllocCount& operator=(const AllocCount&) = delete;
  std::uint64_t stop() {
    running_ = false;
    return alloc_counter_stop();
  }

 private:
  bool running_ = true;
};

}  // namespace sc::cli
