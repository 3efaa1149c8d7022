#pragma once
// Per-brick min/max and a small min/max octree inside each brick (Grimm et al. 2004, section 3.1,
// after their ref. [2]). Stored level by level over the whole grid: level 0 holds leaves of
// leafSize^3 cells, level l nodes of (leafSize << l)^3 cells, the top level one node per brick, so
// the nodes of one brick form that brick's octree.
//
// Conservative value ranges: a sample p belongs to the node holding its cell c = clamp(floor(p)).
// Its classification reads the trilinear value of voxels c .. c+1 (clamped) and the label of the
// nearest voxel (also in c .. c+1). A node of cells [c0, c0 + S) therefore stores the range of the
// stored voxel values in [c0, c0 + S] (one voxel beyond the node on the high side, clamped to the
// grid) and the set of labels there. Gradients read one voxel further but do not change whether a
// sample is transparent (sampleObject() returns before computing them), so they do not widen the
// range. Non-finite voxels make a node's range NaN, which every test treats as "may be visible".
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/core/volume.h"
#include "vobj/render/scene/scene.h"

namespace vobj::render {

class MinMaxOctree {
 public:
  struct Level {
    int cellSize = 0;      // cells per node edge: leafSize << level
    int shift = 0;         // log2(cellSize)
    glm::ivec3 nodes{0};   // nodes per axis
    std::vector<float> lo, hi;  // stored-value range per node (NaN: non-finite data inside)
    std::vector<std::uint64_t> labels;  // bit b: label b present (b < 63); bit 63: a label >= 63
    std::size_t index(int x, int y, int z) const {
      return std::size_t(x) + std::size_t(nodes.x) * (std::size_t(y) + std::size_t(nodes.y) * std::size_t(z));
    }
    std::size_t count() const { return lo.size(); }
  };

  // Throws ArgumentError unless leafSize and brickSize are powers of two, leafSize <= brickSize.
  MinMaxOctree(const Volume& volume, const Volume* labels, int brickSize, int leafSize);
  // Built once per (source, brick size, leaf size): DataSource::derived key "octree/<B>/<L>".
  static const MinMaxOctree& of(const DataSource& source, int brickSize, int leafSize);

  glm::ivec3 dims() const { return dims_; }
  int brickSize() const { return brickSize_; }
  int leafSize() const { return leafSize_; }
  bool hasLabels() const { return hasLabels_; }
  int levelCount() const { return int(levels_.size()); }
  const Level& level(int l) const { return levels_[std::size_t(l)]; }
  const Level& leaves() const { return levels_.front(); }
  const Level& bricks() const { return levels_.back(); }
  // This octree's identity, unique in the process and never reused (an address is: a new
  // source's octree may be allocated where a freed one's was). VisibilityCache keys on it.
  std::uint64_t serial() const { return serial_; }

 private:
  std::uint64_t serial_;
  glm::ivec3 dims_;
  int brickSize_, leafSize_;
  bool hasLabels_ = false;
  std::vector<Level> levels_;
};

}  // namespace vobj::render
