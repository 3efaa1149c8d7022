#pragma once
// The per-ray and per-sample code shared by every renderer: ray generation, the per-object ray
// interval, the sampling grid, trilinear reconstruction, gradients, classification, Blinn-Phong
// shading, opacity correction and Eq. 1 compositing. Renderers differ only in which samples they
// visit and in how voxels are addressed (the Accessor); what a sample contributes is defined here,
// once, so the segmented renderer and the reference agree to float round-off.
//
// Accessor concept (linear layout: LinearAccessor below; bricked layout: render/bricked*.h):
//   glm::ivec3 dims() const;
//   float fetch(int i, int j, int k) const;   // stored value as float, indices inside the grid
//   and optionally faster gathers with the same results.
#include <algorithm>
#include <cmath>
#include <concepts>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/core/volume.h"
#include "vobj/render/image.h"
#include "vobj/render/pre_integration.h"
#include "vobj/render/scene.h"
#include "vobj/render/transfer_function.h"

namespace vobj::render {

// ---------------------------------------------------------------------------------------------
// Rays and the sampling grid (invariant 1): sample k of a ray sits at t_k = k * stepMm from the
// camera plane (t_0 = 0 for every ray), k >= 0. Nothing ever accumulates t += step.

struct Ray {
  dvec3 origin;     // world mm; on the camera plane
  dvec3 direction;  // unit length
};

// Ray through the centre of pixel (x, y); y = 0 is the top row. Throws GeometryError for a
// degenerate camera (position == target, up parallel to the view direction, non-finite values).
class RayGenerator {
 public:
  RayGenerator(const Camera& camera, int width, int height);
  Ray ray(int x, int y) const;
  dvec3 forward() const { return forward_; }

 private:
  Camera::Projection projection_;
  dvec3 position_, forward_, right_, up_;
  double halfHeight_ = 0.0, halfWidth_ = 0.0;  // tan(fov/2) (perspective) or mm (orthographic)
  int width_, height_;
};

inline double sampleT(std::int64_t k, double stepMm) {
  return double(k) * stepMm;
}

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

// ---------------------------------------------------------------------------------------------
// Per-frame, per-object state, derived from a VObject and the render settings.

struct PreparedRegion {
  TransferTable table;
  Material material;
  // RenderSettings::preIntegration: the region's table for the frame's step (else null).
  std::shared_ptr<const PreIntegrationTable> preIntegrated;
};

struct PreparedObject {
  const VObject* object = nullptr;
  int index = 0;  // position in Scene::objects: the fixed compositing order
  const Volume* volume = nullptr;
  const Volume* labels = nullptr;
  LabelAccessor labelAccess;  // typed view of *labels (when set) for sampleObject()
  glm::ivec3 dims{0};
  dmat4 voxelFromWorld{1.0};
  glm::mat3 gradientToWorld{1.0f};  // inverse transpose of worldFromVoxel's linear part
  float rescaleSlope = 1.0f, rescaleIntercept = 0.0f;
  bool shading = true;
  // Clip planes as half-spaces dot(n, p) <= d in voxel coordinates.
  std::vector<glm::dvec4> voxelClipPlanes;
  // Region classification: regionOfLabel[label] indexes regions; labels past the end and
  // unlabelled volumes use region 0, the object's default transfer function and material.
  std::vector<PreparedRegion> regions;
  std::vector<std::uint16_t> regionOfLabel;
  bool fullyTransparent = true;  // every region's table is transparent
  // RenderSettings::preIntegration (sampleObjectPreIntegrated()): every region has its table, and
  // preIntegrationReach is how far, in voxels along any axis, a sample's front and back values
  // lie from the sample (half a step through voxelFromWorld).
  bool preIntegrated = false;
  float preIntegrationReach = 0.0f;

