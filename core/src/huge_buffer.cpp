#include "vobj/core/huge_buffer.h"

#include <cstdlib>
#include <new>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace vobj::detail {

void* allocateHuge(std::size_t bytes) {
  constexpr std::size_t huge = std::size_t(2) << 20;
  if (bytes == 0) bytes = 1;
  const std::size_t rounded = (bytes + huge - 1) / huge * huge;  // aligned_alloc: a multiple of the alignment
  void* p = std::aligned_alloc(huge, rounded);
  if (!p) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  (void)madvise(p, rounded, MADV_HUGEPAGE);  // advice only: without it the pages are 4 KiB
#endif
  return p;
}

void freeHuge(void* p) noexcept { std::free(p); }

}  // namespace vobj::detail
