#include "internal/scratch.h"

#include <algorithm>
#include <cstdint>

namespace mvfilter {
namespace internal {
namespace {

// The size class of a request: `bytes` rounded up to 2^e (1 + m / 4), m in 0..3, so that a
// buffer holds at most 25 % more than was asked for.
std::size_t class_bytes(std::size_t bytes) {
  std::size_t octave = kMinScratchBytes;
  while (octave * 2 < bytes) octave *= 2;  // octave < bytes <= 2 octave
  const std::size_t step = octave / 4;
  return (bytes + step - 1) / step * step;
}

struct Buffer {
  void* data;
  std::size_t bytes;   // its size class
  std::uint64_t call;  // the call that last gave it back
};

void release(const Buffer& b) noexcept {
  ::operator delete(b.data, std::align_val_t(kScratchAlignment));
}

// One thread's cache of free buffers. It holds a few dozen at most (one per working buffer of
// a call), so a linear search is the simplest fast choice.
class Cache {
 public:
  ~Cache() {
    for (const Buffer& b : free_) release(b);
    alive_ = false;
  }

  void* take(std::size_t bytes) {
    // The most recently freed buffer of the class: its pages are the likeliest to be warm.
    for (std::size_t k = free_.size(); k-- > 0;) {
      if (free_[k].bytes != bytes) continue;
      void* data = free_[k].data;
      held_ -= bytes;
      free_.erase(free_.begin() + static_cast<std::ptrdiff_t>(k));
      return data;
    }
    return ::operator new(bytes, std::align_val_t(kScratchAlignment));
  }

  void give(void* data, std::size_t bytes) noexcept {
    if (bytes > kMaxScratchBytes) {
      release({data, bytes, 0});
      return;
    }
    // Oldest first out, until the buffer fits under the bound.
    while (held_ + bytes > kMaxScratchBytes) {
      release(free_.front());
      held_ -= free_.front().bytes;
      free_.erase(free_.begin());
    }
    try {
      free_.push_back({data, bytes, call_});
    } catch (...) {  // no room for the bookkeeping: give the buffer back to the system
      release({data, bytes, 0});
      return;
    }
    held_ += bytes;
  }

  void new_call() noexcept {
    ++call_;
    const auto stale = [this](const Buffer& b) { return b.call + 2 <= call_; };
    for (const Buffer& b : free_) {
      if (!stale(b)) continue;
      release(b);
      held_ -= b.bytes;
    }
    free_.erase(std::remove_if(free_.begin(), free_.end(), stale), free_.end());
  }

  std::size_t held() const noexcept { return held_; }
  static bool alive() noexcept { return alive_; }

 private:
  std::vector<Buffer> free_;
  std::size_t held_ = 0;
  std::uint64_t call_ = 0;
  // False once this thread's cache is destroyed: a buffer freed after that, by another
  // thread_local's destructor, goes straight back to the system.
  static thread_local bool alive_;
};

thread_local bool Cache::alive_ = true;
thread_local Cache cache;

}  // namespace

void* scratch_allocate(std::size_t bytes) {
  const std::size_t c = class_bytes(bytes);
  if (c > kMaxScratchBytes || !Cache::alive())
    return ::operator new(c, std::align_val_t(kScratchAlignment));
  return cache.take(c);
}

void scratch_deallocate(void* p, std::size_t bytes) noexcept {
  const std::size_t c = class_bytes(bytes);
  if (!Cache::alive()) {
    release({p, c, 0});
    return;
  }
  cache.give(p, c);
}

void new_scratch_call() noexcept {
  if (Cache::alive()) cache.new_call();
}

std::size_t scratch_cached_bytes() noexcept { return Cache::alive() ? cache.held() : 0; }

}  // namespace internal
}  // namespace mvfilter
