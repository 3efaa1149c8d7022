#pragma once
// Per-brick caches of the segmented renderer's brick-wise mono renderer (internal header).
//
// While the segments of one object advance through one brick (segmented_renderer.cpp, monoBrick),
// two lazily filled caches cover the brick's cells, in the spirit of the paper's references [2]
// and [3]:
//
// - Corner records. For every virtual voxel index (I, J, K) a cell of the brick can touch
//   (I in [c0 - 1, c0 + B], c0 the brick's first cell, B the brick size), the record holds
//   (v, Dx, Dy, Dz): the stored value v(cl(I), cl(J), cl(K)) and the voxel central differences
//   Dx = v(cl(I + 1), cl(J), cl(K)) - v(cl(I - 1), cl(J), cl(K)) (likewise y, z), cl() clamping an
//   index to the grid. These are exactly the eight values and the 24 differences that
//   reconstruction.h's detail::value() and detail::gradient() compute from 32 voxels, so trilinear
//   interpolation of the eight corner records of a sample's cell, in the same order (x, then y,
//   then z), gives the same value and gradient (bit-identical without FMA contraction). A record
//   is computed once per brick visit and then shared by the up to eight cells around it and every
//   sample in them.
// - Cell states (the cell invisibility cache). A cell is classified the first time a sample
//   lands in it: invisible when no region's table can give non-zero opacity over the range of its
//   eight corner values (ObjectVisibility::storedRangeVisible; trilinear values lie in that
//   range), which skips every later sample in it without any reconstruction. This resolves
//   transparent cells inside the octree's visible leaves.
//
// Cells are indexed by the virtual floor index of the sample (I in [c0 - 1, c0 + B - 1]): the
// clamped cell 0 of the grid holds samples of floor -1 and 0, whose corners differ.
#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/render/accel/visibility.h"
#include "vobj/render/kernels/shading.h"
#include "vobj/render/renderers/render_stats.h"

namespace vobj::render::detail {

using v4f = float __attribute__((vector_size(16)));

[[gnu::always_inline]] inline v4f lerp4(v4f a, v4f b, float f) {
  return a + (b - a) * f;
}

struct BrickCache {
  enum : std::uint8_t { Unknown = 0, Invisible = 1, Visible = 2 };
  enum : std::uint8_t { NoCorner = 0, ValueOnly = 1, FullCorner = 2 };
  // Largest brick the cache serves: (B + 2)^3 records of 16 bytes (629 KB at B = 32) per thread.
  static constexpr int maxBrickSize = 32;

  int B = 0;
  int ce = 0, cs2 = 0;  // corner extent per axis (B + 2) and its square
  int le = 0, ls2 = 0;  // cell extent per axis (B + 1) and its square
  glm::ivec3 origin{0};  // virtual index of local corner / cell 0: the brick's first cell - 1
  std::vector<v4f> corner;
  std::vector<std::uint8_t> cornerState, cellState;
  std::uint64_t cellsClassified = 0, cornersComputed = 0;

  void begin(const glm::ivec3& brick, int brickShift) {
    const int b = 1 << brickShift;
    if (b != B) {
      B = b;
      ce = B + 2;
      cs2 = ce * ce;
      le = B + 1;
      ls2 = le * le;
      corner.resize(std::size_t(ce) * std::size_t(cs2));
      cornerState.resize(corner.size());
      cellState.resize(std::size_t(le) * std::size_t(ls2));
    }
    origin = (brick << brickShift) - 1;
    std::fill(cornerState.begin(), cornerState.end(), std::uint8_t(NoCorner));
    std::fill(cellState.begin(), cellState.end(), std::uint8_t(Unknown));
  }

  // Local cell of virtual floor index fi; false when outside this brick's cache (never for a
  // sample whose clamped cell lies in the brick and whose position lies in the voxel box).
  [[gnu::always_inline]] bool local(const glm::ivec3& fi, glm::ivec3& l) const {
    l = fi - origin;
    return unsigned(l.x) <= unsigned(B) && unsigned(l.y) <= unsigned(B) && unsigned(l.z) <= unsigned(B);
  }
  [[gnu::always_inline]] std::size_t cellIndex(const glm::ivec3& l) const {
    return std::size_t(l.x) + std::size_t(le) * std::size_t(l.y) + std::size_t(ls2) * std::size_t(l.z);
  }
  [[gnu::always_inline]] std::size_t cornerIndex(const glm::ivec3& l) const {
    return std::size_t(l.x) + std::size_t(ce) * std::size_t(l.y) + std::size_t(cs2) * std::size_t(l.z);
  }

