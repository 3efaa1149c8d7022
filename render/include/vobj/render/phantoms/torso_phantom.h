#pragma once
// The torso phantom: one analytic patient, supine and head first, in patient LPS millimetres. The
// synthetic volumes of synthetic.h (tests, benchmarks, the `torso_*` phantom sources of scene
// files) and `vobj-phantoms` (the sample DICOM studies of sample_data/) both sample it, so their
// anatomy, values and label numbers agree by construction. Everything is analytic (ellipsoids,
// tubes, superellipses): the same point gives the same tissue on every machine and thread count.
#include <cstdint>

#include "vobj/core/affine.h"

namespace vobj::render::synth {

// Labels of the torso (the values of its label volumes, e.g. ct_labels.nii.gz of vobj-phantoms).
enum TorsoLabel : int {
  kTorsoAir = 0,
  kTorsoSoftTissue = 1,  // body: skin, fat, muscle, spleen, bladder, discs
  kTorsoLung = 2,        // lungs, airways, lung nodules
  kTorsoHeart = 3,
  kTorsoLiver = 4,  // with a metastasis
  kTorsoKidney = 5,
  kTorsoVessel = 6,  // aorta, vena cava, pulmonary and renal arteries
  kTorsoBone = 7,    // spine, ribs, sternum, pelvis
};

// What the phantom holds at a point: label, CT value (HU, contrast enhanced, no noise) and FDG
// uptake (SUV).
struct Tissue {
  TorsoLabel label = kTorsoAir;
  float hu = -1000.0f;
  float suv = 0.0f;
};

// The torso spans local z 0 (pelvis) to 352 (shoulders): world z = local z + kTorsoZ0. Outside
// the box [kTorsoLo, kTorsoHi] every point is air.
inline constexpr double kTorsoZ0 = -300.0;
inline const dvec3 kTorsoLo{-190.0, -110.0, kTorsoZ0 - 5.0};
inline const dvec3 kTorsoHi{190.0, 130.0, kTorsoZ0 + 365.0};

// Left ventricle: prolate ellipsoidal cavity and myocardium around a tilted long axis. Cavity
// volume follows V(t) = ESV + (EDV - ESV) (1 + cos 2 pi t) / 2 (t = 0 end diastole); the
// myocardium keeps its volume (incompressible), so the wall thickens in systole.
struct LeftVentricle {
  dvec3 centre{35, -30, 218 + kTorsoZ0};
  dvec3 axis = glm::normalize(dvec3(0.55, -0.45, -0.70));  // base -> apex: left, anterior, inferior
  double cavityR = 25, cavityL = 53;                       // semi-axes, mm
  double outerR = 34, outerL = 60;
  static constexpr double edvMl = 4.0 / 3.0 * 3.14159265358979 * 25 * 25 * 53 / 1000.0;
  static constexpr double esvMl = 0.4 * edvMl;  // ejection fraction 60 %

  // The ventricle at `fraction` of the cardiac cycle (0: end diastole).
  static LeftVentricle atPhase(double fraction);
  // 0 outside, 1 myocardium, 2 cavity.
  int classify(const dvec3& p) const;
};

// Tissue at p (patient LPS mm). lv == nullptr leaves the left ventricle out (the still part of a
// cardiac series); withVentricle() then adds it, giving the same result as torsoTissue(p, &lv).
// lesionSuvScale scales the lesions' uptake (1: SUV 12 and 9 in the lung nodules, 8 in the liver).
Tissue torsoTissue(const dvec3& p, const LeftVentricle* lv, double lesionSuvScale = 1.0);
Tissue withVentricle(const Tissue& withoutLv, const dvec3& p, const LeftVentricle& lv);

}  // namespace vobj::render::synth
