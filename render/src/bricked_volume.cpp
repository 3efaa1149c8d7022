#include "vobj/render/bricked_volume.h"

#include <algorithm>
#include <string>

#include "vobj/core/error.h"
#include "vobj/core/parallel.h"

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
  // Zero pages: the 8 bytes of padding (see offX32()) read as zeros without being written.
  slots_ = std::make_unique<BrickSlots>(brickCount(), b3 * voxelSize(type_), 8, true);
}

namespace {

// Brick `bi` of `v` into dst, one row of voxels per inner loop (inlined, vectorized: a row is a few
// dozen bytes, too short for a memcpy call to pay); padding of border bricks replicates the
// clamped edge voxels.
template <class T>
void fillBrick(const Volume& v, glm::ivec3 bricks, int b, std::int64_t bi, T* __restrict dst) {
  const glm::ivec3 dims = v.dims();
  const T* src = v.voxels<T>().data();
  const int bx = int(bi % bricks.x), by = int((bi / bricks.x) % bricks.y),
            bz = int(bi / (std::int64_t(bricks.x) * bricks.y));
  const int i0 = bx * b, run = std::min(b, dims.x - i0);
  for (int lz = 0; lz < b; ++lz)
    for (int ly = 0; ly < b; ++ly) {
      const int j = std::min(by * b + ly, dims.y - 1), k = std::min(bz * b + lz, dims.z - 1);
      T* __restrict row = dst + std::size_t(b) * (std::size_t(ly) + std::size_t(b) * std::size_t(lz));
      const T* __restrict in = src + v.index(i0, j, k);
      for (int lx = 0; lx < run; ++lx) row[lx] = in[lx];
      for (int lx = run; lx < b; ++lx) row[lx] = in[run - 1];
    }
}

}  // namespace

bool BrickedVolume::fill(std::int64_t bi, std::byte* dst) const {
  visitVoxelType(type_, [&](auto tag) {
    using T = decltype(tag);
    fillBrick<T>(*source_, bricks_, brickSize_, bi, reinterpret_cast<T*>(dst));
  });
  return true;
}

BrickedVolume::BrickedVolume(const Volume& v, int brickSize) : brickSize_(brickSize) {
  layout(v);
  source_ = &v;
  parallelFor(0, brickCount(), [&](std::int64_t bi) { ensure(bi, 0); });
  source_ = nullptr;
  slots_->pin();
}

BrickedVolume::BrickedVolume(std::shared_ptr<const Volume> v, int brickSize)
    : brickSize_(brickSize), keep_(std::move(v)) {
  layout(*keep_);
  source_ = keep_.get();
}

bool BrickedVolume::ensure(std::int64_t b, std::uint32_t frame, std::size_t budget, bool* filledNow) const {
  if (!source_) return true;  // eager: every brick was filled by the constructor
  return slots_->ensure(b, frame, [&](std::byte* dst) { return fill(b, dst); }, budget, filledNow);
}

const BrickedVolume& BrickedVolume::of(const DataSource& source, int brickSize) {
  return source.derived<BrickedVolume>("bricked/" + std::to_string(brickSize),
                                       [&] { return BrickedVolume(source.volumePtr(), brickSize); });
}

}  // namespace vobj::render
