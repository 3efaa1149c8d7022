#pragma once
// The paper's brute-force baseline (Grimm et al. 2004, section 4): every ray marches the one
// sampling grid t_k = k * step over the union of all objects' ray intervals; at every grid point,
// every object defined there (inside its box and clip region, in scene order) is sampled,
// classified, shaded, opacity-corrected and composited with Eq. 1. Same kernels as every other
// renderer (kernels/shading.h), so a measured speed-up is the method's, not a handicap of this one.
//
// Work is split into 16x16 pixel tiles run by vobj::parallelFor; every pixel is computed by one
// thread with float accumulation, so the image is bit-identical for any thread count.
// Voxel types are resolved once per frame: a scene whose objects share one voxel type runs a loop
// instantiated for that type; a mixed scene selects the typed sampler by a std::variant switch.
#include <string>

#include "vobj/render/renderers/renderer.h"

namespace vobj::render {

class ReferenceRenderer : public Renderer {
 public:
  static constexpr int tileSize = 16;
  std::string name() const override { return "reference"; }
  // RenderStats: rays, samples (= multiSamples), samplesPerObject, earlyTerminations, phaseMs
  // {"prepare", "march"}, totalMs, counters {"tiles", "threads"}.
  Image render(const Scene& scene, RenderStats* stats = nullptr) override;
};

}  // namespace vobj::render
