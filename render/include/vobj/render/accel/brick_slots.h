#pragma once
// Derived per-brick data filled on demand (Grimm et al. 2004 render what a scene shows; DESIGN.md:
// "nothing is prepared that the image does not depend on"). A BrickSlots holds `count` bricks of
// `brickBytes` each, laid out one after the other in one reservation of zero pages
// (vobj/core/reserved_pages.h), so the address arithmetic of the kernels is that of a table built
// for the whole volume, while memory is committed only for bricks that were filled.
//
// Every brick has a state (empty, being filled, ready, unusable) and the stamp of the last frame
// that used it. ensure() fills a brick exactly once, also when several threads ask for it at the
// same time (the others wait for the one that fills). evict() returns a brick's pages.
//
// All BrickSlots of the process share one account (brickMemory()): the bytes of filled bricks now
// and at most. Renderers keep it within a memory budget: optional data (gradient records) is filled
// only while it fits, and between frames least-recently-used bricks are evicted (evictLeastRecent).
// Eviction needs that no frame reads any brick meanwhile: renderers hold a FrameLease while they
// prepare and march a frame, and evict only when theirs is the only one.
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

#include "vobj/core/reserved_pages.h"

namespace vobj::render {

struct BrickMemoryStats {
  std::size_t residentBytes = 0;  // bricks filled now, over all BrickSlots of the process
  std::size_t peakBytes = 0;      // the most residentBytes ever was
  std::uint64_t filled = 0;       // bricks filled so far (refills after eviction counted again)
  std::uint64_t evicted = 0;      // bricks evicted so far
};
BrickMemoryStats brickMemory();

// The default memory budget for derived brick data: the one set by setDefaultMemoryBudget(), else
// environment VOBJ_MEMORY_BUDGET_MB, else half of the machine's physical memory.
std::size_t defaultMemoryBudget();
void setDefaultMemoryBudget(std::size_t bytes);  // 0 restores the environment / machine default
// Peak resident memory of this process (Linux: VmHWM of /proc/self/status), bytes; 0 where unknown.
std::size_t peakResidentBytes();

class BrickSlots {
 public:
  enum State : std::uint8_t { Empty = 0, Filling = 1, Ready = 2, Unusable = 3 };
  // `paddingBytes` of zeros follow the last brick (kernels load a few bytes past any element).
  // `hugePages`: advise transparent huge pages (fewer TLB misses; commits in 2 MiB steps).
  BrickSlots(std::int64_t count, std::size_t brickBytes, std::size_t paddingBytes, bool hugePages);
  ~BrickSlots();
  BrickSlots(const BrickSlots&) = delete;
  BrickSlots& operator=(const BrickSlots&) = delete;

  std::byte* data() const { return pages_.data(); }
  std::byte* brick(std::int64_t b) const { return pages_.data() + std::size_t(b) * brickBytes_; }
  std::int64_t count() const { return count_; }
  std::size_t brickBytes() const { return brickBytes_; }
  State state(std::int64_t b) const { return State(state_[std::size_t(b)].load(std::memory_order_acquire)); }
  bool ready(std::int64_t b) const { return state(b) == Ready; }

  // Makes brick b hold its data: fill(std::byte* brick) writes it and returns false when the data
  // cannot be used (the brick becomes Unusable). Returns whether brick b is usable. With `budget`,
  // a brick that is not filled yet is filled only when the process's filled bytes stay within it
  // (else false, nothing filled). `filledNow` (optional) is set when this call filled the brick.
  // `frame` stamps the brick as used by that frame (least-recently-used order).
  template <class Fill>
  bool ensure(std::int64_t b, std::uint32_t frame, const Fill& fill, std::size_t budget = SIZE_MAX,
              bool* filledNow = nullptr) const {
    std::atomic<std::uint8_t>& s = state_[std::size_t(b)];
    stamp_[std::size_t(b)].store(frame, std::memory_order_relaxed);
    std::uint8_t st = s.load(std::memory_order_acquire);
    while (true) {
      if (st == Ready || st == Unusable) return st == Ready;
      if (st == Empty) {
        if (!reserve(budget)) return false;
        if (s.compare_exchange_strong(st, Filling, std::memory_order_acq_rel)) break;
        unreserve();
        continue;  // st now holds the state another thread set
      }
      waitWhileFilling(b);
      st = s.load(std::memory_order_acquire);
    }
    const bool ok = fill(brick(b));
    s.store(ok ? Ready : Unusable, std::memory_order_release);
    filled();
    if (filledNow) *filledNow = true;
    return ok;
  }

  // Bricks holding data now, and filled since construction (refills counted again).
  std::int64_t residentCount() const { return resident_.load(std::memory_order_relaxed); }
  std::uint64_t fillCount() const { return fills_.load(std::memory_order_relaxed); }
  std::uint32_t stamp(std::int64_t b) const { return stamp_[std::size_t(b)].load(std::memory_order_relaxed); }
  // Whether a frame before `frame` used brick b (ensure() or an earlier call of this); marks it
  // used by `frame`. For data worth filling only for bricks that are used again.
  bool usedBefore(std::int64_t b, std::uint32_t frame) const {
    std::uint32_t s = stamp_[std::size_t(b)].load(std::memory_order_relaxed);
    if (s == frame) return false;
    if (s == 0 && stamp_[std::size_t(b)].compare_exchange_strong(s, frame, std::memory_order_relaxed)) return false;
    return s != frame;
  }
  // Drops brick b's data (nothing when it holds none). Only while no frame reads this storage
  // (FrameLease::exclusive()).
  void evict(std::int64_t b);
  // Never evicted by evictLeastRecent (storage filled once by its owner, which cannot refill it).
  void pin() const { pinned_.store(true, std::memory_order_relaxed); }
  bool pinned() const { return pinned_.load(std::memory_order_relaxed); }

 private:
  bool reserve(std::size_t budget) const;
  void unreserve() const;
  void filled() const;
  void waitWhileFilling(std::int64_t b) const;

  std::int64_t count_;
  std::size_t brickBytes_;
  ReservedPages pages_;
  std::unique_ptr<std::atomic<std::uint8_t>[]> state_;
  std::unique_ptr<std::atomic<std::uint32_t>[]> stamp_;
  mutable std::atomic<std::int64_t> resident_{0};
  mutable std::atomic<std::uint64_t> fills_{0};
  mutable std::atomic<bool> pinned_{false};
};

// A frame of some renderer in progress, for eviction's sake (see above). The constructor hands
// out this frame's stamp.
class FrameLease {
 public:
  FrameLease();
  ~FrameLease();
  FrameLease(const FrameLease&) = delete;
  FrameLease& operator=(const FrameLease&) = delete;
  std::uint32_t frame() const { return frame_; }
  // True when no other frame was in progress when this one began and none began since: only
  // then may this frame evict.
  bool exclusive() const;

 private:
  std::uint32_t frame_;
};

// Evicts filled bricks of every BrickSlots whose stamp is older than `keepFrame`, least recently
// used first, until the process's filled bytes are at most `targetBytes`. Call only with an
// exclusive FrameLease. Returns the bricks evicted.
std::uint64_t evictLeastRecent(std::size_t targetBytes, std::uint32_t keepFrame);

}  // namespace vobj::render
