#include "vobj/render/accel/bricked_volume.h"

#include <algorithm>
#include <atomic>
#include <string>

#if defined(__linux__)
#include <sys/mman.h>
#endif

#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "accel/huge_pages.h"

namespace vobj::render {

void BrickedVolume::layout(const Volume& v) {
  type_ = v.type();
  dims_ = v.dims();
  brickShift_ = log2Exact(brickSize_);
  if (brickShift_ < 1 || brickSize_ > 256)
    throw ArgumentError("brick size must be a power of two in [2, 256], got " + std::to_string(brickSize_));
  const int b = brickSize_;
  bricks_ = (dims_ + glm::ivec3(b - 1)) / b;
  const std::size_t b3 = std::size_t(b) * b * b;
  offX_.resize(std::size_t(dims_.x));
  offY_.resize(std::size_t(dims_.y));
  offZ_.resize(std::size_t(dims_.z));
  for (int i = 0; i < dims_.x; ++i)
    offX_[std::size_t(i)] = std::size_t(i >> brickShift_) * b3 + std::size_t(i & (b - 1));
  for (int j = 0; j < dims_.y; ++j)
    offY_[std::size_t(j)] =
        std::size_t(j >> brickShift_) * std::size_t(bricks_.x) * b3 + std::size_t(j & (b - 1)) * b;
  for (int k = 0; k < dims_.z; ++k)
    offZ_[std::size_t(k)] =
        std::size_t(k >> brickShift_) * std::size_t(bricks_.x) * std::size_t(bricks_.y) * b3 +
        std::size_t(k & (b - 1)) * std::size_t(b) * b;
  const std::size_t voxels = std::size_t(brickCount()) * b3;
  if (voxels < (std::size_t(1) << 31)) {
    offX32_.assign(offX_.begin(), offX_.end());
    offY32_.assign(offY_.begin(), offY_.end());
    offZ32_.assign(offZ_.begin(), offZ_.end());
  }
  // Zero pages: the 8 bytes of padding (see offX32()) read as zeros without being written. Huge
  // pages only where most bricks are filled (huge_pages.h).
  slots_ = std::make_shared<BrickSlots>(brickCount(), b3 * voxelSize(type_), 8, false);
}

namespace detail {

void adviseHugePages(const BrickSlots& slots, const std::vector<std::uint8_t>* wanted) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr std::uintptr_t chunk = std::uintptr_t(2) << 20;
  const std::uintptr_t base = std::uintptr_t(slots.data());
  const std::size_t bb = slots.brickBytes();
  const std::uintptr_t end = base + std::uintptr_t(slots.count()) * bb;
  for (std::uintptr_t c = (base + chunk - 1) / chunk * chunk; c + chunk <= end; c += chunk) {
    const std::int64_t first = std::int64_t((c - base) / bb), last = std::int64_t((c + chunk - base - 1) / bb);
    std::int64_t n = 0;
    for (std::int64_t b = first; b <= last; ++b) n += !wanted || (*wanted)[std::size_t(b)] ? 1 : 0;
    if (2 * n >= last - first + 1) (void)madvise(reinterpret_cast<void*>(c), chunk, MADV_HUGEPAGE);  // advice only
  }
#else
  (void)slots;
  (void)wanted;
#endif
}

}  // namespace detail

namespace {

// Brick `bi` of the linear voxels `src` (of `dims`) into dst, one row of voxels per inner loop
// (inlined, vectorized: a row is a few dozen bytes, too short for a memcpy call to pay); padding
// of border bricks replicates the clamped edge voxels. Back (holdAllVoxels' bringBack): the
// brick's voxels inside the grid from dst into src.
template <class T, bool Back = false>
void copyBrick(glm::ivec3 dims, T* src, glm::ivec3 bricks, int b, std::int64_t bi, T* __restrict dst) {
  const int bx = int(bi % bricks.x), by = int((bi / bricks.x) % bricks.y),
            bz = int(bi / (std::int64_t(bricks.x) * bricks.y));
  const int i0 = bx * b, run = std::min(b, dims.x - i0);
  for (int lz = 0; lz < b; ++lz)
    for (int ly = 0; ly < b; ++ly) {
      const int j = by * b + ly, k = bz * b + lz;
      if (Back && (j >= dims.y || k >= dims.z)) continue;
      const int jc = std::min(j, dims.y - 1), kc = std::min(k, dims.z - 1);
      T* __restrict row = dst + std::size_t(b) * (std::size_t(ly) + std::size_t(b) * std::size_t(lz));
      T* __restrict in = src + (std::size_t(i0) + std::size_t(dims.x) * (std::size_t(jc) + std::size_t(dims.y) * std::size_t(kc)));
      if constexpr (Back) {
        for (int lx = 0; lx < run; ++lx) in[lx] = row[lx];
      } else {
        for (int lx = 0; lx < run; ++lx) row[lx] = in[lx];
        for (int lx = run; lx < b; ++lx) row[lx] = in[run - 1];
      }
    }
}

}  // namespace

