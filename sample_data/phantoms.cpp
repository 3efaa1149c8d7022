// vobj-phantoms: writes the synthetic sample studies as real DICOM series (see README.md here):
// a contrast CT torso with its label volume, a matching FDG PET in the same Frame of Reference and
// a 10-phase ECG-gated cardiac CT. Everything is analytic (ellipsoids, tubes, superellipses) plus
// hash-based noise, so every run writes the same bytes whatever the thread count.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/core/volume.h"
#include "vobj/io/dicom_writer.h"
#include "vobj/io/nifti.h"

namespace fs = std::filesystem;
using namespace vobj;

namespace {

// ---- patient model --------------------------------------------------------------------------------
// Patient LPS mm. Supine, head first. The torso spans local z 0 (pelvis) .. 352 (shoulders);
// world z = local z + kZ0.
constexpr double kZ0 = -300.0;

enum Label : std::uint8_t {
  Background = 0,
  Body = 1,
  Lungs = 2,
  Heart = 3,
  Liver = 4,
  Kidneys = 5,
  Vessels = 6,
  Bone = 7
};

struct Tissue {
  Label label;
  float hu;
  float suv;
};

inline double sq(double v) {
  return v * v;
}
inline double smoothstep(double a, double b, double x) {
  const double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}
// Normalised ellipsoid radius: < 1 inside.
inline double ell(const dvec3& p, const dvec3& c, const dvec3& r) {
  return sq((p.x - c.x) / r.x) + sq((p.y - c.y) / r.y) + sq((p.z - c.z) / r.z);
}
inline double segmentDistance(const dvec3& p, const dvec3& a, const dvec3& b) {
  const dvec3 ab = b - a;
  const double t = std::clamp(glm::dot(p - a, ab) / glm::dot(ab, ab), 0.0, 1.0);
  return glm::length(p - (a + t * ab));
}

// Left ventricle: prolate ellipsoidal cavity and myocardium around a tilted long axis. Cavity
// volume follows V(t) = ESV + (EDV - ESV) (1 + cos 2 pi t) / 2 (t = 0 end diastole), the myocardium
// keeps its volume (incompressible), so the wall thickens in systole.
struct LeftVentricle {
  dvec3 centre{35, -30, 218 + kZ0};
  dvec3 axis = glm::normalize(dvec3(0.55, -0.45, -0.70));  // base -> apex: left, anterior, inferior
  double cavityR = 25, cavityL = 53;                       // semi-axes, mm
  double outerR = 34, outerL = 60;
  static constexpr double edvMl = 4.0 / 3.0 * 3.14159265358979 * 25 * 25 * 53 / 1000.0;
  static constexpr double esvMl = 0.4 * edvMl;  // ejection fraction 60 %

