#pragma once
// Alignments that need no optimisation. Every result is fixedFromMoving: it maps the moving
// volume's patient (world) coordinates onto the fixed volume's, and is used as the moving
// object's worldFromObject. No voxel is resampled.
#include <optional>
#include <string>

#include "vobj/core/affine.h"
#include "vobj/core/volume.h"

namespace vobj::registration {

struct Alignment {
  dmat4 fixedFromMoving{1.0};
  std::string method;  // "frame-of-reference", "moments"
  std::string note;    // why this alignment holds, for the user
};

// Volumes of one Frame of Reference (same non-empty FrameOfReferenceUID, e.g. the CT and PET of
// one PET/CT acquisition) already share patient coordinates: the identity, with a note naming the
// UID. std::nullopt when either UID is empty or they differ.
std::optional<Alignment> frameOfReferenceShortcut(const Volume& fixed, const Volume& moving);

// Translation that moves the moving volume's centre of mass onto the fixed one's, with masses
// max(0, value - threshold) (e.g. threshold -500 HU keeps the body of a CT, 0 keeps any PET
// uptake). NaN voxels are ignored. Throws ArgumentError when a volume has no mass above its
// threshold. A starting point for optimising registrations, exact for pure translations of
// the same data.
Alignment momentsAlignment(const Volume& fixed, double fixedThreshold, const Volume& moving, double movingThreshold);

// World-space centre of mass with masses max(0, value - threshold); std::nullopt without mass.
std::optional<dvec3> centreOfMass(const Volume& v, double threshold);

}  // namespace vobj::registration
