#pragma once
// Bricked voxel layout of a DataSource (Grimm et al. 2004, section 3.1): the grid is cut into
// fixed-size cubic bricks of B^3 voxels (B a power of two), each stored contiguously, bricks in
// x-fastest order. Border bricks are stored full size (their padding replicates the edge voxels and
// is never read through the accessor, which clamps indices to the grid like LinearAccessor).
//
// Neighbour addressing without inflated bricks: the address of voxel (i, j, k) is separable,
//   address = offX[i] + offY[j] + offZ[k],
// with offX[i] = (i >> s) * B^3 + (i & (B-1)), offY[j] = (j >> s) * nbx * B^3 + (j & (B-1)) * B,
// offZ[k] = (k >> s) * nbx * nby * B^3 + (k & (B-1)) * B^2. This is the paper's offset look-up
// idea taken to its limit: instead of one table of neighbour offsets per position subset, three
// one-dimensional tables make every neighbour (inside the brick or across any of its 26 borders)
// three loads and two adds, with no branch on the subset and no memory beyond 3 * n entries.
// reconstruction.h's trilinear() gathers a cell's 8 voxels from 6 table entries, gradient() its 32
// voxels from 12.
//
// Bricks are filled on demand (brick_slots.h): a lazily built BrickedVolume reserves the layout for
// the whole grid but copies a brick from the source volume only when ensure() asks for it, so a
// scene pays for the bricks its objects can show. The segmented renderer ensures, before a frame,
// every brick a visible octree node of an object lies in and their neighbours (a sample's value
// and gradient read one voxel beyond its cell); unfilled bricks read as zeros.
#include <atomic>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/core/volume.h"
#include "vobj/render/accel/brick_slots.h"
#include "vobj/render/kernels/shading.h"
#include "vobj/render/renderers/render_stats.h"
#include "vobj/render/scene/scene.h"

namespace vobj::render {

// log2(v) when v is a positive power of two, else -1 (brick and octree leaf sizes).
inline int log2Exact(int v) {
  return v > 0 && std::has_single_bit(unsigned(v)) ? std::countr_zero(unsigned(v)) : -1;
}

class BrickedVolume {
 public:
  // Copies all of `v` into bricks of brickSize^3 voxels. Throws ArgumentError unless brickSize is
  // a power of two in [2, 256].
  BrickedVolume(const Volume& v, int brickSize);
  // The same layout, every brick empty until ensure() fills it from `v` (kept alive here).
  BrickedVolume(std::shared_ptr<const Volume> v, int brickSize);
  BrickedVolume(BrickedVolume&& o) noexcept;

  // The lazily filled bricked copy of a source's volume, one per (source, brick size), shared by
  // every object and frame (DataSource::derived, key "bricked/<B>").
  static const BrickedVolume& of(const DataSource& source, int brickSize);

  // Fills brick `b` (index x + nbx * (y + nby * z)) when it is empty and the process's derived
  // data stays within `budget` (brick_slots.h); thread-safe. `frame` stamps it as used
  // (FrameLease::frame()); `filledNow` is set when this call filled it. False: not filled.
  bool ensure(std::int64_t b, std::uint32_t frame, std::size_t budget = SIZE_MAX, bool* filledNow = nullptr) const;
  std::int64_t brickIndex(int bx, int by, int bz) const {
    return std::int64_t(bx) + std::int64_t(bricks_.x) * (std::int64_t(by) + std::int64_t(bricks_.y) * bz);
  }
  bool brickReady(std::int64_t b) const { return slots_->ready(b); }

