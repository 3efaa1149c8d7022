#include "vobj/core/reserved_pages.h"

#include <algorithm>
#include <cstdlib>
#include <new>
#include <utility>

#if defined(__linux__)
#include <sys/mman.h>
#include <unistd.h>
#endif

namespace vobj {

ReservedPages::ReservedPages(std::size_t bytes, bool hugePages) {
  if (bytes == 0) bytes = 1;
#if defined(__linux__)
  void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
  if (p == MAP_FAILED) throw std::bad_alloc();
#if defined(MADV_HUGEPAGE)
  if (hugePages) (void)madvise(p, bytes, MADV_HUGEPAGE);  // advice only
#else
  (void)hugePages;
#endif
  data_ = static_cast<std::byte*>(p);
  mapped_ = bytes;
#else
  (void)hugePages;
  data_ = static_cast<std::byte*>(std::calloc(bytes, 1));
  if (!data_) throw std::bad_alloc();
#endif
  size_ = bytes;
}

ReservedPages::~ReservedPages() {
  if (!data_) return;
#if defined(__linux__)
  if (mapped_) {
    munmap(data_, mapped_);
    return;
  }
#endif
  std::free(data_);
}

ReservedPages::ReservedPages(ReservedPages&& o) noexcept
    : data_(std::exchange(o.data_, nullptr)), size_(std::exchange(o.size_, 0)), mapped_(std::exchange(o.mapped_, 0)) {}

ReservedPages& ReservedPages::operator=(ReservedPages&& o) noexcept {
  if (this != &o) {
    ReservedPages gone(std::move(*this));
    data_ = std::exchange(o.data_, nullptr);
    size_ = std::exchange(o.size_, 0);
    mapped_ = std::exchange(o.mapped_, 0);
  }
  return *this;
}

void ReservedPages::release(std::size_t offset, std::size_t bytes) {
#if defined(__linux__)
  if (!mapped_ || offset >= size_) return;
  const std::size_t page = std::size_t(sysconf(_SC_PAGESIZE));
  std::size_t lo = (offset + page - 1) / page * page, hi = std::min(offset + bytes, size_) / page * page;
  if (hi > lo) (void)madvise(data_ + lo, hi - lo, MADV_DONTNEED);
#else
  (void)offset;
  (void)bytes;
#endif
}

}  // namespace vobj
