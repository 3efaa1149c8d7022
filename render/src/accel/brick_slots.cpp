#include "vobj/render/accel/brick_slots.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <mutex>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#if defined(__linux__)
#include <sys/resource.h>
#include <unistd.h>
#endif

namespace vobj::render {

namespace {

struct Account {
  std::atomic<std::size_t> resident{0}, peak{0};
  std::atomic<std::uint64_t> filled{0}, evicted{0};
  std::atomic<std::uint32_t> frame{0};
  // Guards `slots` and `inFlight`: frames begin and end, stores come and go, and eviction runs
  // under it, so no frame can begin while bricks are evicted.
  std::mutex mutex;
  std::vector<BrickSlots*> slots;
  int inFlight = 0;
};

Account& account() {
  static Account a;
  return a;
}

}  // namespace

BrickMemoryStats brickMemory() {
  Account& a = account();
  BrickMemoryStats s;
  s.residentBytes = a.resident.load(std::memory_order_relaxed);
  s.peakBytes = a.peak.load(std::memory_order_relaxed);
  s.filled = a.filled.load(std::memory_order_relaxed);
  s.evicted = a.evicted.load(std::memory_order_relaxed);
  return s;
}

namespace {
std::atomic<std::size_t> gDefaultBudget{0};
}  // namespace

void setDefaultMemoryBudget(std::size_t bytes) { gDefaultBudget.store(bytes); }

std::size_t defaultMemoryBudget() {
  if (const std::size_t b = gDefaultBudget.load()) return b;
  if (const char* e = std::getenv("VOBJ_MEMORY_BUDGET_MB")) {
    char* end = nullptr;
    const double mb = std::strtod(e, &end);
    if (end != e && *end == '\0' && mb >= 0.0) return std::size_t(mb * 1048576.0);
  }
#if defined(__linux__)
  const long pages = sysconf(_SC_PHYS_PAGES), page = sysconf(_SC_PAGESIZE);
  if (pages > 0 && page > 0) return std::size_t(pages) * std::size_t(page) / 2;
#endif
  return std::size_t(4) << 30;
}

std::size_t peakResidentBytes() {
#if defined(__linux__)
  // VmHWM: the high-water mark of this process's own memory. getrusage's ru_maxrss also counts
  // the memory of the process that started this one (it survives exec), so a benchmark that
  // spawns cases would see its own size in every case.
  if (FILE* f = std::fopen("/proc/self/status", "r")) {
    char line[256];
    std::size_t kb = 0;
    while (std::fgets(line, sizeof line, f))
      if (std::sscanf(line, "VmHWM: %zu kB", &kb) == 1) break;
    std::fclose(f);
    if (kb > 0) return kb * 1024;
  }
  rusage u{};
  if (getrusage(RUSAGE_SELF, &u) == 0) return std::size_t(u.ru_maxrss) * 1024;  // kilobytes on Linux
#endif
  return 0;
}

BrickSlots::BrickSlots(std::int64_t count, std::size_t brickBytes, std::size_t paddingBytes, bool hugePages)
    : count_(count),
      brickBytes_(brickBytes),
      pages_(std::size_t(count) * brickBytes + paddingBytes, hugePages),
      state_(new std::atomic<std::uint8_t>[std::size_t(count)]),
      stamp_(new std::atomic<std::uint32_t>[std::size_t(count)]) {
  for (std::int64_t b = 0; b < count; ++b) {
    state_[std::size_t(b)].store(Empty, std::memory_order_relaxed);
    stamp_[std::size_t(b)].store(0, std::memory_order_relaxed);
  }
  Account& a = account();
  std::lock_guard<std::mutex> lock(a.mutex);
  a.slots.push_back(this);
}

BrickSlots::~BrickSlots() {
  Account& a = account();
  std::lock_guard<std::mutex> lock(a.mutex);
  a.slots.erase(std::find(a.slots.begin(), a.slots.end(), this));
  a.resident.fetch_sub(std::size_t(resident_.load()) * brickBytes_, std::memory_order_relaxed);
}

bool BrickSlots::reserve(std::size_t budget) const {
  std::atomic<std::size_t>& r = account().resident;
  std::size_t cur = r.load(std::memory_order_relaxed);
  do {
    if (cur + brickBytes_ > budget || cur + brickBytes_ < cur) return false;
  } while (!r.compare_exchange_weak(cur, cur + brickBytes_, std::memory_order_relaxed));
  std::size_t peak = account().peak.load(std::memory_order_relaxed);
  while (cur + brickBytes_ > peak &&
         !account().peak.compare_exchange_weak(peak, cur + brickBytes_, std::memory_order_relaxed)) {
  }
  return true;
}

void BrickSlots::unreserve() const { account().resident.fetch_sub(brickBytes_, std::memory_order_relaxed); }

void BrickSlots::filled() const {
  resident_.fetch_add(1, std::memory_order_relaxed);
  fills_.fetch_add(1, std::memory_order_relaxed);
  account().filled.fetch_add(1, std::memory_order_relaxed);
}

void BrickSlots::waitWhileFilling(std::int64_t b) const {
  // A brick takes microseconds to fill: yield rather than block.
  while (state_[std::size_t(b)].load(std::memory_order_acquire) == Filling) std::this_thread::yield();
}

void BrickSlots::evict(std::int64_t b) {
  std::atomic<std::uint8_t>& s = state_[std::size_t(b)];
  const std::uint8_t st = s.load(std::memory_order_acquire);
  if (st != Ready && st != Unusable) return;
  pages_.release(std::size_t(b) * brickBytes_, brickBytes_);
  s.store(Empty, std::memory_order_release);
  resident_.fetch_sub(1, std::memory_order_relaxed);
  account().resident.fetch_sub(brickBytes_, std::memory_order_relaxed);
  account().evicted.fetch_add(1, std::memory_order_relaxed);
}

FrameLease::FrameLease() {
  Account& a = account();
  std::lock_guard<std::mutex> lock(a.mutex);
  ++a.inFlight;
  frame_ = a.frame.fetch_add(1, std::memory_order_relaxed) + 1;
}

FrameLease::~FrameLease() {
  Account& a = account();
  std::lock_guard<std::mutex> lock(a.mutex);
  --a.inFlight;
}

bool FrameLease::exclusive() const {
  Account& a = account();
  std::lock_guard<std::mutex> lock(a.mutex);
  return a.inFlight == 1;
}

std::uint64_t evictLeastRecent(std::size_t targetBytes, std::uint32_t keepFrame) {
  Account& a = account();
  std::lock_guard<std::mutex> lock(a.mutex);
  // Another frame may be reading any brick: evict nothing (the budget is met again by a later frame).
  if (a.inFlight != 1 || a.resident.load() <= targetBytes) return 0;
  std::vector<std::tuple<std::uint32_t, BrickSlots*, std::int64_t>> candidates;
  for (BrickSlots* s : a.slots)
    if (!s->pinned())
      for (std::int64_t b = 0; b < s->count(); ++b) {
      const BrickSlots::State st = s->state(b);
      if ((st == BrickSlots::Ready || st == BrickSlots::Unusable) && s->stamp(b) < keepFrame)
        candidates.emplace_back(s->stamp(b), s, b);
    }
  std::sort(candidates.begin(), candidates.end(), [](const auto& x, const auto& y) {
    return std::get<0>(x) < std::get<0>(y);
  });
  std::uint64_t n = 0;
  for (const auto& [stamp, s, b] : candidates) {
    if (a.resident.load() <= targetBytes) break;
    s->evict(b);
    ++n;
  }
  return n;
}

}  // namespace vobj::render
