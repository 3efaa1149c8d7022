#pragma once
// What every renderer takes from a scene for one frame, besides its objects.
#include "vobj/render/kernels/shading.h"
#include "vobj/render/renderers/render_stats.h"

namespace vobj::render::detail {

struct FrameSettings {
  FrameLights lights;
  double stepMm = 1.0;
  float earlyTermination = 1.0f;
  bool exactBoundaries = false;  // RenderSettings::exactBoundaries (exact_boundaries.h)
  bool preIntegration = false;   // RenderSettings::preIntegration (pre_integration.h)
  int width = 0, height = 0;

  static FrameSettings of(const Scene& scene) {
    FrameSettings f;
    f.lights = FrameLights::from(scene);
    f.stepMm = scene.render.stepMm;
    f.earlyTermination = scene.render.earlyTermination;
    f.exactBoundaries = scene.render.exactBoundaries;
    f.preIntegration = scene.render.preIntegration;
    f.width = scene.render.width;
    f.height = scene.render.height;
    return f;
  }
};

}  // namespace vobj::render::detail
