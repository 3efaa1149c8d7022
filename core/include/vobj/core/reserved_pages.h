#pragma once
// Zero-filled storage that is reserved, not committed: a page costs memory only once it is
// written, and release() gives whole pages back to the system (they read as zeros again). For
// derived data filled brick by brick on demand (render/accel/brick_slots.h), so a table laid out for a
// whole volume takes memory only for the bricks a scene uses. On Linux: an anonymous private
// mapping (MAP_NORESERVE), optionally advised for transparent huge pages; elsewhere calloc, whose
// release() is a no-op.
#include <cstddef>

namespace vobj {

class ReservedPages {
 public:
  ReservedPages() = default;
  // Throws std::bad_alloc when the address space cannot be reserved.
  ReservedPages(std::size_t bytes, bool hugePages);
  ~ReservedPages();
  ReservedPages(ReservedPages&& o) noexcept;
  ReservedPages& operator=(ReservedPages&& o) noexcept;
  ReservedPages(const ReservedPages&) = delete;
  ReservedPages& operator=(const ReservedPages&) = delete;

  std::byte* data() const { return data_; }
  std::size_t size() const { return size_; }
  // Gives the pages wholly inside [offset, offset + bytes) back; they read as zeros afterwards.
  // No other thread may read or write the range meanwhile.
  void release(std::size_t offset, std::size_t bytes);

 private:
  std::byte* data_ = nullptr;
  std::size_t size_ = 0;
  std::size_t mapped_ = 0;  // bytes mapped (0: calloc'ed)
};

}  // namespace vobj