  // One copy of the voxels: fills every brick and takes the source's linear voxels out of memory
  // (Volume::moveVoxelsOut), a z row of bricks at a time, each row's voxels released as soon as it
  // is copied, so the process never holds both copies whole. The bricks are then never evicted;
  // the source's voxels come back (copied from the bricks) when anything reads them. For a
  // source whose bricked copy would hold nearly all of it anyway (SegmentedRenderer, with
  // DataSource::singleCopy()). False, and nothing done, when the bricks still missing do not fit
  // `budget`. `filled` (optional) counts the bricks this call filled.
  bool holdAllVoxels(std::uint32_t frame, std::size_t budget, std::uint64_t* filled = nullptr) const;
  // Whether every brick holds its voxels for good (the eager constructor, holdAllVoxels()).
  bool holdsAllVoxels() const { return holdsAll_.load(std::memory_order_acquire); }
  const BrickSlots& slots() const { return *slots_; }
  BrickSlots& slots() { return *slots_; }

  VoxelType type() const { return type_; }
  glm::ivec3 dims() const { return dims_; }
  int brickSize() const { return brickSize_; }
  int brickShift() const { return brickShift_; }
  glm::ivec3 bricks() const { return bricks_; }  // bricks per axis
  std::int64_t brickCount() const { return std::int64_t(bricks_.x) * bricks_.y * bricks_.z; }
  // Bytes of the layout (all bricks, whether filled or not, and the padding).
  std::size_t byteSize() const { return std::size_t(slots_->count()) * slots_->brickBytes() + 8; }

  std::size_t address(int i, int j, int k) const {
    return offX_[std::size_t(i)] + offY_[std::size_t(j)] + offZ_[std::size_t(k)];
  }
  template <class T>
  const T* data() const {
    return reinterpret_cast<const T*>(slots_->data());
  }
  const std::size_t* offX() const { return offX_.data(); }
  const std::size_t* offY() const { return offY_.data(); }
  const std::size_t* offZ() const { return offZ_.data(); }
  // The same tables as 32-bit signed offsets (for SIMD gathers), or nullptr when the bricked grid
  // has 2^31 voxels or more. The voxel storage is followed by 8 bytes of padding, so a 4-byte
  // load at any voxel stays inside the allocation.
  const std::int32_t* offX32() const { return offX32_.empty() ? nullptr : offX32_.data(); }
  const std::int32_t* offY32() const { return offY32_.empty() ? nullptr : offY32_.data(); }
  const std::int32_t* offZ32() const { return offZ32_.empty() ? nullptr : offZ32_.data(); }

 private:
  VoxelType type_;
  glm::ivec3 dims_;
  int brickSize_, brickShift_;
  glm::ivec3 bricks_;
  std::vector<std::size_t> offX_, offY_, offZ_;
  std::vector<std::int32_t> offX32_, offY32_, offZ32_;
  std::shared_ptr<const Volume> keep_;
  const Volume* source_ = nullptr;  // null once every brick is filled (the eager constructor)
  // Shared with the source volume's bringBack (holdAllVoxels()), which copies from the bricks.
  std::shared_ptr<BrickSlots> slots_;
  mutable std::atomic<bool> holdsAll_{false};

  void layout(const Volume& v);
  bool fill(const std::byte* voxels, std::int64_t b, std::byte* dst) const;
};

// Accessor over a BrickedVolume: the same values as LinearAccessor<T> over the source volume.
template <class T>
struct BrickedAccessor {
  const T* data = nullptr;
  const std::size_t *ox = nullptr, *oy = nullptr, *oz = nullptr;
  glm::ivec3 dims_{0};
  const BrickedVolume* volume = nullptr;
  explicit BrickedAccessor(const BrickedVolume& b)
      : data(b.data<T>()), ox(b.offX()), oy(b.offY()), oz(b.offZ()), dims_(b.dims()), volume(&b) {}
  glm::ivec3 dims() const { return dims_; }
  float fetch(int i, int j, int k) const { return float(data[ox[i] + oy[j] + oz[k]]); }
  // Offset accessor (reconstruction.h): trilinear(), gradient() and sampleObject() gather a cell's
  // voxels from three table entries per axis, with the arithmetic LinearAccessor uses.
  const T* base() const { return data; }
  std::size_t offX(int i) const { return ox[i]; }
  std::size_t offY(int j) const { return oy[j]; }
  std::size_t offZ(int k) const { return oz[k]; }
};

}  // namespace vobj::render