  static LeftVentricle atPhase(double fraction) {
    LeftVentricle lv;
    const double v = esvMl + (edvMl - esvMl) * 0.5 * (1 + std::cos(2 * 3.14159265358979 * fraction));
    const double s = std::cbrt(v / edvMl);
    lv.cavityR = 25 * s;
    lv.cavityL = 53 * s;
    // Myocardial volume from the end-diastolic shape; solve the wall w with outer = cavity + w
    // (long axis + 0.8 w) for the same volume.
    const double myo = 34.0 * 34.0 * (53 + 0.8 * 9) - 25.0 * 25.0 * 53;  // (4/3 pi dropped)
    double lo = 0, hi = 40;
    for (int it = 0; it < 60; ++it) {
      const double w = 0.5 * (lo + hi);
      const double m = sq(lv.cavityR + w) * (lv.cavityL + 0.8 * w) - sq(lv.cavityR) * lv.cavityL;
      (m < myo ? lo : hi) = w;
    }
    const double w = 0.5 * (lo + hi);
    lv.outerR = lv.cavityR + w;
    lv.outerL = lv.cavityL + 0.8 * w;
    return lv;
  }
  // 0 outside, 1 myocardium, 2 cavity.
  int classify(const dvec3& p) const {
    const dvec3 d = p - centre;
    const double a = glm::dot(d, axis);
    const double r2 = glm::dot(d, d) - a * a;
    if (r2 / sq(outerR) + sq(a / outerL) >= 1) return 0;
    // Open base: the cavity reaches the outer surface on the base side (mitral plane).
    if (r2 / sq(cavityR) + sq(a / cavityL) < 1 || (a < -0.55 * outerL && r2 < sq(cavityR * 0.8))) return 2;
    return 1;
  }
};

// Torso cross-section: superellipse with exponent 2.5 centred at y = 10.
struct Outline {
  double a, b, yc = 10;
};
Outline outlineAt(double z) {
  Outline o;
  o.a = 150 + 12 * smoothstep(120, 230, z) + 25 * smoothstep(315, 352, z);
  o.b = 105 + 12 * smoothstep(150, 260, z);
  return o;
}
inline double superRadius(double x, double y, const Outline& o) {  // < 1 inside; exponent 2.5
  const double u = std::abs(x) / o.a, v = std::abs(y - o.yc) / o.b;
  const double s = u * u * std::sqrt(u) + v * v * std::sqrt(v);
  return s >= 1 ? 1.0 + s : std::pow(s, 0.4);
}

struct Lesion {
  dvec3 c;
  double r;
  float suv;
  float hu;
};
const Lesion kLesions[] = {
    {{-85, -5, 282 + kZ0}, 9, 12.0f, 35.0f},  // right upper lung nodule
    {{78, 25, 238 + kZ0}, 7, 9.0f, 35.0f},    // left lower lung nodule
    {{-72, 18, 168 + kZ0}, 11, 8.0f, 45.0f},  // liver metastasis (hypodense on CT)
};

// Tissue at p. lv == nullptr leaves the left ventricle out (the static part of the cardiac series);
// withVentricle() then adds it, giving the same result as torso(p, &lv).
Tissue torso(const dvec3& p, const LeftVentricle* lv) {
  const double z = p.z - kZ0;  // local
  if (z < -5 || z > 365) return {Background, -1000, 0};
  const Outline o = outlineAt(z);
  const double rr = superRadius(p.x, p.y, o);
  if (rr >= 1) return {Background, -1000, 0};
  const double depth = (1 - rr) * std::min(o.a, o.b);  // approximate distance under the skin, mm

  // Bone first: it is the densest and overlaps everything it touches.
  // Spine: vertebral bodies 25 mm high with 6 mm discs, posterior arch, spinous process.
  {
    const double period = 31;
    const double zr = std::fmod(z + 1000 * period, period);
    const bool inBody = zr < 25;
    const double body = sq(p.x / 21) + sq((p.y - 72) / 17);
    if (body < 1) {
      if (!inBody) return {Body, 85, 0.8f};  // disc
      const double shell = std::sqrt(body);
      return {Bone, shell > 0.86 ? 850.0f : 260.0f, shell > 0.86 ? 0.7f : 1.6f};
    }
    const double canal = std::sqrt(sq(p.x) + sq(p.y - 101));
    if (canal < 9) return {Body, 15, 0.3f};  // CSF
    if (zr < 22) {
      if (canal < 15 && p.y > 92) return {Bone, 650, 0.9f};
      if (sq(p.x / 5.5) + sq((p.y - 122) / 13) < 1 && zr < 18) return {Bone, 650, 0.9f};
      if (sq((std::abs(p.x) - 30) / 15) + sq((p.y - 102) / 5.5) < 1 && zr > 4 && zr < 16)
        return {Bone, 600, 0.9f};
    }
  }
  // Ribs: 11 pairs descending anteriorly, with a cartilage gap near the sternum.
  if (z > 150 && z < 345) {
    const Outline ri{o.a - 24, o.b - 20, o.yc};
    const double r = std::sqrt(sq(p.x / ri.a) + sq((p.y - ri.yc) / ri.b));
    const double radial = std::abs(r - 1) * 0.5 * (ri.a + ri.b);
    if (radial < 6 && std::abs(p.x) > 28) {
      for (int i = 0; i < 11; ++i) {
        const double zi = 335 - 16.0 * i;
        const double zRib = zi + 0.22 * (p.y - (ri.yc + ri.b));
        const double d = std::sqrt(sq(radial) + sq(z - zRib));
        if (d < 5.5) {
          if (p.y < ri.yc - 0.55 * ri.b && std::abs(p.x) < 45) return {Body, 120, 0.8f};  // costal cartilage
          return {Bone, d > 3.5 ? 750.0f : 300.0f, 0.9f};
        }
      }
    }
  }
  // Sternum.
  if (z > 205 && z < 335 && sq(p.x / 16) + sq((p.y - (o.yc - o.b + 22)) / 7) < 1) return {Bone, 550, 0.9f};
  // Pelvis: iliac wings (shells, posterior part) and femoral heads.
  if (z < 100) {
    for (double sx : {-1.0, 1.0}) {
      const double e = std::sqrt(ell(p, {sx * 92, 45, 50 + kZ0}, {36, 42, 36}));
      if (e < 1 && e > 0.82 && p.y > 15) return {Bone, 700, 0.9f};
      if (ell(p, {sx * 92, 5, 8 + kZ0}, {22, 22, 22}) < 1) return {Bone, 450, 1.2f};
    }
  }

  // Vessels with contrast (arterial phase for the aorta, portal venous for the IVC).
  {
    const dvec3 q = p;
    auto tube = [&](dvec3 a, dvec3 b, double r) {
      a.z += kZ0;
      b.z += kZ0;
      const dvec3 lo = glm::min(a, b) - r, hi = glm::max(a, b) + r;
      if (q.x < lo.x || q.y < lo.y || q.z < lo.z || q.x > hi.x || q.y > hi.y || q.z > hi.z) return false;
      return segmentDistance(q, a, b) < r;
    };
    // Descending aorta, arch, ascending aorta, iliac arteries.
    if (tube({18, 45, 75}, {18, 45, 290}, 11.5)) return {Vessels, 320, 1.7f};
    for (int s = 0; s < 12; ++s) {
      const double t0 = 3.14159265358979 * s / 12, t1 = 3.14159265358979 * (s + 1) / 12;
      const dvec3 a(18, 12.5 + 32.5 * std::cos(t0), 290 + 32.5 * std::sin(t0));
      const dvec3 b(18, 12.5 + 32.5 * std::cos(t1), 290 + 32.5 * std::sin(t1));
      if (tube(a, b, 11.5)) return {Vessels, 320, 1.7f};
    }
    if (tube({18, -20, 245}, {18, -20, 290}, 13)) return {Vessels, 320, 1.7f};
    if (tube({18, 45, 75}, {-55, 35, 5}, 7.5) || tube({18, 45, 75}, {70, 35, 5}, 7.5))
      return {Vessels, 320, 1.7f};
    // Carotid/subclavian stubs from the arch.
    if (tube({10, 0, 315}, {20, 0, 352}, 5) || tube({28, 10, 315}, {60, 10, 352}, 5))
      return {Vessels, 320, 1.7f};
    // Inferior vena cava into the right atrium.
    if (tube({-22, 40, 70}, {-22, 25, 205}, 11)) return {Vessels, 160, 1.7f};
    // Pulmonary trunk and arteries.
    if (tube({2, -45, 250}, {0, -25, 282}, 12) || tube({0, -25, 282}, {-55, 5, 275}, 9) ||
        tube({0, -25, 282}, {55, 5, 275}, 9))
      return {Vessels, 260, 1.7f};
    // Renal arteries.
    if (tube({18, 45, 138}, {45, 56, 136}, 3.5) || tube({18, 45, 138}, {-45, 56, 136}, 3.5))
      return {Vessels, 320, 1.7f};
  }

  // Heart: the left ventricle (phase dependent), other chambers filled with contrast.
  {
    const int c = lv ? lv->classify(p) : 0;
    if (c == 2) return {Heart, 360, 1.7f};
    if (c == 1) return {Heart, 70, 7.0f};
    const double e = ell(p, {8, -32, 228 + kZ0}, {62, 52, 56});
    if (e < 1) {
      if (e > 0.80) return {Heart, 65, 3.0f};  // walls of the right heart and atria
      return {Heart, 250, 1.7f};
    }
  }
  // Lesions (CT: soft-tissue nodules / hypodense metastasis).
  for (const Lesion& l : kLesions)
    if (glm::length(p - l.c) < l.r) {
      const Label lab = l.c.x < -60 && l.c.z < 200 + kZ0 ? Liver : Lungs;
      return {lab, l.hu, l.suv};
    }
  // Airways.
  {
    auto tube = [&](dvec3 a, dvec3 b, double r) {
      return segmentDistance(p, a + dvec3(0, 0, kZ0), b + dvec3(0, 0, kZ0)) < r;
    };
    if (tube({0, 15, 300}, {0, 12, 360}, 9) || tube({0, 15, 300}, {-42, 12, 272}, 6.5) ||
        tube({0, 15, 300}, {42, 12, 270}, 6))
      return {Lungs, -990, 0.1f};
  }
  // Lungs: ellipsoids inside the rib cage, domed from below by the diaphragm.
  if (z > 175 && depth > 22) {
    for (double sx : {-1.0, 1.0}) {
      const double e = ell(p, {sx * 78, 8, 268 + kZ0}, {58, 82, 88});
      if (e < 1) {
        // Faint vessel texture from a deterministic pattern.
        const float tex = float(30 * std::sin(p.x * 0.35) * std::sin(p.y * 0.31) * std::sin(z * 0.29));
        return {Lungs, -850.0f + std::max(0.0f, tex), 0.35f};
      }
    }
  }
  // Abdominal organs.
  if (ell(p, {-62, 2, 172 + kZ0}, {88, 82, 58}) < 1 && p.x < 35 - 0.3 * (p.y + 80)) return {Liver, 105, 2.2f};
  if (ell(p, {90, 42, 178 + kZ0}, {28, 45, 45}) < 1) return {Body, 95, 1.9f};  // spleen
  for (double sx : {-1.0, 1.0}) {
    const double e = ell(p, {sx * 66, 60, 135 + kZ0}, {27, 24, 50});
    if (e < 1) {
      if (e < 0.12) return {Kidneys, 15, 25.0f};  // renal pelvis: excreted tracer
      return {Kidneys, e > 0.45 ? 170.0f : 120.0f, 6.0f};
    }
  }
  if (ell(p, {0, -25, 28 + kZ0}, {45, 35, 30}) < 1) return {Body, 8, 30.0f};     // bladder
  if (ell(p, {0, -62, 112 + kZ0}, {55, 12, 10}) < 1) return {Body, -950, 0.0f};  // transverse colon gas
  if (ell(p, {-45, -40, 70 + kZ0}, {14, 14, 20}) < 1 || ell(p, {50, -30, 80 + kZ0}, {12, 12, 25}) < 1)
    return {Body, -900, 0.0f};  // bowel gas
  // Body wall: skin, subcutaneous fat, muscle; mediastinal and visceral fat inside.
  if (depth < 2) return {Body, 20, 0.8f};
  if (depth < 16) return {Body, -100, 0.4f};
  if (depth < 28 && z > 60) return {Body, 45, 1.0f};  // muscle layer
  if (z > 175 && z < 340) return {Body, -60, 0.6f};   // mediastinal fat
  return {Body, 35, 1.0f};
}

Tissue withVentricle(const Tissue& withoutLv, const dvec3& p, const LeftVentricle& lv) {
  if (withoutLv.label == Bone || withoutLv.label == Vessels || withoutLv.label == Background)
    return withoutLv;
  const int c = lv.classify(p);
  if (c == 2) return {Heart, 360, 1.7f};
  if (c == 1) return {Heart, 70, 7.0f};
  return withoutLv;
}

// Deterministic noise: a hash of the voxel index, approximately Gaussian (sum of 4 uniforms).
inline std::uint64_t hash64(std::uint64_t x) {
  x ^= x >> 33;
  x *= 0xff51afd7ed558ccdull;
  x ^= x >> 33;
  x *= 0xc4ceb9fe1a85ec53ull;
  return x ^ (x >> 33);
}
inline double gaussNoise(std::uint64_t key) {
  const std::uint64_t h = hash64(key);
  double s = 0;
  for (int i = 0; i < 4; ++i) s += double((h >> (16 * i)) & 0xffff) / 65535.0;
  return (s - 2.0) * std::sqrt(3.0);  // unit variance
}
inline std::uint64_t voxelKey(std::uint64_t seed, int i, int j, int k) {
  return seed * 0x9e3779b97f4a7c15ull ^ (std::uint64_t(k) << 42) ^ (std::uint64_t(j) << 21) ^
         std::uint64_t(i);
}

// Axial grid centred on (cx, cy) in x/y, slices upward from zFirst.
dmat4 axialGrid(int n, double pixel, double thickness, double cx, double cy, double zFirst) {
  dmat4 m = scaling({pixel, pixel, thickness});
  m[3] = dvec4(cx - pixel * (n - 1) / 2.0, cy - pixel * (n - 1) / 2.0, zFirst, 1.0);
  return m;
}

struct Timer {
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  double seconds() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
};

// Common study parameters: CT, PET and cardiac share the study and the Frame of Reference.
io::DicomSeriesParams studyParams() {
  io::DicomSeriesParams p;
  p.uidSeed = "vobj-phantom-torso-v1";
  p.patientName = "VObjects^Torso Phantom";
  p.patientId = "VOBJ-PHANTOM-1";
  p.patientSex = "M";
  p.patientBirthDate = "19650312";
  p.patientWeightKg = 75.0;
  p.patientSizeM = 1.78;
  p.studyDate = "20240115";
  p.studyTime = "075000";
  p.studyDescription = "VObjects phantom: CT, FDG PET, cardiac CT";
  return p;
}

// PET timing: 370 MBq at 07:00:00, PET series at 08:00:00 (60 min uptake).
constexpr double kDoseBq = 370e6, kHalfLifeS = 6586.2, kUptakeS = 3600, kWeightKg = 75;
double bqmlPerSuv() {
  return kDoseBq * std::exp2(-kUptakeS / kHalfLifeS) / (kWeightKg * 1000.0);
}

void writeCt(const fs::path& out) {
  Timer timer;
  const int n = 512, nz = 110;
  const double pixel = 0.78125, thick = 3.2;
  const dmat4 m = axialGrid(n, pixel, thick, 0, 10, kZ0 + 2);
  Volume ct({n, n, nz}, VoxelType::UInt16, m);
  ct.rescaleIntercept = -1024;
  ct.metadata.modality = "CT";
  ct.metadata.seriesDescription = "Phantom CT torso, contrast";
  Volume labels({n, n, nz}, VoxelType::UInt8, m);
  const LeftVentricle lv = LeftVentricle::atPhase(0.0);
  auto hu = ct.voxels<std::uint16_t>();
  auto lab = labels.voxels<std::uint8_t>();
  parallelFor(0, nz, [&](std::int64_t k) {
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const dvec3 p = ct.worldPosition(dvec3(i, j, double(k)));
        const Tissue t = torso(p, &lv);
        const double noise = t.label == Background ? 4 : 12;
        const double v = t.hu + noise * gaussNoise(voxelKey(1, i, j, int(k)));
        const std::size_t idx = ct.index(i, j, int(k));
        hu[idx] = std::uint16_t(std::clamp(std::nearbyint(v + 1024), 0.0, 4095.0));
        lab[idx] = t.label;
      }
  });
  const double tModel = timer.seconds();
  io::DicomSeriesParams p = studyParams();
  p.modality = "CT";
  p.seriesNumber = 2;
  p.seriesTime = "075500";
  p.windowCenter = 40;
  p.windowWidth = 400;
  p.bodyPartExamined = "CHEST";
  writeDicomSeries(ct, out / "ct", p);
  labels.metadata.seriesDescription =
      "labels: 0 bg 1 body 2 lungs 3 heart 4 liver 5 kidneys 6 vessels 7 bone";
  io::writeNifti(labels, out / "ct_labels.nii.gz");
  std::printf("vobj-phantoms: CT %dx%dx%d (%.4g x %.4g x %.4g mm), labels: model %.2f s, total %.2f s\n", n,
              n, nz, pixel, pixel, thick, tModel, timer.seconds());
}

