#include "sensorclouds/cli/alloc_counter.hpp"

#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>

#if SC_ALLOC_COUNTER_REPLACE
#include <dlfcn.h>
#include <sys/mman.h>
#include <malloc.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <cstdarg>
#include <oneapi/tbb/cache_aligned_allocator.h>
#include <oneapi/tbb/tbb_allocator.h>
#endif

namespace sc::cli {
namespace {

std::atomic<bool> g_counting{false};
std::atomic<std::uint64_t> g_allocations{0};
std::atomic<std::int64_t> g_bytes{0};  // live bytes gained since the start

}  // namespace

namespace detail {
inline bool counting() { return g_counting.load(std::memory_order_relaxed); }
inline void count_allocation() {
  if (counting()) g_allocations.fetch_add(1, std::memory_order_relaxed);
}
inline void count_bytes(std::int64_t bytes) {
  if (counting()) g_bytes.fetch_add(bytes, std::memory_order_relaxed);
}
}  // namespace detail

bool alloc_counter_active() {
#if SC_ALLOC_COUNTER_REPLACE
  return true;
#else
  return false;
#endif
}

void alloc_counter_start() {
  g_allocations.store(0, std::memory_order_relaxed);
  g_bytes.store(0, std::memory_order_relaxed);
  g_counting.store(true, std::memory_order_seq_cst);
}

std::uint64_t alloc_counter_stop() {
  g_counting.store(false, std::memory_order_seq_cst);
  return g_allocations.load(std::memory_order_relaxed);
}

std::uint64_t alloc_counter_count() {
  return g_allocations.load(std::memory_order_relaxed);
}

std::int64_t alloc_counter_bytes() {
  return g_bytes.load(std::memory_order_relaxed);
}

}  // namespace sc::cli

#if SC_ALLOC_COUNTER_REPLACE
// Memory straight from the kernel: oneTBB's scalable allocator (libtbbmalloc) and any other
// allocator of its own maps its memory with mmap (or grows the heap with sbrk), bypassing
// malloc. The calls reach these through the dynamic linker, so they are counted too (glibc's
// malloc maps through its internal entry points: counted once, as the malloc).
extern "C" {
void* __sbrk(std::intptr_t);

void* mmap(void* addr, std::size_t length, int prot, int flags, int fd, off_t offset) {
  sc::cli::detail::count_allocation();
  void* p = reinterpret_cast<void*>(::syscall(SYS_mmap, addr, length, prot, flags, fd, offset));
  if (p != MAP_FAILED) sc::cli::detail::count_bytes(static_cast<std::int64_t>(length));
  return p;
}
int munmap(void* addr, std::size_t length) {
  const auto r = static_cast<int>(::syscall(SYS_munmap, addr, length));
  if (r == 0) sc::cli::detail::count_bytes(-static_cast<std::int64_t>(length));
  return r;
}
void* mmap64(void* addr, std::size_t length, int prot, int flags, int fd, off_t offset) {
  return mmap(addr, length, prot, flags, fd, offset);
}
void* mremap(void* old, std::size_t old_size, std::size_t new_size, int flags, ...) {
  sc::cli::detail::count_allocation();
  void* fixed = nullptr;
  if ((flags & MREMAP_FIXED) != 0) {
    std::va_list args;
    va_start(args, flags);
    fixed = va_arg(args, void*);
    va_end(args);
  }
  void* p = reinterpret_cast<void*>(::syscall(SYS_mremap, old, old_size, new_size, flags, fixed));
  if (p != MAP_FAILED) {
    sc::cli::detail::count_bytes(static_cast<std::int64_t>(new_size) -
                                 static_cast<std::int64_t>(old_size));
  }
  return p;
}
void* sbrk(std::intptr_t increment) {
  if (increment > 0) sc::cli::detail::count_allocation();
  return __sbrk(increment);
}
}

// oneTBB's allocators (tbb::cache_aligned_allocator, tbb::tbb_allocator, and the library's
// own uses through its headers) hand out memory from libtbbmalloc, which caches what it maps:
// an allocation there may reach neither malloc nor mmap. Their entry points are counted here
// and passed on to the library's own.
namespace {
template <class F>
F next_symbol(const char* name) {
  return reinterpret_cast<F>(::dlsym(RTLD_NEXT, name));
}
using AllocateFn = void* (*)(std::size_t);
const AllocateFn g_tbb_cache_aligned_allocate =
    next_symbol<AllocateFn>("_ZN3tbb6detail2r122cache_aligned_allocateEm");
const AllocateFn g_tbb_allocate_memory =
    next_symbol<AllocateFn>("_ZN3tbb6detail2r115allocate_memoryEm");
}  // namespace

