#pragma once
// Per-voxel gradient records of a DataSource, in its bricked layout: for voxel (i, j, k) at
// BrickedVolume::address(i, j, k), four 16-bit integers
//   (v, Dx, Dy, Dz),  Dx = v(cl(i + 1), j, k) - v(cl(i - 1), j, k)  (cl: clamp to the grid), ...
// i.e. the stored value and its voxel central differences, exactly the integers kernels.h's
// gradient() subtracts for the corners of a cell whose corners are all inside the grid
// (0 <= i <= dims - 2 on every axis). The packet kernel reads a cell's value and gradient from
// four 16-byte loads (corner pairs along x) instead of 32 voxel loads; the images are unchanged
// bit for bit, because every difference is the same integer converted to the same float.
//
// Built once per (source, brick size) (DataSource::derived) and shared by every object and
// frame; never rebuilt when a transform, the camera or a transfer function changes. Available
// only for 8- and 16-bit integer voxels whose central differences fit in 16 bits (any 8-bit
// volume; 16-bit ones within +-16383, i.e. every CT in Hounsfield units); 4x the memory of the
// bricked voxels (8 bytes per voxel).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vobj/core/huge_buffer.h"
#include "vobj/core/volume.h"
#include "vobj/render/bricked_volume.h"
#include "vobj/render/scene.h"

namespace vobj::render {

class GradientRecords {
 public:
  // Records of `v` in `bricked`'s layout (bricked must be a BrickedVolume of v).
  GradientRecords(const Volume& v, const BrickedVolume& bricked);
  ~GradientRecords();
  GradientRecords(GradientRecords&& o) noexcept;
  GradientRecords& operator=(GradientRecords&&) = delete;
  static const GradientRecords& of(const DataSource& source, int brickSize);
  static std::string key(int brickSize) { return "gradient-records/" + std::to_string(brickSize); }
  // Bytes of all records alive in this process (the renderer's budget across sources: a time
  // series of many large volumes must not take several times the memory of its voxels).
  static std::size_t liveBytes();
  // The records' size for a bricked volume, before building them.
  static std::size_t bytesFor(const BrickedVolume& bricked);

  // False when the voxel type or a central difference does not fit (see above); data() is null.
  bool available() const { return !records_.empty(); }
  // Record of the voxel at bricked address a: data()[4 a .. 4 a + 3]; the storage is followed by
  // 16 bytes of padding (a 16-byte load at the last record stays inside the allocation).
  const std::int16_t* data() const { return available() ? records_.data() : nullptr; }
  // True when v is stored as an unsigned 16-bit value (UInt16 sources), else signed.
  bool unsignedValue() const { return unsignedValue_; }
  std::size_t byteSize() const { return records_.size() * sizeof(std::int16_t); }
  // Why records are not available ("" when they are).
  const std::string& reason() const { return reason_; }

 private:
  HugeBuffer<std::int16_t> records_;  // allocated uninitialised, every entry written once
  bool unsignedValue_ = false;
  std::string reason_;
};

}  // namespace vobj::render
