// Per-thread reuse of the large working buffers of a call.
//
// A select() call on N matches fills a few dozen buffers of N elements and frees them again.
// glibc hands the top of the main thread's heap back to the system when such a buffer is freed,
// and the next call faults every page in again, while a worker thread's arena mostly keeps its
// pages. A page fault costs microseconds, a pass over a page of matches far less, so the calls
// that faulted ran slower on the main thread (benchmarks/README.md, "Memory from call to call").
//
// ScratchVector is a std::vector whose storage of kMinScratchBytes or more comes from a cache
// that belongs to the calling thread. A freed buffer goes back to that cache, in a size class
// (a quarter octave wide), and the next request of its class takes it again without touching the
// system. Smaller buffers go to operator new as usual. The cache is bounded two ways:
//  - new_scratch_call(), at the start of each top-level call, frees the buffers that neither the
//    previous call nor the one before it asked for, so a thread holds at most what its last two
//    calls used;
//  - it never holds more than kMaxScratchBytes; past that a freed buffer goes to operator delete.
// A thread's cache is freed when the thread ends.
#ifndef MVFILTER_INTERNAL_SCRATCH_H_
#define MVFILTER_INTERNAL_SCRATCH_H_

#include <cstddef>
#include <memory>
#include <new>
#include <utility>
#include <vector>

namespace mvfilter {
namespace internal {

constexpr std::size_t kMinScratchBytes = std::size_t{64} << 10;  // 64 KiB
constexpr std::size_t kMaxScratchBytes = std::size_t{1} << 30;   // 1 GiB per thread
constexpr std::size_t kScratchAlignment = 64;  // a cache line; enough for every Eigen type

// Storage of at least `bytes` >= kMinScratchBytes bytes, aligned to kScratchAlignment, from this
// thread's cache or from operator new. Throws std::bad_alloc.
void* scratch_allocate(std::size_t bytes);
// Gives back storage from scratch_allocate(bytes), with the same `bytes`.
void scratch_deallocate(void* p, std::size_t bytes) noexcept;
// Marks the start of a top-level call on this thread (see above).
void new_scratch_call() noexcept;
// What this thread's cache holds now, in bytes (for tests).
std::size_t scratch_cached_bytes() noexcept;

template <typename T>
struct ScratchAllocator {
  static_assert(alignof(T) <= kScratchAlignment, "ScratchAllocator: over-aligned type");
  using value_type = T;
  ScratchAllocator() noexcept = default;
  template <typename U>
  ScratchAllocator(const ScratchAllocator<U>&) noexcept {}  // NOLINT: allocators convert
  T* allocate(std::size_t n) {
    if (n * sizeof(T) < kMinScratchBytes) return std::allocator<T>().allocate(n);
    return static_cast<T*>(scratch_allocate(n * sizeof(T)));
  }
  void deallocate(T* p, std::size_t n) noexcept {
    if (n * sizeof(T) < kMinScratchBytes)
      std::allocator<T>().deallocate(p, n);
    else
      scratch_deallocate(p, n * sizeof(T));
  }
  template <typename U>
  bool operator==(const ScratchAllocator<U>&) const noexcept {
    return true;
  }
  template <typename U>
  bool operator!=(const ScratchAllocator<U>&) const noexcept {
    return false;
  }
};

template <typename T>
using ScratchVector = std::vector<T, ScratchAllocator<T>>;

// Resets *result to a default-constructed Result, except that the listed vector members keep
// their storage (emptied): for a result that a caller keeps from call to call.
//   reset_keeping_storage(&r, &EpipolarResult::inlier_mask, &EpipolarResult::sampson_px);
template <typename Result, typename... Vectors>
void reset_keeping_storage(Result* result, Vectors Result::*... members) {
  Result fresh;
  ((fresh.*members).swap(result->*members), ...);
  ((fresh.*members).clear(), ...);
  *result = std::move(fresh);
}

}  // namespace internal
}  // namespace mvfilter

#endif  // MVFILTER_INTERNAL_SCRATCH_H_
