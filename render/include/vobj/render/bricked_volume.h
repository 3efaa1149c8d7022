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
// trilinear() below gathers a cell's 8 voxels from 6 table entries.
#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/core/volume.h"
#include "vobj/render/kernels.h"
#include "vobj/render/scene.h"

namespace vobj::render {

class BrickedVolume {
 public:
  // Copies `v` into bricks of brickSize^3 voxels. Throws ArgumentError unless brickSize is a power
  // of two in [2, 256].
  BrickedVolume(const Volume& v, int brickSize);

  // The bricked copy of a source's volume, built once per (source, brick size) and shared by every
  // object and frame (DataSource::derived, key "bricked/<B>").
  static const BrickedVolume& of(const DataSource& source, int brickSize);

  VoxelType type() const { return type_; }
  glm::ivec3 dims() const { return dims_; }
  int brickSize() const { return brickSize_; }
  int brickShift() const { return brickShift_; }
  glm::ivec3 bricks() const { return bricks_; }  // bricks per axis
  std::int64_t brickCount() const { return std::int64_t(bricks_.x) * bricks_.y * bricks_.z; }
  std::size_t byteSize() const { return bytes_.size(); }

  std::size_t address(int i, int j, int k) const { return offX_[std::size_t(i)] + offY_[std::size_t(j)] + offZ_[std::size_t(k)]; }
  template <class T>
  const T* data() const {
    return reinterpret_cast<const T*>(bytes_.data());
  }
  const std::size_t* offX() const { return offX_.data(); }
  const std::size_t* offY() const { return offY_.data(); }
  const std::size_t* offZ() const { return offZ_.data(); }