void writePet(const fs::path& out) {
  Timer timer;
  const int n = 128, nz = 88;
  const double pixel = 4.0, thick = 4.0;
  const dmat4 m = axialGrid(n, pixel, thick, 0, 10, kZ0 + 2);
  Volume pet({n, n, nz}, VoxelType::Float32, m);
  pet.metadata.modality = "PT";
  pet.metadata.seriesDescription = "Phantom FDG PET, attenuation corrected";
  const LeftVentricle lv = LeftVentricle::atPhase(0.3);  // time-averaged heart
  const double scale = bqmlPerSuv();
  auto vals = pet.voxels<float>();
  parallelFor(0, nz, [&](std::int64_t k) {
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        // 2x2x2 samples per voxel: partial volume like a real PET voxel.
        double suv = 0;
        for (int s = 0; s < 8; ++s) {
          const dvec3 d((s & 1) ? 0.25 : -0.25, (s & 2) ? 0.25 : -0.25, (s & 4) ? 0.25 : -0.25);
          suv += torso(pet.worldPosition(dvec3(i, j, double(k)) + d), &lv).suv;
        }
        suv /= 8;
        const double noisy = suv * (1 + 0.10 * gaussNoise(voxelKey(2, i, j, int(k))));
        vals[pet.index(i, j, int(k))] = float(std::max(0.0, noisy) * scale);
      }
  });
  io::DicomSeriesParams p = studyParams();
  p.modality = "PT";
  p.seriesNumber = 3;
  p.seriesTime = "080000";
  p.bodyPartExamined = "CHEST";
  p.pet = io::DicomPetParams{};
  p.pet->injectedDoseBq = kDoseBq;
  p.pet->halfLifeS = kHalfLifeS;
  p.pet->injectionTime = "070000";
  p.windowCenter = 5 * scale;
  p.windowWidth = 10 * scale;
  writeDicomSeries(pet, out / "pet", p);
  std::printf("vobj-phantoms: PET %dx%dx%d (%.4g mm), %.1f Bq/ml per SUV: %.2f s\n", n, n, nz, pixel, scale,
              timer.seconds());
}

