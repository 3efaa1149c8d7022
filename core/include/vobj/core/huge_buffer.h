#pragma once
// Large uninitialised storage on 2 MiB-aligned memory that asks the kernel for transparent huge
// pages (madvise(MADV_HUGEPAGE) on Linux; a no-op elsewhere or when the system says no). For the
// renderer's big per-source tables (gradient records, bricked voxels): hundreds of MB touched in
// random order, where 4 KiB pages cost a page fault per 4 KiB on first touch and a TLB miss on
// most accesses.
#include <cstddef>
#include <memory>

namespace vobj {

namespace detail {
void* allocateHuge(std::size_t bytes);  // throws std::bad_alloc
void freeHuge(void* p) noexcept;
}  // namespace detail

template <class T>
class HugeBuffer {
 public:
  HugeBuffer() = default;
  explicit HugeBuffer(std::size_t count)
      : data_(static_cast<T*>(detail::allocateHuge(count * sizeof(T)))), size_(count) {}
  HugeBuffer(HugeBuffer&& o) noexcept : data_(std::move(o.data_)), size_(o.size_) { o.size_ = 0; }
  HugeBuffer& operator=(HugeBuffer&& o) noexcept {
    data_ = std::move(o.data_);
    size_ = o.size_;
    o.size_ = 0;
    return *this;
  }
  T* data() { return data_.get(); }
  const T* data() const { return data_.get(); }
  std::size_t size() const { return size_; }
  bool empty() const { return size_ == 0; }
  T& operator[](std::size_t i) { return data_.get()[i]; }
  const T& operator[](std::size_t i) const { return data_.get()[i]; }
  void reset() {
    data_.reset();
    size_ = 0;
  }

 private:
  struct Free {
    void operator()(T* p) const noexcept { detail::freeHuge(p); }
  };
  std::unique_ptr<T, Free> data_;
  std::size_t size_ = 0;
};

}  // namespace vobj
