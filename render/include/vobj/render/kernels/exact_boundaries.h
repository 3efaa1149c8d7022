#pragma once
// Exact boundaries (RenderSettings::exactBoundaries). Without them every sample stands for one
// whole step, so an object is as thick along a ray as its number of samples times the step: a
// slab's transmittance jumps with where the sample grid falls against its faces (up to one step
// of thickness). With them the first and the last sample of an object's interval [t0, t1]
// (intersect(): the voxel box and the clip planes) stand for the part of the ray from the
// boundary to half a step past the sample, and their opacity is corrected for that length, so the
// steps of an object add up to its exact thickness t1 - t0 whatever the grid:
//   sample kFirst: [t0, t_kFirst + step / 2]     sample kLast: [t_kLast - step / 2, t1]
//   the one sample of an interval with kFirst == kLast: [t0, t1]
//   every sample between: [t_k - step / 2, t_k + step / 2], one step, as without the option.
// An interval that holds no sample (thinner than a step, between two samples) is given to the
// nearer of the two samples around it, which then stands for [t0, t1]: so thin pieces, grazed
// corners and clipped slivers keep their opacity instead of vanishing with the grid. That sample
// lies outside the object by less than half a step, where values continue the edge's (clamped
// like everywhere in the half voxel outside the edge voxels). Sample positions do not move
// (invariant 1); only the end samples' opacity changes.
#include <cmath>
#include <cstdint>

#include <glm/glm.hpp>

#include "vobj/render/kernels/shading.h"
#include "vobj/render/renderers/render_stats.h"

namespace vobj::render {

// Lengths of the steps sample kFirst and sample kLast of an ObjectRay stand for, in steps.
struct BoundarySteps {
  float first = 1.0f, last = 1.0f;
  // Whether sample k is one of the two whose step is shortened (or lengthened, up to 1.5 steps).
  static bool boundary(const ObjectRay& r, std::int64_t k) { return k == r.kFirst || k == r.kLast; }
  float at(const ObjectRay& r, std::int64_t k) const { return k == r.kFirst ? first : last; }
};

// intersect() with exact boundaries: the same samples, except that an interval between two
// samples gets the nearer one; and the lengths of its first and last sample's steps (computed in
// double from the exact interval).
ObjectRay intersect(const PreparedObject& obj, const Ray& ray, double stepMm, BoundarySteps& steps);

// Corrects contribution c (premultiplied, its opacity that of one step) to a step `steps` steps
// long: alpha' = 1 - (1 - alpha)^steps, the colour scaled with the opacity. False when nothing is
// left (steps <= 0: an interval of zero length, a ray grazing a face or an edge). Both renderers
// call exactly this on exactly the boundary samples, so they agree bit for bit.
inline bool shortenStep(glm::vec4& c, float steps) {
  if (!(steps > 0.0f)) return false;
  // alpha 1: log1p(-1) = -inf, so alpha' = 1 for any positive length.
  const float a = -std::expm1(steps * std::log1p(-c.a));
  c *= a / c.a;  // c.a > 0: only visible samples get here
  c.a = a;
  return a > 0.0f;
}

}  // namespace vobj::render