  // Classifies the cell at local index l (state Unknown): its eight corner values, then the
  // range test (only when skipInvisible); visible cells get their corners' differences too.
  template <class Accessor>
  std::uint8_t classify(const Accessor& a, const ObjectVisibility& vis, const glm::ivec3& l, std::size_t ci,
                        bool skipInvisible) {
    ++cellsClassified;
    const std::size_t c0 = cornerIndex(l);
    const std::size_t offs[8] = {0,
                                 1,
                                 std::size_t(ce),
                                 std::size_t(ce) + 1,
                                 std::size_t(cs2),
                                 std::size_t(cs2) + 1,
                                 std::size_t(cs2 + ce),
                                 std::size_t(cs2 + ce) + 1};
    const Addr<Accessor> ad{a};
    const glm::ivec3 n = a.dims();
    float lo = 0.0f, hi = 0.0f;
    bool nan = false;
    for (int c = 0; c < 8; ++c) {
      const std::size_t idx = c0 + offs[c];
      const glm::ivec3 v = origin + l + glm::ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1);
      if (cornerState[idx] == NoCorner) {
        corner[idx] = v4f{ad.at(ad.x(clampTo(v.x, n.x)), ad.y(clampTo(v.y, n.y)), ad.z(clampTo(v.z, n.z))), 0.0f,
                          0.0f, 0.0f};
        cornerState[idx] = ValueOnly;
      }
      const float x = corner[idx][0];
      nan |= x != x;
      lo = c == 0 ? x : std::min(lo, x);
      hi = c == 0 ? x : std::max(hi, x);
    }
    if (skipInvisible && !nan && !vis.storedRangeVisible(lo, hi)) return cellState[ci] = Invisible;
    for (int c = 0; c < 8; ++c) {
      const std::size_t idx = c0 + offs[c];
      if (cornerState[idx] == FullCorner) continue;
      const glm::ivec3 v = origin + l + glm::ivec3(c & 1, (c >> 1) & 1, (c >> 2) & 1);
      const std::size_t x0 = ad.x(clampTo(v.x, n.x)), y0 = ad.y(clampTo(v.y, n.y)), z0 = ad.z(clampTo(v.z, n.z));
      const float dx = ad.at(ad.x(clampTo(v.x + 1, n.x)), y0, z0) - ad.at(ad.x(clampTo(v.x - 1, n.x)), y0, z0);
      const float dy = ad.at(x0, ad.y(clampTo(v.y + 1, n.y)), z0) - ad.at(x0, ad.y(clampTo(v.y - 1, n.y)), z0);
      const float dz = ad.at(x0, y0, ad.z(clampTo(v.z + 1, n.z))) - ad.at(x0, y0, ad.z(clampTo(v.z - 1, n.z)));
      corner[idx][1] = dx;
      corner[idx][2] = dy;
      corner[idx][3] = dz;
      cornerState[idx] = FullCorner;
      ++cornersComputed;
    }
    return cellState[ci] = Visible;
  }

  // Trilinear (value, Dx, Dy, Dz) of the cell at local index l with fractions f: the order of
  // detail::value() and detail::gradient().
  [[gnu::always_inline]] v4f interpolate(const glm::ivec3& l, const glm::vec3& f) const {
    const v4f* c = corner.data() + cornerIndex(l);
    const std::size_t y = std::size_t(ce), z = std::size_t(cs2);
    const v4f c00 = lerp4(c[0], c[1], f.x), c10 = lerp4(c[y], c[y + 1], f.x);
    const v4f c01 = lerp4(c[z], c[z + 1], f.x), c11 = lerp4(c[z + y], c[z + y + 1], f.x);
    return lerp4(lerp4(c00, c10, f.y), lerp4(c01, c11, f.y), f.z);
  }

  static int clampTo(int v, int n) { return std::clamp(v, 0, n - 1); }
};

}  // namespace vobj::render::detail
