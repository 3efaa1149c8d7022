#include "vobj/render/accel/brick_octree.h"

#include <atomic>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <type_traits>
#include <vector>

#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/core/voxel_ranges.h"
#include "vobj/render/accel/bricked_volume.h"

namespace vobj::render {

namespace {

// Calls leaf(index, lo, hi) for every leaf, in parallel over rows of leaves, with the voxel box
// [lo, hi] a leaf's range covers: [c0, c0 + L] per axis, clamped (see the header for why).
template <class Leaf>
void forEachLeaf(glm::ivec3 n, const MinMaxOctree::Level& leaves, int leafSize, const Leaf& leaf) {
  const glm::ivec3 ln = leaves.nodes;
  parallelFor(0, std::int64_t(ln.z) * ln.y, [&](std::int64_t row) {
    const int ly = int(row % ln.y), lz = int(row / ln.y);
    const int y0 = ly * leafSize, y1 = std::min(y0 + leafSize, n.y - 1);
    const int z0 = lz * leafSize, z1 = std::min(z0 + leafSize, n.z - 1);
    for (int lx = 0; lx < ln.x; ++lx) {
      const int x0 = lx * leafSize, x1 = std::min(x0 + leafSize, n.x - 1);
      leaf(leaves.index(lx, ly, lz), glm::ivec3(x0, y0, z0), glm::ivec3(x1, y1, z1));
    }
  });
}

template <class T>
void buildLeafLabels(const Volume& labels, MinMaxOctree::Level& leaves, int leafSize) {
  const T* d = labels.voxels<T>().data();
  forEachLeaf(labels.dims(), leaves, leafSize, [&](std::size_t idx, glm::ivec3 c0, glm::ivec3 c1) {
    std::uint64_t mask = 0;
    for (int k = c0.z; k <= c1.z; ++k)
      for (int j = c0.y; j <= c1.y; ++j) {
        const T* line = d + labels.index(0, j, k);
        for (int i = c0.x; i <= c1.x; ++i) {
          const long long l = (long long)line[i];
          // labelAt() may return a negative label, which regionAt() treats as label 0.
          mask |= std::uint64_t(1) << (l < 0 ? 0 : (l >= 63 ? 63 : l));
        }
      }
    leaves.labels[idx] = mask;
  });
}

std::uint64_t nextSerial() {
  static std::atomic<std::uint64_t> next{1};
  return next.fetch_add(1, std::memory_order_relaxed);
}

}  // namespace

MinMaxOctree::MinMaxOctree(const Volume& volume, const Volume* labels, int brickSize, int leafSize)
    : serial_(nextSerial()), dims_(volume.dims()), brickSize_(brickSize), leafSize_(leafSize), hasLabels_(labels != nullptr) {
  const int bs = log2Exact(brickSize), ls = log2Exact(leafSize);
  if (bs < 0 || ls < 0 || leafSize > brickSize)
    throw ArgumentError("octree needs power-of-two leaf and brick sizes with leaf <= brick (got leaf " +
                        std::to_string(leafSize) + ", brick " + std::to_string(brickSize) + ")");
  for (int s = ls; s <= bs; ++s) {
    Level l;
    l.cellSize = 1 << s;
    l.shift = s;
    l.nodes = (dims_ + glm::ivec3(l.cellSize - 1)) / l.cellSize;
    const std::size_t count = std::size_t(l.nodes.x) * l.nodes.y * l.nodes.z;
    if (s > ls) {  // the leaves' ranges are copied whole below
      l.lo.resize(count);
      l.hi.resize(count);
    }
    if (hasLabels_) l.labels.resize(count);
    levels_.push_back(std::move(l));
  }
  // Leaves: the ranges taken while the voxels were written when they are of this leaf size, else
  // a pass over the voxels now.
  const VoxelRanges* ranges = volume.ranges();
  std::optional<VoxelRanges> computed;
  if (!ranges || ranges->blockSize() != leafSize) ranges = &computed.emplace(VoxelRanges::of(volume, leafSize));
  levels_[0].lo = ranges->lo();
  levels_[0].hi = ranges->hi();
  if (labels) {
    switch (labels->type()) {
      case VoxelType::UInt8: buildLeafLabels<std::uint8_t>(*labels, levels_[0], leafSize); break;
      case VoxelType::Int16: buildLeafLabels<std::int16_t>(*labels, levels_[0], leafSize); break;
      case VoxelType::UInt16: buildLeafLabels<std::uint16_t>(*labels, levels_[0], leafSize); break;
      case VoxelType::Float32: throw ArgumentError("label volume must hold integers");
    }
  }
  // Upper levels: union of the (up to) eight children. A node's voxel range [c0, c0 + S] is the
  // union of its children's [c0, c0 + S/2] and [c0 + S/2, c0 + S].
  for (std::size_t li = 1; li < levels_.size(); ++li) {
    const Level& c = levels_[li - 1];
    Level& p = levels_[li];
    parallelFor(0, p.nodes.z, [&](std::int64_t zi) {
      const int z = int(zi);
      for (int y = 0; y < p.nodes.y; ++y)
        for (int x = 0; x < p.nodes.x; ++x) {
          float lo = std::numeric_limits<float>::infinity(), hi = -lo;
          bool nan = false;
          std::uint64_t mask = 0;
          for (int dz = 0; dz < 2; ++dz)
            for (int dy = 0; dy < 2; ++dy)
              for (int dx = 0; dx < 2; ++dx) {
                const int cx = 2 * x + dx, cy = 2 * y + dy, cz = 2 * z + dz;
                if (cx >= c.nodes.x || cy >= c.nodes.y || cz >= c.nodes.z) continue;
                const std::size_t ci = c.index(cx, cy, cz);
                if (std::isnan(c.lo[ci])) nan = true;
                lo = std::min(lo, c.lo[ci]);
                hi = std::max(hi, c.hi[ci]);
                if (hasLabels_) mask |= c.labels[ci];
              }
          const std::size_t pi = p.index(x, y, z);
          p.lo[pi] = nan ? std::numeric_limits<float>::quiet_NaN() : lo;
          p.hi[pi] = nan ? std::numeric_limits<float>::quiet_NaN() : hi;
          if (hasLabels_) p.labels[pi] = mask;
        }
    });
  }
}

const MinMaxOctree& MinMaxOctree::of(const DataSource& source, int brickSize, int leafSize) {
  return source.derived<MinMaxOctree>("octree/" + std::to_string(brickSize) + "/" + std::to_string(leafSize), [&] {
    return MinMaxOctree(source.volume(), source.labels(), brickSize, leafSize);
  });
}

}  // namespace vobj::render
