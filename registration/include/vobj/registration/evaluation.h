#pragma once
// Known motions and target registration error: how tests and `vobj bench registration` measure a
// registration against the truth.
#include <cstddef>
#include <string>

#include "vobj/core/affine.h"
#include "vobj/core/volume.h"

namespace vobj::registration {

// A copy of `v` whose patient coordinates are moved by `worldMotion`, in a new Frame of Reference
// `frameUid`: the same anatomy now sits at worldMotion * p. The voxels are not touched, so
// registering the copy (moving) onto `v` (fixed) has the exact answer inverse(worldMotion).
Volume withMovedGeometry(const Volume& v, const dmat4& worldMotion,
                         const std::string& frameUid = "1.2.826.0.1.3680043.10.9999.1");

// Rotation of `degrees` about `axis` through `centre`, then a translation by `shift` (mm).
dmat4 rigidMotion(const dvec3& axis, double degrees, const dvec3& centre, const dvec3& shift);

struct Tre {
  double rms = 0.0;  // root mean square distance, mm
  double max = 0.0;
  std::size_t points = 0;
};

// Target registration error over the moving volume's body: distances between where `estimate` and
// `truth` (both fixedFromMoving) put moving voxel centres whose value exceeds `threshold`, over
// up to 20000 of them drawn with a fixed seed. points is 0 (and rms infinite) when no voxel exceeds it.
Tre targetRegistrationError(const Volume& moving, double threshold, const dmat4& estimate, const dmat4& truth);

}  // namespace vobj::registration
