#pragma once
// Reconstruction of a source at a voxel position: trilinear values, gradients and labels, over
// any voxel layout (the Accessor).
//
// Accessor concept (linear layout: LinearAccessor below; bricked layout: render/accel/bricked_volume.h):
//   glm::ivec3 dims() const;
//   float fetch(int i, int j, int k) const;   // stored value as float, indices inside the grid
//   and optionally faster gathers with the same results.
#include <algorithm>
#include <concepts>
#include <cstdint>

#include <glm/glm.hpp>

#include "vobj/core/volume.h"

namespace vobj::render {

namespace detail {
// std::floor(x) without a libm call (the default x86-64 target has no roundss): equal to it for
// |x| < 2^31, which holds for every sampled position (they lie in the voxel box). Out of that
// range or NaN it gives what int(std::floor(x)) gave: the conversion's value, and a NaN
// fraction for NaN.
[[gnu::always_inline]] inline float floorF(float x) {
  const float t = float(int(x));
  return t > x ? t - 1.0f : t;
}
[[gnu::always_inline]] inline int floorInt(float x) {
  return int(floorF(x));
}
}  // namespace detail

// Typed view of a label volume for the per-sample path: the same result as labelAt().
struct LabelAccessor {
  const void* data = nullptr;
  VoxelType type = VoxelType::UInt8;
  glm::ivec3 dims{0};
  std::size_t strideY = 0, strideZ = 0;
  LabelAccessor() = default;
  explicit LabelAccessor(const Volume& v)
      : data(v.rawBytes().data()),
        type(v.type()),
        dims(v.dims()),
        strideY(std::size_t(v.dims().x)),
        strideZ(std::size_t(v.dims().x) * std::size_t(v.dims().y)) {}
  [[gnu::always_inline]] int at(const glm::vec3& p) const {
    const int i = std::clamp(detail::floorInt(p.x + 0.5f), 0, dims.x - 1);
    const int j = std::clamp(detail::floorInt(p.y + 0.5f), 0, dims.y - 1);
    const int k = std::clamp(detail::floorInt(p.z + 0.5f), 0, dims.z - 1);
    const std::size_t idx = std::size_t(i) + strideY * std::size_t(j) + strideZ * std::size_t(k);
    switch (type) {
      case VoxelType::UInt8:
        return static_cast<const std::uint8_t*>(data)[idx];
      case VoxelType::Int16:
        return static_cast<const std::int16_t*>(data)[idx];
      case VoxelType::UInt16:
        return static_cast<const std::uint16_t*>(data)[idx];
      case VoxelType::Float32:
        break;
    }
    return int(static_cast<const float*>(data)[idx]);
  }
};


// Reconstruction.
//
// Accessors come in two kinds. Every accessor has fetch(i, j, k); an *offset accessor* (the
// linear and the bricked layout) also exposes its storage as base()[offX(i) + offY(j) + offZ(k)],
// which lets trilinear(), gradient() and sampleObject() compute a cell's addresses once and
// gather every voxel they need from them. Both kinds run the same arithmetic (detail:: below,
// parameterised on how a voxel is addressed), so every accessor gives bit-identical values and
// gradients for the same grid.

template <class T>
struct LinearAccessor {
  const T* data = nullptr;
  glm::ivec3 dims_{0};
  std::size_t strideY = 0, strideZ = 0;
  explicit LinearAccessor(const Volume& v)
      : data(v.voxels<T>().data()),
        dims_(v.dims()),
        strideY(std::size_t(v.dims().x)),
        strideZ(std::size_t(v.dims().x) * std::size_t(v.dims().y)) {}
  glm::ivec3 dims() const { return dims_; }
  float fetch(int i, int j, int k) const {
    return float(data[std::size_t(i) + strideY * std::size_t(j) + strideZ * std::size_t(k)]);
  }
  const T* base() const { return data; }
  std::size_t offX(int i) const { return std::size_t(i); }
  std::size_t offY(int j) const { return strideY * std::size_t(j); }
  std::size_t offZ(int k) const { return strideZ * std::size_t(k); }
};

template <class A>
concept OffsetAccessor = requires(const A& a, int i) {
  a.base();
  { a.offX(i) } -> std::convertible_to<std::size_t>;
  { a.offY(i) } -> std::convertible_to<std::size_t>;
  { a.offZ(i) } -> std::convertible_to<std::size_t>;
};

namespace detail {

// One axis of a sample's cell: floor index i (limited to [-2, n + 1] so that i - 1 and i + 2 never
// overflow; clamping the limited index gives the same voxel as clamping the raw one), the
// fraction, and the clamped voxel indices i - 1 .. i + 2.
struct Axis {
  int m, a, b, c;  // clamp(i - 1), clamp(i), clamp(i + 1), clamp(i + 2) to [0, n - 1]
  float f;         // x - floor(x)
};
[[gnu::always_inline]] inline Axis axis(float x, int n) {
  const float fl = floorF(x);
  const int i = std::clamp(int(fl), -2, n + 1);
  const auto cl = [n](int v) { return std::clamp(v, 0, n - 1); };
  return {cl(i - 1), cl(i), cl(i + 1), cl(i + 2), x - fl};
}

// Voxel addressing of an accessor: offset accessors add three per-axis offsets, fetch-only
// accessors pass the indices through.
template <class A>
struct Addr {
  const A& a;
  std::size_t x(int i) const { return std::size_t(i); }
  std::size_t y(int j) const { return std::size_t(j); }
  std::size_t z(int k) const { return std::size_t(k); }
  float at(std::size_t i, std::size_t j, std::size_t k) const { return a.fetch(int(i), int(j), int(k)); }
};
template <OffsetAccessor A>
struct Addr<A> {
  const A& a;
  [[gnu::always_inline]] std::size_t x(int i) const { return a.offX(i); }
  [[gnu::always_inline]] std::size_t y(int j) const { return a.offY(j); }
  [[gnu::always_inline]] std::size_t z(int k) const { return a.offZ(k); }
  [[gnu::always_inline]] float at(std::size_t i, std::size_t j, std::size_t k) const {
    return float(a.base()[i + j + k]);
  }
};

[[gnu::always_inline]] inline float lerp(float a, float b, float f) {
  return a + (b - a) * f;
}

// The cell of voxel position p: per-axis indices and fractions, and the addresses of the cell's
// two corner planes per axis.
struct Cell {
  Axis x, y, z;
  std::size_t x0, x1, y0, y1, z0, z1;
};
template <class A>
[[gnu::always_inline]] inline Cell cell(const Addr<A>& ad, const glm::vec3& p, const glm::ivec3& n) {
  Cell c{axis(p.x, n.x), axis(p.y, n.y), axis(p.z, n.z), 0, 0, 0, 0, 0, 0};
  c.x0 = ad.x(c.x.a);
  c.x1 = ad.x(c.x.b);
  c.y0 = ad.y(c.y.a);
  c.y1 = ad.y(c.y.b);
  c.z0 = ad.z(c.z.a);
  c.z1 = ad.z(c.z.b);
  return c;
}

// Trilinear value of the cell: x first, then y, then z.
template <class A>
[[gnu::always_inline]] inline float value(const Addr<A>& ad, const Cell& c) {
  const float c000 = ad.at(c.x0, c.y0, c.z0), c100 = ad.at(c.x1, c.y0, c.z0);
  const float c010 = ad.at(c.x0, c.y1, c.z0), c110 = ad.at(c.x1, c.y1, c.z0);
  const float c001 = ad.at(c.x0, c.y0, c.z1), c101 = ad.at(c.x1, c.y0, c.z1);
  const float c011 = ad.at(c.x0, c.y1, c.z1), c111 = ad.at(c.x1, c.y1, c.z1);
  const float c00 = lerp(c000, c100, c.x.f), c10 = lerp(c010, c110, c.x.f);
  const float c01 = lerp(c001, c101, c.x.f), c11 = lerp(c011, c111, c.x.f);
  return lerp(lerp(c00, c10, c.y.f), lerp(c01, c11, c.y.f), c.z.f);
}

// Gradient of the cell: per axis, the voxel central differences D(i) = v(i + 1) - v(i - 1) at the
// cell's two corners along that axis (indices clamped), interpolated trilinearly, halved. This is
// exactly the central difference of the trilinear reconstruction one voxel either side,
// (T(p + e) - T(p - e)) / 2, with the clamped indices of the shifted samples; 32 distinct voxels.
template <class A>
[[gnu::always_inline]] inline glm::vec3 gradient(const Addr<A>& ad, const Cell& c) {
  const std::size_t xm = ad.x(c.x.m), x2 = ad.x(c.x.c);
  const std::size_t ym = ad.y(c.y.m), y2 = ad.y(c.y.c);
  const std::size_t zm = ad.z(c.z.m), z2 = ad.z(c.z.c);
  const std::size_t x0 = c.x0, x1 = c.x1, y0 = c.y0, y1 = c.y1, z0 = c.z0, z1 = c.z1;
  const float fx = c.x.f, fy = c.y.f, fz = c.z.f;
  // d/dx on the four (y, z) lines of the cell, interpolated along x, then y, then z.
  const float dx00 = lerp(ad.at(x1, y0, z0) - ad.at(xm, y0, z0), ad.at(x2, y0, z0) - ad.at(x0, y0, z0), fx);
  const float dx10 = lerp(ad.at(x1, y1, z0) - ad.at(xm, y1, z0), ad.at(x2, y1, z0) - ad.at(x0, y1, z0), fx);
  const float dx01 = lerp(ad.at(x1, y0, z1) - ad.at(xm, y0, z1), ad.at(x2, y0, z1) - ad.at(x0, y0, z1), fx);
  const float dx11 = lerp(ad.at(x1, y1, z1) - ad.at(xm, y1, z1), ad.at(x2, y1, z1) - ad.at(x0, y1, z1), fx);
  const float gx = lerp(lerp(dx00, dx10, fy), lerp(dx01, dx11, fy), fz);
  // d/dy at the cell's two y corners on the four (x, z) lines, interpolated along x, y, z.
  const float dy00 = lerp(ad.at(x0, y1, z0) - ad.at(x0, ym, z0), ad.at(x1, y1, z0) - ad.at(x1, ym, z0), fx);
  const float dy10 = lerp(ad.at(x0, y2, z0) - ad.at(x0, y0, z0), ad.at(x1, y2, z0) - ad.at(x1, y0, z0), fx);
  const float dy01 = lerp(ad.at(x0, y1, z1) - ad.at(x0, ym, z1), ad.at(x1, y1, z1) - ad.at(x1, ym, z1), fx);
  const float dy11 = lerp(ad.at(x0, y2, z1) - ad.at(x0, y0, z1), ad.at(x1, y2, z1) - ad.at(x1, y0, z1), fx);
  const float gy = lerp(lerp(dy00, dy10, fy), lerp(dy01, dy11, fy), fz);
  // d/dz likewise.
  const float dz00 = lerp(ad.at(x0, y0, z1) - ad.at(x0, y0, zm), ad.at(x1, y0, z1) - ad.at(x1, y0, zm), fx);
  const float dz10 = lerp(ad.at(x0, y1, z1) - ad.at(x0, y1, zm), ad.at(x1, y1, z1) - ad.at(x1, y1, zm), fx);
  const float dz01 = lerp(ad.at(x0, y0, z2) - ad.at(x0, y0, z0), ad.at(x1, y0, z2) - ad.at(x1, y0, z0), fx);
  const float dz11 = lerp(ad.at(x0, y1, z2) - ad.at(x0, y1, z0), ad.at(x1, y1, z2) - ad.at(x1, y1, z0), fx);
  const float gz = lerp(lerp(dz00, dz10, fy), lerp(dz01, dz11, fy), fz);
  return 0.5f * glm::vec3(gx, gy, gz);
}

}  // namespace detail

// Trilinear interpolation of stored values at voxel position p, indices clamped to the grid.
template <class Accessor>
[[gnu::always_inline]] inline float trilinear(const Accessor& a, const glm::vec3& p) {
  const detail::Addr<Accessor> ad{a};
  return detail::value(ad, detail::cell(ad, p, a.dims()));
}

// Gradient of the stored values in voxel space: central differences of the trilinear
// reconstruction one voxel either side along each axis, (T(p + e) - T(p - e)) / 2 with the shifted
// samples' indices clamped to the grid, computed as trilinearly interpolated voxel central
// differences (the same quantity) from one gather of the 32 voxels around p's cell.
template <class Accessor>
[[gnu::always_inline]] inline glm::vec3 gradient(const Accessor& a, const glm::vec3& p) {
  const detail::Addr<Accessor> ad{a};
  return detail::gradient(ad, detail::cell(ad, p, a.dims()));
}

// Label at voxel position p: nearest voxel, clamped.
int labelAt(const Volume& labels, const glm::vec3& p);

}  // namespace vobj::render
