// The per-thread cache of large working buffers (internal/scratch.h): what it hands out again,
// what it keeps, and what it lets go.
#include "internal/scratch.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <thread>

namespace mvfilter {
namespace internal {
namespace {

// Two calls' marks free every buffer that earlier tests on this thread left in its cache.
void empty_this_threads_cache() {
  new_scratch_call();
  new_scratch_call();
  ASSERT_EQ(scratch_cached_bytes(), 0u);
}

TEST(Scratch, AFreedBufferServesTheNextRequestOfItsSizeClass) {
  empty_this_threads_cache();
  // 100,000 and 99,000 bytes share the class of 112 KiB (64 KiB octave, 16 KiB steps).
  constexpr std::size_t kBytes = 100000, kSameClass = 99000, kClass = 112 << 10;
  void* first = scratch_allocate(kBytes);
  EXPECT_EQ(reinterpret_cast<std::uintptr_t>(first) % kScratchAlignment, 0u);
  scratch_deallocate(first, kBytes);
  EXPECT_EQ(scratch_cached_bytes(), kClass);
  void* again = scratch_allocate(kSameClass);
  EXPECT_EQ(again, first);
  EXPECT_EQ(scratch_cached_bytes(), 0u);
  // Another class does not take it.
  scratch_deallocate(again, kSameClass);
  void* larger = scratch_allocate(3 * kBytes);
  EXPECT_NE(larger, first);
  EXPECT_EQ(scratch_cached_bytes(), kClass);
  scratch_deallocate(larger, 3 * kBytes);
  empty_this_threads_cache();
}

TEST(Scratch, SmallVectorsBypassTheCacheAndLargeOnesReturnToIt) {
  empty_this_threads_cache();
  { const ScratchVector<double> small(kMinScratchBytes / sizeof(double) - 1, 1.0); }
  EXPECT_EQ(scratch_cached_bytes(), 0u);
  const double* data = nullptr;
  {
    const ScratchVector<double> large(kMinScratchBytes / sizeof(double), 1.0);
    data = large.data();
  }
  EXPECT_EQ(scratch_cached_bytes(), kMinScratchBytes);
  {
    const ScratchVector<double> reused(kMinScratchBytes / sizeof(double), 2.0);
    EXPECT_EQ(reused.data(), data);
    EXPECT_EQ(reused.back(), 2.0);
  }
  empty_this_threads_cache();
}

TEST(Scratch, AThreadKeepsOnlyWhatItsLastTwoCallsGaveBack) {
  empty_this_threads_cache();
  constexpr std::size_t kBytes = 1 << 20;
  scratch_deallocate(scratch_allocate(kBytes), kBytes);  // given back during this call
  new_scratch_call();
  EXPECT_EQ(scratch_cached_bytes(), kBytes);  // kept for the next call
  new_scratch_call();
  EXPECT_EQ(scratch_cached_bytes(), 0u);  // not asked for by that one either: freed
}

TEST(Scratch, TheCacheNeverHoldsMoreThanItsBound) {
  empty_this_threads_cache();
  // Four buffers of 320 MiB (the class of 300 MiB), never touched, so never resident: the fourth
  // that comes back pushes the oldest out.
  constexpr std::size_t kBytes = std::size_t{300} << 20, kClass = std::size_t{320} << 20;
  void* buffers[4];
  for (void*& b : buffers) b = scratch_allocate(kBytes);
  for (void* b : buffers) scratch_deallocate(b, kBytes);
  EXPECT_EQ(scratch_cached_bytes(), 3 * kClass);
  EXPECT_LE(scratch_cached_bytes(), kMaxScratchBytes);
  // A buffer above the bound is never cached.
  void* huge = scratch_allocate(kMaxScratchBytes + 1);
  scratch_deallocate(huge, kMaxScratchBytes + 1);
  EXPECT_EQ(scratch_cached_bytes(), 3 * kClass);
  empty_this_threads_cache();
}

TEST(Scratch, EachThreadHasItsOwnCache) {
  empty_this_threads_cache();
  constexpr std::size_t kBytes = 1 << 20;
  void* mine = scratch_allocate(kBytes);
  scratch_deallocate(mine, kBytes);
  std::size_t other_before = 1, other_after = 0;
  void* theirs = nullptr;
  std::thread other([&] {
    other_before = scratch_cached_bytes();
    theirs = scratch_allocate(kBytes);
    scratch_deallocate(theirs, kBytes);
    other_after = scratch_cached_bytes();
  });
  other.join();
  EXPECT_EQ(other_before, 0u);
  EXPECT_EQ(other_after, kBytes);
  EXPECT_NE(theirs, mine);  // this thread's buffer stayed here
  EXPECT_EQ(scratch_cached_bytes(), kBytes);
  empty_this_threads_cache();
}

}  // namespace
}  // namespace internal
}  // namespace mvfilter