bool BrickedVolume::fill(const std::byte* voxels, std::int64_t bi, std::byte* dst) const {
  visitVoxelType(type_, [&](auto tag) {
    using T = decltype(tag);
    copyBrick<T>(dims_, const_cast<T*>(reinterpret_cast<const T*>(voxels)), bricks_, brickSize_, bi,
                 reinterpret_cast<T*>(dst));
  });
  return true;
}

BrickedVolume::BrickedVolume(const Volume& v, int brickSize) : brickSize_(brickSize) {
  layout(v);
  detail::adviseHugePages(*slots_, nullptr);
  source_ = &v;
  parallelFor(0, brickCount(), [&](std::int64_t bi) { ensure(bi, 0); });
  source_ = nullptr;
  slots_->pin();
  holdsAll_.store(true);
}

BrickedVolume::BrickedVolume(BrickedVolume&& o) noexcept
    : type_(o.type_), dims_(o.dims_), brickSize_(o.brickSize_), brickShift_(o.brickShift_), bricks_(o.bricks_),
      offX_(std::move(o.offX_)), offY_(std::move(o.offY_)), offZ_(std::move(o.offZ_)), offX32_(std::move(o.offX32_)),
      offY32_(std::move(o.offY32_)), offZ32_(std::move(o.offZ32_)), keep_(std::move(o.keep_)), source_(o.source_),
      slots_(std::move(o.slots_)), holdsAll_(o.holdsAll_.load()) {}

bool BrickedVolume::holdAllVoxels(std::uint32_t frame, std::size_t budget, std::uint64_t* filled) const {
  if (holdsAllVoxels()) return true;
  if (!source_) return false;
  std::size_t missing = 0;
  for (std::int64_t b = 0; b < brickCount(); ++b)
    if (!slots_->ready(b)) missing += slots_->brickBytes();
  if (brickMemory().residentBytes + missing > budget) return false;
  const Volume& v = *source_;
  detail::adviseHugePages(*slots_, nullptr);
  const std::size_t sliceBytes = std::size_t(dims_.x) * std::size_t(dims_.y) * voxelSize(type_);
  const std::int64_t perRow = std::int64_t(bricks_.x) * bricks_.y;
  std::atomic<std::uint64_t> count{0};
  std::atomic<bool> ok{true};
  const auto copyOut = [&](const std::byte* voxels, const Volume::ReleaseBytes& release) {
    for (int bz = 0; bz < bricks_.z && ok; ++bz) {
      parallelFor(0, perRow, [&](std::int64_t i) {
        const std::int64_t b = bz * perRow + i;
        bool now = false;
        if (!slots_->ensure(b, frame, [&](std::byte* dst) { return fill(voxels, b, dst); }, SIZE_MAX, &now))
          ok.store(false);
        if (now) count.fetch_add(1, std::memory_order_relaxed);
      });
      // The row's slices are in bricks now (a brick reads only its own voxels).
      if (ok) release(sliceBytes * std::size_t(bz * brickSize_), sliceBytes * std::size_t((bz + 1) * brickSize_));
    }
  };
  // The bringBack owns the bricks' storage (it may outlive this BrickedVolume) and copies of the layout.
  const std::shared_ptr<const BrickSlots> slots = slots_;
  const glm::ivec3 dims = dims_, bricks = bricks_;
  const int b = brickSize_;
  const VoxelType type = type_;
  v.moveVoxelsOut(copyOut, [slots, dims, bricks, b, type](std::span<std::byte> bytes) {
    visitVoxelType(type, [&](auto tag) {
      using T = decltype(tag);
      parallelFor(0, slots->count(), [&](std::int64_t bi) {
        if (!slots->ready(bi)) return;
        copyBrick<T, true>(dims, reinterpret_cast<T*>(bytes.data()), bricks, b, bi,
                           reinterpret_cast<T*>(slots->brick(bi)));
      });
    });
  });
  if (filled) *filled += count.load();
  if (!ok) return false;  // not reached for voxels (fill never fails); the source brings them back
  slots_->pin();
  holdsAll_.store(true, std::memory_order_release);
  return true;
}

BrickedVolume::BrickedVolume(std::shared_ptr<const Volume> v, int brickSize)
    : brickSize_(brickSize), keep_(std::move(v)) {
  layout(*keep_);
  source_ = keep_.get();
}

bool BrickedVolume::ensure(std::int64_t b, std::uint32_t frame, std::size_t budget, bool* filledNow) const {
  if (!source_) return true;  // eager: every brick was filled by the constructor
  // Through the source's accessor: it brings the voxels back when another brick size's bricks
  // took them out (holdAllVoxels()).
  return slots_->ensure(
      b, frame, [&](std::byte* dst) { return fill(source_->rawBytes().data(), b, dst); }, budget, filledNow);
}

const BrickedVolume& BrickedVolume::of(const DataSource& source, int brickSize) {
  return source.derived<BrickedVolume>("bricked/" + std::to_string(brickSize),
                                       [&] { return BrickedVolume(source.volumePtr(), brickSize); });
}

}  // namespace vobj::render
