#pragma once
// Maximum intensity projection of one object along one ray (Compositing::Mip, scene.h), shared by
// both renderers so they pick the same sample and give it the same contribution.
#include <cstdint>
#include <vector>

#include "vobj/render/kernels/shading.h"
#include "vobj/render/renderers/render_stats.h"

namespace vobj::render::detail {

// The object as a MIP object classifies its one sample: its regions' tables baked with the
// transfer functions' alpha uncorrected (step = opacity unit: exponent 1).
inline PreparedObject mipPrepared(const PreparedObject& p, double opacityUnitMm) {
  PreparedObject m = p;
  const VObject& obj = *p.object;
  m.regions[0].table = TransferTable(obj.transfer, opacityUnitMm, opacityUnitMm);
  for (std::size_t i = 0; i < obj.regions.size(); ++i)
    m.regions[i + 1].table = TransferTable(obj.regions[i].transfer, opacityUnitMm, opacityUnitMm);
  return m;
}

struct MipHit {
  std::int64_t k = 0;       // sample index of the maximum
  glm::vec4 contribution;   // premultiplied, as sampleObject() gives it
  bool visible = false;     // the maximum classifies to a non-zero alpha
  std::uint64_t samples = 0;  // samples scanned
};

// Scans every sample of r (intersect()'s interval: no empty-space skipping, since a transparent
// value may be the maximum that hides a visible lower one) for the largest physical value; NaN
// values are ignored, ties keep the front-most sample. `mip` is mipPrepared() of the object.
template <class Accessor>
MipHit mipScan(const PreparedObject& mip, const Accessor& acc, const ObjectRay& r, double stepMm,
               const glm::vec3& toViewer, const FrameLights& lights) {
  MipHit h;
  if (r.empty()) return h;
  float best = 0.0f;
  bool found = false;
  for (std::int64_t k = r.kFirst; k <= r.kLast; ++k) {
    const float v = trilinear(acc, samplePosition(r, k, stepMm)) * mip.rescaleSlope + mip.rescaleIntercept;
    ++h.samples;
    if (v == v && (!found || v > best)) {
      best = v;
      h.k = k;
      found = true;
    }
  }
  if (!found) return h;
  h.visible = sampleObject(mip, acc, samplePosition(r, h.k, stepMm), toViewer, lights, h.contribution);
  return h;
}

}  // namespace vobj::render::detail
