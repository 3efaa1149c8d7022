#include "vobj/registration/evaluation.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>

namespace vobj::registration {

Volume withMovedGeometry(const Volume& v, const dmat4& worldMotion, const std::string& frameUid) {
  Volume m = v;
  m.setWorldFromVoxel(worldMotion * v.worldFromVoxel());
  m.metadata.frameOfReferenceUid = frameUid;
  return m;
}

dmat4 rigidMotion(const dvec3& axis, double degrees, const dvec3& centre, const dvec3& shift) {
  return translation(shift) * translation(centre) * rotation(axis, degrees) * translation(-centre);
}

Tre targetRegistrationError(const Volume& moving, double threshold, const dmat4& estimate, const dmat4& truth) {
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<std::int64_t> pick(0, moving.voxelCount() - 1);
  const glm::ivec3 n = moving.dims();
  Tre t;
  double sum = 0.0;
  // Bounded attempts: a body of a handful of voxels gives a short (or empty) list, not a hang.
  for (int attempt = 0; attempt < 4000000 && t.points < 20000; ++attempt) {
    const std::int64_t idx = pick(rng);
    const int i = int(idx % n.x), j = int((idx / n.x) % n.y), k = int(idx / (std::int64_t(n.x) * n.y));
    if (!(moving.value(i, j, k) > threshold)) continue;
    const dvec3 p = moving.worldPosition(dvec3(i, j, k));
    const double d = glm::length(transformPoint(estimate, p) - transformPoint(truth, p));
    sum += d * d;
    t.max = std::max(t.max, d);
    ++t.points;
  }
  t.rms = t.points ? std::sqrt(sum / double(t.points)) : std::numeric_limits<double>::infinity();
  return t;
}

}  // namespace vobj::registration