 private:
  VoxelType type_;
  glm::ivec3 dims_;
  int brickSize_, brickShift_;
  glm::ivec3 bricks_;
  std::vector<std::size_t> offX_, offY_, offZ_;
  std::vector<std::byte> bytes_;
};

// Accessor over a BrickedVolume: the same values as LinearAccessor<T> over the source volume.
template <class T>
struct BrickedAccessor {
  const T* data = nullptr;
  const std::size_t *ox = nullptr, *oy = nullptr, *oz = nullptr;
  glm::ivec3 dims_{0};
  explicit BrickedAccessor(const BrickedVolume& b)
      : data(b.data<T>()), ox(b.offX()), oy(b.offY()), oz(b.offZ()), dims_(b.dims()) {}
  glm::ivec3 dims() const { return dims_; }
  float fetch(int i, int j, int k) const { return float(data[ox[i] + oy[j] + oz[k]]); }
};

// Faster gather for the bricked layout, found by argument-dependent lookup from kernels.h's
// gradient() and sampleObject(). Arithmetic identical to the generic trilinear(), operation for
// operation, so results are bit-identical to LinearAccessor's; only the addressing differs.
template <class T>
[[gnu::always_inline]] inline float trilinear(const BrickedAccessor<T>& a, const glm::vec3& p) {
  const glm::ivec3 n = a.dims_;
  const glm::vec3 fl = glm::floor(p);
  const glm::vec3 f = p - fl;
  const int x0 = std::clamp(int(fl.x), 0, n.x - 1), x1 = std::clamp(int(fl.x) + 1, 0, n.x - 1);
  const int y0 = std::clamp(int(fl.y), 0, n.y - 1), y1 = std::clamp(int(fl.y) + 1, 0, n.y - 1);
  const int z0 = std::clamp(int(fl.z), 0, n.z - 1), z1 = std::clamp(int(fl.z) + 1, 0, n.z - 1);
  const std::size_t ax0 = a.ox[x0], ax1 = a.ox[x1];
  const std::size_t y0z0 = a.oy[y0] + a.oz[z0], y1z0 = a.oy[y1] + a.oz[z0];
  const std::size_t y0z1 = a.oy[y0] + a.oz[z1], y1z1 = a.oy[y1] + a.oz[z1];
  const T* d = a.data;
  const float c000 = float(d[ax0 + y0z0]), c100 = float(d[ax1 + y0z0]);
  const float c010 = float(d[ax0 + y1z0]), c110 = float(d[ax1 + y1z0]);
  const float c001 = float(d[ax0 + y0z1]), c101 = float(d[ax1 + y0z1]);
  const float c011 = float(d[ax0 + y1z1]), c111 = float(d[ax1 + y1z1]);
  const float c00 = c000 + (c100 - c000) * f.x, c10 = c010 + (c110 - c010) * f.x;
  const float c01 = c001 + (c101 - c001) * f.x, c11 = c011 + (c111 - c011) * f.x;
  const float c0 = c00 + (c10 - c00) * f.y, c1 = c01 + (c11 - c01) * f.y;
  return c0 + (c1 - c0) * f.z;
}

namespace detail {
// One axis of a trilinear lookup: clamped indices (as table offsets) and the fraction, computed
// exactly as trilinear() computes them for coordinate x.
struct AxisTap {
  std::size_t o0, o1;
  float f;
};
[[gnu::always_inline]] inline AxisTap axisTap(float x, int n, const std::size_t* off) {
  const float fl = std::floor(x);
  const int i = int(fl);
  return {off[std::clamp(i, 0, n - 1)], off[std::clamp(i + 1, 0, n - 1)], x - fl};
}
template <class T>
[[gnu::always_inline]] inline float lerp3(const T* d, const AxisTap& x, const AxisTap& y, const AxisTap& z) {
  const float c000 = float(d[x.o0 + y.o0 + z.o0]), c100 = float(d[x.o1 + y.o0 + z.o0]);
  const float c010 = float(d[x.o0 + y.o1 + z.o0]), c110 = float(d[x.o1 + y.o1 + z.o0]);
  const float c001 = float(d[x.o0 + y.o0 + z.o1]), c101 = float(d[x.o1 + y.o0 + z.o1]);
  const float c011 = float(d[x.o0 + y.o1 + z.o1]), c111 = float(d[x.o1 + y.o1 + z.o1]);
  const float c00 = c000 + (c100 - c000) * x.f, c10 = c010 + (c110 - c010) * x.f;
  const float c01 = c001 + (c101 - c001) * x.f, c11 = c011 + (c111 - c011) * x.f;
  const float c0 = c00 + (c10 - c00) * y.f, c1 = c01 + (c11 - c01) * y.f;
  return c0 + (c1 - c0) * z.f;
}
}  // namespace detail

// Faster gradient for the bricked layout: kernels.h's gradient() is six trilinear() lookups at
// p +- one voxel per axis; the axis that does not move keeps p's coordinate (p.y + 0.0f has p.y's
// floor and fraction), so the nine distinct axis taps are computed once. Same floating-point
// operations per lookup, so the result is bit-identical to gradient() over any accessor.
template <class T>
[[gnu::always_inline]] inline glm::vec3 gradient(const BrickedAccessor<T>& a, const glm::vec3& p) {
  const glm::ivec3 n = a.dims_;
  using detail::axisTap;
  const detail::AxisTap x = axisTap(p.x, n.x, a.ox), y = axisTap(p.y, n.y, a.oy), z = axisTap(p.z, n.z, a.oz);
  const detail::AxisTap xp = axisTap(p.x + 1.0f, n.x, a.ox), xm = axisTap(p.x - 1.0f, n.x, a.ox);
  const detail::AxisTap yp = axisTap(p.y + 1.0f, n.y, a.oy), ym = axisTap(p.y - 1.0f, n.y, a.oy);
  const detail::AxisTap zp = axisTap(p.z + 1.0f, n.z, a.oz), zm = axisTap(p.z - 1.0f, n.z, a.oz);
  const T* d = a.data;
  return 0.5f * glm::vec3(detail::lerp3(d, xp, y, z) - detail::lerp3(d, xm, y, z),
                          detail::lerp3(d, x, yp, z) - detail::lerp3(d, x, ym, z),
                          detail::lerp3(d, x, y, zp) - detail::lerp3(d, x, y, zm));
}

}  // namespace vobj::render