  const PreparedRegion& regionAt(int label) const {
    const std::size_t l = std::size_t(label < 0 ? 0 : label);
    return regions[l < regionOfLabel.size() ? regionOfLabel[l] : 0];
  }
};

// Prepares every visible object of a scene that passed validate() (validate.h; the renderers
// call it), in scene order. Throws GeometryError when an object's worldFromVoxel (its transform
// times its source's grid) is singular, naming the object.
std::vector<PreparedObject> prepareObjects(const Scene& scene);

// The segment of a ray where an object is defined: inside the voxel box [-0.5, n - 0.5]^3 and
// inside every clip plane, in voxel coordinates, as the sample index range [kFirst, kLast]
// (empty when kFirst > kLast). Both renderers use exactly this to decide where an object exists.
struct ObjectRay {
  glm::vec3 origin;     // ray origin in voxel coordinates
  glm::vec3 direction;  // voxel-space displacement per world millimetre along the ray
  std::int64_t kFirst = 1, kLast = 0;
  bool empty() const { return kFirst > kLast; }
};
ObjectRay intersect(const PreparedObject& obj, const Ray& ray, double stepMm);

// Voxel-space position of sample k: the only formula for it.
inline glm::vec3 samplePosition(const ObjectRay& r, std::int64_t k, double stepMm) {
  return r.origin + r.direction * float(sampleT(k, stepMm));
}

// ---------------------------------------------------------------------------------------------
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

// ---------------------------------------------------------------------------------------------
// Shading and compositing.

// Lights of a frame, resolved to world directions towards the light.
struct FrameLights {
  struct L {
    bool headlight = false;
    glm::vec3 toLight{0.0f, 0.0f, 1.0f};
    glm::vec3 intensity{1.0f};
  };
  std::vector<L> lights;
  static FrameLights from(const Scene& scene);
};

// Blinn-Phong, two-sided: the normal is the normalised world gradient flipped to face the viewer.
// A zero gradient shades as fully lit diffuse with no specular highlight.
glm::vec3 shade(const glm::vec3& rgb, const Material& m, const glm::vec3& worldGradient,
                const glm::vec3& toViewer, const FrameLights& lights);

namespace detail {

// x^s for x in (0, 1]: integer exponents up to 1024 by repeated squaring (within a few float ulps
// of std::pow, about 2e-6 relative for s = 32; results below 1e-36 return 0 instead of crawling
// through denormals), anything else by std::pow.
[[gnu::always_inline]] inline float specularPower(float x, float s) {
  if (!(s >= 0.0f && s <= 1024.0f) || s != float(int(s))) [[unlikely]]
    return std::pow(x, s);
  unsigned e = unsigned(s);
  float r = 1.0f, b = x;
  while (true) {
    if (e & 1u) r *= b;
    e >>= 1u;
    if (e == 0u) return r;
    if (b < 1e-18f) return 0.0f;  // b^2 < 1e-36 and the result is at most that
    b *= b;
  }
}

// shade()'s body, inlined into sampleObject().
[[gnu::always_inline]] inline glm::vec3 shadeInline(const glm::vec3& rgb, const Material& m,
                                                    const glm::vec3& g, const glm::vec3& toViewer,
                                                    const FrameLights& lights) {
  const float len = glm::length(g);
  glm::vec3 c = m.emissive + rgb * m.ambient;
  if (!(len > 1e-6f)) [[unlikely]] {  // flat region: no orientation to shade
    for (const auto& l : lights.lights) c += rgb * m.diffuse * l.intensity;
    return c;
  }
  // One division for the normal; a headlight's half vector normalize(2 * toViewer) is toViewer
  // (a unit vector) up to rounding, so its N.L and N.H are the N.V the two-sided flip computes.
  glm::vec3 n = g * (1.0f / len);
  float ndv = glm::dot(n, toViewer);
  if (ndv < 0.0f) {
    n = -n;
    ndv = -ndv;
  }
  ndv = std::max(0.0f, ndv);  // NaN (non-finite gradient) -> 0, as std::max(0, N.L) did
  for (const auto& l : lights.lights) {
    float ndl = ndv, ndh = ndv;
    if (!l.headlight) {
      ndl = std::max(0.0f, glm::dot(n, l.toLight));
      ndh = std::max(0.0f, glm::dot(n, glm::normalize(l.toLight + toViewer)));
    }
    const float spec = ndh > 0.0f ? specularPower(ndh, m.shininess) : 0.0f;
    c += (rgb * (m.diffuse * ndl) + glm::vec3(m.specular * spec)) * l.intensity;
  }
  return c;
}

}  // namespace detail

// Shading of one classified sample: c is the region's colour and step-corrected opacity
// (a transfer or a pre-integration table's), `halfGradient()` the voxel-space gradient at p (as
// detail::gradient() returns it), called only when the sample is visible.
template <class GradientFn>
[[gnu::always_inline]] inline bool shadeClassified(const PreparedObject& o, const PreparedRegion& region,
                                                   const glm::vec4& c, GradientFn&& halfGradient,
                                                   const glm::vec3& toViewer, const FrameLights& lights,
                                                   glm::vec4& out) {
  if (!(c.a > 0.0f)) [[likely]]
    return false;
  glm::vec3 rgb(c);
  if (o.shading) {
    const glm::vec3 g = o.gradientToWorld * (halfGradient() * o.rescaleSlope);
    rgb = detail::shadeInline(rgb, region.material, g, toViewer, lights);
  }
  out = glm::vec4(rgb * c.a, c.a);
  return true;
}

// Classification, shading and opacity correction of one reconstructed sample: `stored` is the
// trilinear stored value at voxel position p. Every reconstruction path (sampleObject() below,
// the segmented renderer's brick cache) ends here, so they classify and shade with one piece of code.
template <class GradientFn>
[[gnu::always_inline]] inline bool classifyShade(const PreparedObject& o, const glm::vec3& p, float stored,
                                                 GradientFn&& halfGradient, const glm::vec3& toViewer,
                                                 const FrameLights& lights, glm::vec4& out) {
  const float value = stored * o.rescaleSlope + o.rescaleIntercept;
  const PreparedRegion& region = o.labels ? o.regionAt(o.labelAccess.at(p)) : o.regions[0];
  return shadeClassified(o, region, region.table.lookup(value), halfGradient, toViewer, lights, out);
}

// Classified, shaded, opacity-corrected contribution of one object at voxel position p:
// premultiplied (rgb * alpha', alpha'). Returns false (and leaves out untouched) when alpha' == 0,
// without computing a gradient.
// Flattened: the whole per-sample path (reconstruction, table lookup, shading) is one function, for
// every renderer alike.
template <class Accessor>
[[gnu::flatten]] inline bool sampleObject(const PreparedObject& o, const Accessor& a, const glm::vec3& p,
                                          const glm::vec3& toViewer, const FrameLights& lights,
                                          glm::vec4& out) {
  // One cell lookup serves the value and, for visible samples, the gradient (same arithmetic as
  // trilinear() and gradient(), so the same results).
  const detail::Addr<Accessor> ad{a};
  const detail::Cell cell = detail::cell(ad, p, a.dims());
  return classifyShade(
      o, p, detail::value(ad, cell), [&] { return detail::gradient(ad, cell); }, toViewer, lights, out);
}

// Pre-integrated classification (RenderSettings::preIntegration, pre_integration.h). Sample k
// stands for the same step as without it, [t_k - step / 2, t_k + step / 2], and takes its colour
// and opacity from the pre-integration table of the region at p (the label at the sample) for
// the front value, the reconstruction at t_k - step / 2, and the back value, at t_k + step / 2
// (both at t = float(double(2k -/+ 1) * (step / 2)), the grid of half steps, so a sample's back
// value is bit for bit the next sample's front value). Equal front and back values take the
// transfer table's entry (exactly the post-classified sample). Shading: the table's colour, shaded
// with the gradient at p (the middle of the slab), as a post-classified sample's.
inline glm::vec3 halfStepPosition(const ObjectRay& r, std::int64_t halfIndex, double stepMm) {
  return r.origin + r.direction * float(sampleT(halfIndex, 0.5 * stepMm));
}
inline glm::vec4 classifyPreIntegrated(const TransferTable& table, const PreIntegrationTable& pre, float front,
                                       float back) {
  if (front == back) return table.lookup(front);
  return pre.lookup(front, back);
}
inline glm::vec4 classifyPreIntegrated(const PreparedRegion& region, float front, float back) {
  return classifyPreIntegrated(region.table, *region.preIntegrated, front, back);
}
template <class Accessor>
[[gnu::flatten]] inline bool sampleObjectPreIntegrated(const PreparedObject& o, const Accessor& a,
                                                       const ObjectRay& r, std::int64_t k, double stepMm,
                                                       const glm::vec3& toViewer, const FrameLights& lights,
                                                       glm::vec4& out) {
  const glm::vec3 p = samplePosition(r, k, stepMm);
  const float front = trilinear(a, halfStepPosition(r, 2 * k - 1, stepMm)) * o.rescaleSlope + o.rescaleIntercept;
  const float back = trilinear(a, halfStepPosition(r, 2 * k + 1, stepMm)) * o.rescaleSlope + o.rescaleIntercept;
  const PreparedRegion& region = o.labels ? o.regionAt(o.labelAccess.at(p)) : o.regions[0];
  return shadeClassified(
      o, region, classifyPreIntegrated(region, front, back), [&] { return gradient(a, p); }, toViewer, lights, out);
}

// Eq. 1 of the paper, front to back, premultiplied: acc += (1 - acc.a) * s.
inline void compositeOver(glm::vec4& acc, const glm::vec4& s) {
  acc += (1.0f - acc.a) * s;
}

// ---------------------------------------------------------------------------------------------
// Counters every renderer reports (`vobj render --stats`).
struct RenderStats {
  std::uint64_t rays = 0;
  std::uint64_t samples = 0;       // object samples taken (one per object per grid point visited)
  std::uint64_t monoSamples = 0;   // segmented renderer: samples in mono-object segments
  std::uint64_t multiSamples = 0;  // samples in multi-object segments (reference: all)
  std::uint64_t earlyTerminations = 0;
  std::vector<std::uint64_t> samplesPerObject;           // by scene object index
  std::vector<std::pair<std::string, double>> counters;  // renderer-specific extras
  std::vector<std::pair<std::string, double>> phaseMs;   // wall time per phase
  double totalMs = 0.0;
};

}  // namespace vobj::render
