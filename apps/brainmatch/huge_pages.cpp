// Large C++ allocations of the brainmatch executable on transparent huge pages.
//
// Why: on our 2-core machines (a paravirtualised VM, kernel THP in "madvise" mode) the first
// touch of every fresh 4 KiB page is a costly fault, and `segment` on a 1 mm brain touches
// its whole peak (~400 MB, ~100 k faults) once. Colin27, 2 threads, medians of interleaved
// runs: huge pages for the blocks from 8 MiB took `segment` from 2.56 s (blocks from 16 MiB
// only; 91 k faults, 432 MB peak RSS) to 2.21 s (65 k faults, 503 MB); from 4 MiB gave the
// same time (2.28 s against 2.28 s) for 68 MB more. glibc's own glibc.malloc.hugetlb=1
// tunable gave the same gain, but only from the environment. The RSS cost is the partly
// filled last huge page of each block. Allocation addresses never reach an output, so the
// bytes written are unchanged.
//
// Replacing the global operator new is the standard hook for this ([new.delete]); every block
// still comes from malloc or aligned_alloc, so every operator delete (also the aligned and
// array forms of the library) frees it with free().
#include <sys/mman.h>

#include <cstddef>
#include <cstdlib>
#include <new>

namespace {

constexpr std::size_t kHugePage = std::size_t{2} << 20;  // x86-64 and arm64 (4 KiB granule) PMD size
constexpr std::size_t kLarge = 4 * kHugePage;            // blocks from 8 MiB (under 1/4 rounding)

void* allocate(std::size_t size) {
  if (size < kLarge) return std::malloc(size == 0 ? 1 : size);
  const std::size_t rounded = (size + kHugePage - 1) / kHugePage * kHugePage;
  void* p = std::aligned_alloc(kHugePage, rounded);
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

void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t /*size*/) noexcept { std::free(p); }
