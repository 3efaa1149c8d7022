#include "vobj/registration/initial_alignment.h"

#include <cmath>

#include "vobj/core/error.h"
#include "vobj/core/parallel.h"

namespace vobj::registration {

std::optional<Alignment> frameOfReferenceShortcut(const Volume& fixed, const Volume& moving) {
  const std::string& a = fixed.metadata.frameOfReferenceUid;
  const std::string& b = moving.metadata.frameOfReferenceUid;
  if (a.empty() || b.empty() || a != b) return std::nullopt;
  return Alignment{dmat4(1.0), "frame-of-reference", "same Frame of Reference " + a + ": patient coordinates agree"};
}

std::optional<dvec3> centreOfMass(const Volume& v, double threshold) {
  const glm::ivec3 n = v.dims();
  // Per-slice sums, added in slice order: the same result for any thread count.
  std::vector<glm::dvec4> slices(std::size_t(n.z), glm::dvec4(0.0));
  parallelFor(0, n.z, [&](std::int64_t k) {
    glm::dvec4 s(0.0);
    for (int j = 0; j < n.y; ++j)
      for (int i = 0; i < n.x; ++i) {
        const double m = v.value(i, j, int(k)) - threshold;
        if (m > 0.0) s += glm::dvec4(m * i, m * j, m * double(k), m);  // NaN fails m > 0
      }
    slices[std::size_t(k)] = s;
  });
  glm::dvec4 total(0.0);
  for (const auto& s : slices) total += s;
  if (!(total.w > 0.0)) return std::nullopt;
  return transformPoint(v.worldFromVoxel(), dvec3(total) / total.w);
}

Alignment momentsAlignment(const Volume& fixed, double fixedThreshold, const Volume& moving, double movingThreshold) {
  const auto cf = centreOfMass(fixed, fixedThreshold);
  if (!cf) throw ArgumentError("fixed volume has no voxel above the threshold " + std::to_string(fixedThreshold));
  const auto cm = centreOfMass(moving, movingThreshold);
  if (!cm) throw ArgumentError("moving volume has no voxel above the threshold " + std::to_string(movingThreshold));
  const dvec3 d = *cf - *cm;
  return Alignment{translation(d), "moments",
                   "centres of mass aligned (translation " + std::to_string(d.x) + ", " + std::to_string(d.y) + ", " +
                       std::to_string(d.z) + " mm)"};
}

}  // namespace vobj::registration