namespace tbb::detail::r1 {
void* cache_aligned_allocate(std::size_t size) {
  sc::cli::detail::count_allocation();
  if (g_tbb_cache_aligned_allocate == nullptr) throw std::bad_alloc();
  return g_tbb_cache_aligned_allocate(size);
}
void* allocate_memory(std::size_t size) {
  sc::cli::detail::count_allocation();
  if (g_tbb_allocate_memory == nullptr) throw std::bad_alloc();
  return g_tbb_allocate_memory(size);
}
}  // namespace tbb::detail::r1

namespace {
// Live bytes are counted as the allocator's usable sizes, allocation and release alike.
inline void* counted(void* p) {
  if (p != nullptr && sc::cli::detail::counting())
    sc::cli::detail::count_bytes(static_cast<std::int64_t>(::malloc_usable_size(p)));
  return p;
}
inline void released(void* p) {
  if (p != nullptr && sc::cli::detail::counting())
    sc::cli::detail::count_bytes(-static_cast<std::int64_t>(::malloc_usable_size(p)));
}

}  // namespace

// glibc lets a program replace malloc and friends; the originals stay reachable as __libc_*.
extern "C" {
void* __libc_malloc(std::size_t);
void* __libc_calloc(std::size_t, std::size_t);
void* __libc_realloc(void*, std::size_t);
void* __libc_memalign(std::size_t, std::size_t);
void __libc_free(void*);

void* malloc(std::size_t n) {
  sc::cli::detail::count_allocation();
  return counted(__libc_malloc(n));
}
void* calloc(std::size_t n, std::size_t s) {
  sc::cli::detail::count_allocation();
  return counted(__libc_calloc(n, s));
}
void* realloc(void* p, std::size_t n) {
  sc::cli::detail::count_allocation();
  released(p);
  void* q = __libc_realloc(p, n);
  if (q == nullptr && n != 0) {
    counted(p);  // it failed: the old block stays
    return nullptr;
  }
  return counted(q);
}
void free(void* p) {
  released(p);
  __libc_free(p);
}
int posix_memalign(void** out, std::size_t align, std::size_t n) {
  sc::cli::detail::count_allocation();
  *out = counted(__libc_memalign(align, n));
  return *out == nullptr ? ENOMEM : 0;
}
void* aligned_alloc(std::size_t align, std::size_t n) {
  sc::cli::detail::count_allocation();
  return counted(__libc_memalign(align, n));
}
void* memalign(std::size_t align, std::size_t n) {
  sc::cli::detail::count_allocation();
  return counted(__libc_memalign(align, n));
}
}

void* operator new(std::size_t n) {
  sc::cli::detail::count_allocation();
  if (void* p = counted(__libc_malloc(n == 0 ? 1 : n))) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  return operator new(n);
}
void* operator new(std::size_t n, const std::nothrow_t&) noexcept {
  sc::cli::detail::count_allocation();
  return counted(__libc_malloc(n == 0 ? 1 : n));
}
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept {
  return operator new(n, std::nothrow);
}
void* operator new(std::size_t n, std::align_val_t a) {
  sc::cli::detail::count_allocation();
  if (void* p = counted(__libc_memalign(static_cast<std::size_t>(a), n == 0 ? 1 : n))) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) {
  return operator new(n, a);
}
void* operator new(std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  sc::cli::detail::count_allocation();
  return counted(__libc_memalign(static_cast<std::size_t>(a), n == 0 ? 1 : n));
}
void* operator new[](std::size_t n, std::align_val_t a, const std::nothrow_t&) noexcept {
  return operator new(n, a, std::nothrow);
}
void operator delete(void* p) noexcept {
  free(p);
}
void operator delete[](void* p) noexcept {
  free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  free(p);
}
void operator delete(void* p, std::align_val_t) noexcept {
  free(p);
}
void operator delete[](void* p, std::align_val_t) noexcept {
  free(p);
}
void operator delete(void* p, std::size_t, std::align_val_t) noexcept {
  free(p);
}
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept {
  free(p);
}
void operator delete(void* p, const std::nothrow_t&) noexcept {
  free(p);
}
void operator delete[](void* p, const std::nothrow_t&) noexcept {
  free(p);
}
#endif
