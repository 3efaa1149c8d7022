#pragma once
// Ranges of a volume's stored voxel values over small blocks, built slice by slice while the voxels
// are written (generated, decoded, read), so that a renderer gets the leaves of its min/max octree
// (render/accel/brick_octree.h) without a pass of its own over every voxel: the slice is still in cache
// when its ranges are taken. A Volume carries them (Volume::ranges()), so every object of a source
// shares them.
//
// Block (bx, by, bz) of size L covers the voxels [b L, b L + L] per axis, clamped to the grid: one
// voxel beyond the block on its high side, because a sample in the block's cells interpolates
// between voxels c and c + 1. A non-finite float voxel makes its blocks' ranges NaN.
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/core/volume.h"

namespace vobj {

class VoxelRanges {
 public:
  // The block size loaders use: the segmented renderer's default octree leaf (SegmentedOptions).
  static constexpr int kBlockSize = 4;

  // Throws ArgumentError for non-positive dimensions or block size.
  VoxelRanges(glm::ivec3 dims, VoxelType type, int blockSize = kBlockSize);
  VoxelRanges(VoxelRanges&&) noexcept;
  ~VoxelRanges();

  // Folds slice k in: dims.x * dims.y stored values of type() (x fastest) at `slice`. Thread-safe
  // (different slices from different threads); a slice added again (rewritten) folds in again.
  void addSlice(int k, const void* slice);
  // The ranges of all of `v`, slice by slice in parallel (a pass of its own).
  static VoxelRanges of(const Volume& v, int blockSize = kBlockSize);

  bool complete() const { return slicesAdded_ == dims_.z; }
  glm::ivec3 dims() const { return dims_; }
  VoxelType type() const { return type_; }
  int blockSize() const { return blockSize_; }
  glm::ivec3 blocks() const { return blocks_; }
  std::size_t index(int bx, int by, int bz) const {
    return std::size_t(bx) + std::size_t(blocks_.x) * (std::size_t(by) + std::size_t(blocks_.y) * std::size_t(bz));
  }
  // Stored-value range per block (index()); NaN where the block holds a non-finite voxel.
  const std::vector<float>& lo() const { return lo_; }
  const std::vector<float>& hi() const { return hi_; }

 private:
  glm::ivec3 dims_, blocks_;
  VoxelType type_;
  int blockSize_;
  std::vector<float> lo_, hi_;
  std::unique_ptr<std::mutex[]> rowLocks_;  // one per z row of blocks
  std::mutex countLock_;
  std::vector<std::uint8_t> added_;  // per slice: folded in
  int slicesAdded_ = 0;               // distinct slices folded in
};

}  // namespace vobj
