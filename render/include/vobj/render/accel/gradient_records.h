#pragma once
// Per-voxel gradient records of a DataSource, in its bricked layout: for voxel (i, j, k) at
// BrickedVolume::address(i, j, k), four 16-bit integers
//   (v, Dx, Dy, Dz),  Dx = v(cl(i + 1), j, k) - v(cl(i - 1), j, k)  (cl: clamp to the grid), ...
// i.e. the stored value and its voxel central differences, exactly the integers reconstruction.h's
// gradient() subtracts for the corners of a cell whose corners are all inside the grid
// (0 <= i <= dims - 2 on every axis). The packet kernel reads a cell's value and gradient from
// four 16-byte loads (corner pairs along x) instead of 32 voxel loads; the images are unchanged
// bit for bit, because every difference is the same integer converted to the same float.
//
// One lazily filled table per (source, brick size) (DataSource::derived), shared by every object
// and frame: the records of a brick are filled (brick_slots.h) when the segmented renderer's mono
// renderer first enters the brick with a packet kernel, and only while the memory budget allows;
// never rebuilt when a transform, the camera or a transfer function changes. Records exist only
// for 8- and 16-bit integer voxels, and a brick's only when its central differences fit in 16 bits
// (any 8-bit volume; 16-bit ones within +-16383, i.e. every CT in Hounsfield units); elsewhere
// the kernel gathers the voxels. 4x the memory of the bricked voxels (8 bytes per voxel) for
// the bricks filled.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vobj/core/volume.h"
#include "vobj/render/accel/brick_slots.h"
#include "vobj/render/accel/bricked_volume.h"
#include "vobj/render/scene/scene.h"

namespace vobj::render {

class GradientRecords {
 public:
  // Records of all of `v` in `bricked`'s layout (bricked must be a BrickedVolume of v); not
  // available() when a difference anywhere does not fit.
  GradientRecords(const Volume& v, const BrickedVolume& bricked);
  // The same layout, every brick empty until ensure() fills it from `v` (kept alive here).
  GradientRecords(std::shared_ptr<const Volume> v, const BrickedVolume& bricked);
  GradientRecords(GradientRecords&&) noexcept = default;
  GradientRecords& operator=(GradientRecords&&) = delete;
  // The lazily filled records of a source (key(brickSize)).
  static const GradientRecords& of(const DataSource& source, int brickSize);
  static std::string key(int brickSize) { return "gradient-records/" + std::to_string(brickSize); }
  // Whether voxels of type t can have records (8- and 16-bit integers).
  static bool supports(VoxelType t) { return t != VoxelType::Float32; }

  // False when the voxel type (or, for the eager constructor, a central difference) does not fit
  // (see above); data() is null.
  bool available() const { return slots_ != nullptr; }
  // Fills the records of brick `b` when they are empty and the process's derived data stays within
  // `budget` (brick_slots.h); true when brick b's records can be read. Thread-safe.
  bool ensure(std::int64_t b, std::uint32_t frame, std::size_t budget = SIZE_MAX, bool* filledNow = nullptr) const;
  bool brickUsable(std::int64_t b) const { return slots_ && slots_->ready(b); }
  // Record of the voxel at bricked address a: data()[4 a .. 4 a + 3]; the storage is followed by
  // 16 bytes of padding (a 16-byte load at the last record stays inside the allocation).
  const std::int16_t* data() const { return slots_ ? reinterpret_cast<const std::int16_t*>(slots_->data()) : nullptr; }
  // True when v is stored as an unsigned 16-bit value (UInt16 sources), else signed.
  bool unsignedValue() const { return unsignedValue_; }
  // Bytes of the layout (all bricks, filled or not).
  std::size_t byteSize() const { return slots_ ? std::size_t(slots_->count()) * slots_->brickBytes() + 16 : 0; }
  const BrickSlots* slots() const { return slots_.get(); }
  // Why records are not available ("" when they are).
  const std::string& reason() const { return reason_; }

 private:
  bool fill(std::int64_t b, std::int16_t* out) const;
  template <class Rows>
  bool fillFrom(const Rows& rows, std::int64_t b, std::int16_t* out) const;

  std::shared_ptr<const Volume> keep_;
  const Volume* source_ = nullptr;  // null once every brick is filled (the eager constructor)
  // The source's bricks (the lazy constructor: BrickedVolume::of of the same source), read
  // instead of the voxels once they hold all of them (BrickedVolume::holdAllVoxels()).
  const BrickedVolume* bricked_ = nullptr;
  glm::ivec3 dims_{0}, bricks_{0};
  int brickSize_ = 0;
  std::unique_ptr<BrickSlots> slots_;
  bool unsignedValue_ = false;
  std::string reason_;
};

}  // namespace vobj::render
