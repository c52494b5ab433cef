// Large C++ allocations of the brainmatch executable on transparent huge pages, and reused.
//
// Why huge pages: on our 2-core machines (a paravirtualised VM, kernel THP in "madvise" mode)
// the first touch of every fresh 4 KiB page is a costly fault, and `segment` on a 1 mm brain
// touches its whole peak (~400 MB, ~100 k faults) once. Colin27, 2 threads, medians of
// interleaved runs: huge pages for the blocks from 8 MiB took `segment` from 2.56 s (blocks
// from 16 MiB only; 91 k faults, 432 MB peak RSS) to 2.21 s (65 k faults, 503 MB); from 4 MiB
// gave the same time (2.28 s against 2.28 s) for 68 MB more. glibc's own glibc.malloc.hugetlb=1
// tunable gave the same gain, but only from the environment. The RSS cost is the partly
// filled last huge page of each block.
//
// Why a cache of freed large blocks: glibc returns every block above its mmap threshold (at
// most 32 MiB) to the kernel when it is freed, and the kernel zeroes every page of the next
// one again. The transfer frees and allocates volumes of 20-80 MB all along (the brain mask's
// steps, the NIfTI reads and writes): the kernel's page clearing was 7 % of a transfer's CPU
// samples (perf, OASIS-02). Freed blocks from 8 MiB are kept, up to kCacheBytes in all, and a
// later request of about their size takes one back; the oldest go back to the kernel first.
//
// Allocation addresses never reach an output, so the bytes written are unchanged. Replacing
// the global operator new is the standard hook for this ([new.delete]); every block still
// comes from malloc or aligned_alloc and goes back with free(): the library's aligned and
// array forms of operator delete free theirs directly or call this one.
#include <malloc.h>
#include <sys/mman.h>

#include <cstddef>
#include <cstdlib>
#include <mutex>
#include <new>

namespace {

constexpr std::size_t kHugePage = std::size_t{2} << 20;  // x86-64 and arm64 (4 KiB granule) PMD size
constexpr std::size_t kLarge = 4 * kHugePage;            // blocks from 8 MiB (under 1/4 rounding)
constexpr std::size_t kCacheBytes = std::size_t{256} << 20;
constexpr int kCacheSlots = 32;

// The freed large blocks kept for reuse, oldest first: at most kCacheSlots, scanned under one
// lock (large blocks are rare next to the small ones, which never take it).
struct Cache {
  std::mutex lock;
  void* block[kCacheSlots] = {};
  std::size_t bytes[kCacheSlots] = {};  // malloc_usable_size of each
  int count = 0;
  std::size_t total = 0;

  void remove(int i) {
    total -= bytes[i];
    for (int j = i + 1; j < count; ++j) {
      block[j - 1] = block[j];
      bytes[j - 1] = bytes[j];
    }
    --count;
  }
};
Cache cache;  // constant-initialised (std::mutex has a constexpr constructor)

// A kept block of at least `size` bytes and at most a quarter more (the smallest such), or null.
void* take_cached(std::size_t size) {
  const std::lock_guard<std::mutex> guard(cache.lock);
  int best = -1;
  for (int i = 0; i < cache.count; ++i) {
    if (cache.bytes[i] >= size && cache.bytes[i] <= size + size / 4 &&
        (best < 0 || cache.bytes[i] < cache.bytes[best])) {
      best = i;
    }
  }
  if (best < 0) return nullptr;
  void* p = cache.block[best];
  cache.remove(best);
  return p;
}

void release(void* p) {
  if (p == nullptr) return;
  const std::size_t bytes = malloc_usable_size(p);
  if (bytes < kLarge || bytes > kCacheBytes) {
    std::free(p);
    return;
  }
  void* evicted[kCacheSlots];
  int n_evicted = 0;
  {
    const std::lock_guard<std::mutex> guard(cache.lock);
    while (cache.count > 0 && (cache.count == kCacheSlots || cache.total + bytes > kCacheBytes)) {
      evicted[n_evicted++] = cache.block[0];
      cache.remove(0);
    }
    cache.block[cache.count] = p;
    cache.bytes[cache.count] = bytes;
    ++cache.count;
    cache.total += bytes;
  }
  for (int i = 0; i < n_evicted; ++i) std::free(evicted[i]);  // outside the lock
}

// Gives every kept block back (when the memory runs out).
void flush_cache() {
  for (;;) {
    void* p = nullptr;
    {
      const std::lock_guard<std::mutex> guard(cache.lock);
      if (cache.count == 0) return;
      p = cache.block[0];
      cache.remove(0);
    }
    std::free(p);
  }
}

void* allocate(std::size_t size) {
  if (size < kLarge) return std::malloc(size == 0 ? 1 : size);
  const std::size_t rounded = (size + kHugePage - 1) / kHugePage * kHugePage;
  if (void* p = take_cached(rounded)) return p;
  void* p = std::aligned_alloc(kHugePage, rounded);
  if (p == nullptr) {
    flush_cache();
    p = std::aligned_alloc(kHugePage, rounded);
  }
  if (p != nullptr) (void)madvise(p, rounded, MADV_HUGEPAGE);  // advice only: no THP, no harm
  return p;
}

}  // namespace

void* operator new(std::size_t size) {
  for (;;) {
    if (void* p = allocate(size)) return p;
    const std::new_handler handler = std::get_new_handler();
    if (handler == nullptr) throw std::bad_alloc();
    handler();
  }
}

void operator delete(void* p) noexcept { release(p); }
void operator delete(void* p, std::size_t /*size*/) noexcept { release(p); }