void writeCardiac(const fs::path& out) {
  Timer timer;
  const int n = 256, nz = 48, phases = 10;
  const double pixel = 0.7, thick = 2.0, rrMs = 1000;
  const LeftVentricle ed = LeftVentricle::atPhase(0);
  const dmat4 m = axialGrid(n, pixel, thick, 10, -30, ed.centre.z - thick * (nz - 1) / 2.0);
  std::vector<Volume> series;
  for (int t = 0; t < phases; ++t) {
    Volume v({n, n, nz}, VoxelType::Int16, m);
    v.metadata.modality = "CT";
    v.metadata.seriesDescription = "Phantom cardiac CT, ECG-gated, 10 phases";
    v.metadata.timeValueMs = rrMs * t / phases;
    series.push_back(std::move(v));
  }
  // Only the left ventricle moves: the rest is modelled once.
  std::vector<Tissue> still(std::size_t(n) * n * nz);
  parallelFor(0, nz, [&](std::int64_t k) {
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        still[series[0].index(i, j, int(k))] =
            torso(series[0].worldPosition(dvec3(i, j, double(k))), nullptr);
  });
  parallelFor(0, std::int64_t(phases) * nz, [&](std::int64_t job) {
    const int t = int(job / nz), k = int(job % nz);
    const LeftVentricle lv = LeftVentricle::atPhase(double(t) / phases);
    Volume& v = series[std::size_t(t)];
    auto vals = v.voxels<std::int16_t>();
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        const dvec3 p = v.worldPosition(dvec3(i, j, k));
        const Tissue ti = withVentricle(still[v.index(i, j, k)], p, lv);
        const double noise = 15 * gaussNoise(voxelKey(3 + std::uint64_t(t), i, j, k));
        vals[v.index(i, j, k)] = std::int16_t(std::clamp(std::nearbyint(ti.hu + noise), -1024.0, 3071.0));
      }
  });
  io::DicomSeriesParams p = studyParams();
  p.modality = "CT";
  p.seriesNumber = 4;
  p.seriesTime = "075800";
  p.windowCenter = 200;
  p.windowWidth = 700;
  p.bodyPartExamined = "HEART";
  p.cardiac = io::DicomCardiacParams{60000.0 / rrMs};
  writeDicomSeries(series, out / "cardiac", p);
  std::printf(
      "vobj-phantoms: cardiac CT %dx%dx%d x %d phases (%.4g x %.4g x %.4g mm), EDV %.1f ml, ESV %.1f ml: "
      "%.2f s\n",
      n, n, nz, phases, pixel, pixel, thick, LeftVentricle::edvMl, LeftVentricle::esvMl, timer.seconds());
}

int usage() {
  std::fprintf(stderr, "usage: vobj-phantoms -o DIR [--only ct|pet|cardiac]\n");
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path out;
  std::string only;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if ((a == "-o" || a == "--output") && i + 1 < argc)
      out = argv[++i];
    else if (a == "--only" && i + 1 < argc)
      only = argv[++i];
    else if (a == "-h" || a == "--help")
      return usage(), 0;
    else
      return usage();
  }
  if (out.empty()) return usage();
  if (!only.empty() && only != "ct" && only != "pet" && only != "cardiac") return usage();
  try {
    Timer timer;
    fs::create_directories(out);
    if (only.empty() || only == "ct") writeCt(out);
    if (only.empty() || only == "pet") writePet(out);
    if (only.empty() || only == "cardiac") writeCardiac(out);
    std::printf("vobj-phantoms: wrote %s in %.2f s\n", out.string().c_str(), timer.seconds());
  } catch (const vobj::Error& e) {
    std::fprintf(stderr, "vobj-phantoms: %s: %s\n", e.kind(), e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vobj-phantoms: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
