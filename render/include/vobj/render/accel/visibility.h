#pragma once
// Per-object visibility of the nodes of a source's MinMaxOctree (Grimm et al. 2004, section 3.1):
// a node is transparent for an object when, for every region whose label occurs in the node, the
// region's TransferTable gives zero opacity over the node's value range, or when the node lies
// outside one of the object's clip planes. Derived from the classification inputs only (transfer
// functions, regions, step, opacity unit, clip planes); VisibilityCache keys on exactly those, so
// moving the object or the camera never rebuilds it.
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/render/accel/brick_octree.h"
#include "vobj/render/kernels/shading.h"
#include "vobj/render/renderers/render_stats.h"
#include "vobj/render/scene/transfer_function.h"

namespace vobj::render {

// Conservative O(1) form of TransferTable::maxAlpha(lo, hi) > 0: true whenever lookup() can
// return a non-zero alpha for a value in [lo, hi] (and for NaN bounds). The table is cut into
// buckets between consecutive entry values; each bucket is tested once with maxAlpha(), queries
// widen by one bucket either side and count visible buckets with a prefix sum.
class AlphaRangeTest {
 public:
  AlphaRangeTest() = default;
  explicit AlphaRangeTest(const TransferTable& table);
  bool visible(float lo, float hi) const;

 private:
  bool transparent_ = true;
  float lo_ = 0.0f, hi_ = 0.0f, scale_ = 0.0f;
  bool belowVisible_ = false, aboveVisible_ = false;
  int buckets_ = 0;
  std::vector<std::uint32_t> prefix_;  // prefix_[b]: visible buckets before b
};

struct ObjectVisibility {
  // visible[level][node], levels and node indexing as in MinMaxOctree.
  std::vector<std::vector<std::uint8_t>> visible;
  int leafShift = 0, brickShift = 0;
  glm::ivec3 dims{0};
  glm::ivec3 leafNodes{0}, brickNodes{0};
  std::uint64_t visibleLeaves = 0, visibleBricks = 0;
  // The cell test of the segmented renderer's brick cache (the cell invisibility cache of the
  // paper's ref. [2]): can a sample whose trilinear stored value lies in [lo, hi] (the range of
  // its cell's eight corner values) have non-zero opacity? Conservative: true when any region's
  // table (labels are not resolved per cell) may be visible over the padded physical range.
  bool storedRangeVisible(float lo, float hi) const;
  std::vector<AlphaRangeTest> regionTests;  // one per region that is visible somewhere
  // Per level: node grid x and x*y extents (index = x + nx * y + nxy * z), for the segmentation's walk.
  std::vector<glm::ivec2> levelStrides;
  // The segmentation's walk only: levels above the bricks, coarse[j] with nodes of
  // 2^(brickShift + 1 + j) cells, each visible when one of its (up to) eight children is, up to a
  // single node; the walk jumps over large empty regions in one step. coarseStrides as levelStrides.
  std::vector<std::vector<std::uint8_t>> coarse;
  std::vector<glm::ivec2> coarseStrides;
  float rescaleSlope = 1.0f, rescaleIntercept = 0.0f;

  const std::uint8_t* leafBits() const { return visible.front().data(); }
  // Cell (clamped floor of a sample position) -> is its leaf possibly visible.
  bool leafVisible(const glm::ivec3& c) const {
    return visible.front()[std::size_t(c.x >> leafShift) +
                           std::size_t(leafNodes.x) *
                               (std::size_t(c.y >> leafShift) + std::size_t(leafNodes.y) * std::size_t(c.z >> leafShift))] != 0;
  }
  bool brickVisible(int bx, int by, int bz) const {
    return visible.back()[std::size_t(bx) + std::size_t(brickNodes.x) * (std::size_t(by) + std::size_t(brickNodes.y) * std::size_t(bz))] != 0;
  }
};

// Computes the visibility of every node for object `o` (prepared for the current step).
ObjectVisibility computeVisibility(const PreparedObject& o, const MinMaxOctree& tree);

// Cache of ObjectVisibility keyed on the classification inputs (octree, transfer functions and
// regions, step, opacity unit, clip planes). Thread-safe; keeps at most `capacity` entries.
class VisibilityCache {
 public:
  explicit VisibilityCache(std::size_t capacity = 64) : capacity_(capacity) {}
  std::shared_ptr<const ObjectVisibility> get(const PreparedObject& o, const MinMaxOctree& tree, double stepMm,
                                              double opacityUnitMm);
  // Visibility structures computed so far (tests count rebuilds with it).
  std::uint64_t buildCount() const;
  void clear();

 private:
  struct Key {
    std::uint64_t tree = 0;  // MinMaxOctree::serial(), never its address (see there)
    std::vector<double> values;
    bool operator<(const Key& o) const { return tree != o.tree ? tree < o.tree : values < o.values; }
  };
  mutable std::mutex mutex_;
  std::size_t capacity_;
  std::uint64_t builds_ = 0, tick_ = 0;
  std::map<Key, std::pair<std::shared_ptr<const ObjectVisibility>, std::uint64_t>> entries_;
};

}  // namespace vobj::render
