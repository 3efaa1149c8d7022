#pragma once
// Rays through pixel centres and the sampling grid every renderer shares (invariant 1 of
// DESIGN.md). Part of the per-sample code of kernels/shading.h.
#include <cstdint>

#include "vobj/core/affine.h"
#include "vobj/render/scene/scene.h"

namespace vobj::render {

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

}  // namespace vobj::render
