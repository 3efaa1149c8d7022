#pragma once
// Classification, Blinn-Phong shading, opacity correction and Eq. 1 compositing of one sample.
// With ray.h (rays and the sampling grid), prepared_object.h (per-object state and intervals) and
// reconstruction.h (values and gradients), the per-ray and per-sample code shared by every
// renderer. Renderers differ only in which samples they visit and in how voxels are addressed (the
// Accessor); what a sample contributes is defined here, once, so the segmented renderer and the
// reference agree to float round-off.
#include <algorithm>
#include <cmath>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/render/kernels/prepared_object.h"
#include "vobj/render/kernels/reconstruction.h"
#include "vobj/render/scene/scene.h"

namespace vobj::render {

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

}  // namespace vobj::render
