// The torso phantom's anatomy (torso_phantom.h). Each part is tested in order, densest first:
// bone overlaps everything it touches, then contrast vessels, the heart, lesions and airways,
// lungs, abdominal organs and the body wall.
#include "vobj/render/phantoms/torso_phantom.h"

#include <algorithm>
#include <cmath>
#include <optional>

namespace vobj::render::synth {

namespace {

constexpr double kPi = 3.14159265358979;

inline double sq(double v) {
  return v * v;
}
inline double smoothstep(double a, double b, double x) {
  const double t = std::clamp((x - a) / (b - a), 0.0, 1.0);
  return t * t * (3 - 2 * t);
}
// Normalised ellipsoid radius, squared: < 1 inside.
inline double ell(const dvec3& p, const dvec3& c, const dvec3& r) {
  return sq((p.x - c.x) / r.x) + sq((p.y - c.y) / r.y) + sq((p.z - c.z) / r.z);
}
inline double segmentDistance(const dvec3& p, const dvec3& a, const dvec3& b) {
  const dvec3 ab = b - a;
  const double t = std::clamp(glm::dot(p - a, ab) / glm::dot(ab, ab), 0.0, 1.0);
  return glm::length(p - (a + t * ab));
}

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
    {{-85, -5, 282 + kTorsoZ0}, 9, 12.0f, 35.0f},  // right upper lung nodule
    {{78, 25, 238 + kTorsoZ0}, 7, 9.0f, 35.0f},    // left lower lung nodule
    {{-72, 18, 168 + kTorsoZ0}, 11, 8.0f, 45.0f},  // liver metastasis (hypodense on CT)
};

// Spine, ribs, sternum and pelvis (z: local height, o: the outline there).
std::optional<Tissue> bone(const dvec3& p, double z, const Outline& o) {
  // Bone first: it is the densest and overlaps everything it touches.
  // Spine: vertebral bodies 25 mm high with 6 mm discs, posterior arch, spinous process.
  {
    const double period = 31;
    const double zr = std::fmod(z + 1000 * period, period);
    const bool inBody = zr < 25;
    const double body = sq(p.x / 21) + sq((p.y - 72) / 17);
    if (body < 1) {
      if (!inBody) return Tissue{kTorsoSoftTissue, 85, 0.8f};  // disc
      const double shell = std::sqrt(body);
      return Tissue{kTorsoBone, shell > 0.86 ? 850.0f : 260.0f, shell > 0.86 ? 0.7f : 1.6f};
    }
    const double canal = std::sqrt(sq(p.x) + sq(p.y - 101));
    if (canal < 9) return Tissue{kTorsoSoftTissue, 15, 0.3f};  // CSF
    if (zr < 22) {
      if (canal < 15 && p.y > 92) return Tissue{kTorsoBone, 650, 0.9f};
      if (sq(p.x / 5.5) + sq((p.y - 122) / 13) < 1 && zr < 18) return Tissue{kTorsoBone, 650, 0.9f};
      if (sq((std::abs(p.x) - 30) / 15) + sq((p.y - 102) / 5.5) < 1 && zr > 4 && zr < 16)
        return Tissue{kTorsoBone, 600, 0.9f};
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
          if (p.y < ri.yc - 0.55 * ri.b && std::abs(p.x) < 45)
            return Tissue{kTorsoSoftTissue, 120, 0.8f};  // costal cartilage
          return Tissue{kTorsoBone, d > 3.5 ? 750.0f : 300.0f, 0.9f};
        }
      }
    }
  }
  // Sternum.
  if (z > 205 && z < 335 && sq(p.x / 16) + sq((p.y - (o.yc - o.b + 22)) / 7) < 1)
    return Tissue{kTorsoBone, 550, 0.9f};
  // Pelvis: iliac wings (shells, posterior part) and femoral heads.
  if (z < 100) {
    for (double sx : {-1.0, 1.0}) {
      const double e = std::sqrt(ell(p, {sx * 92, 45, 50 + kTorsoZ0}, {36, 42, 36}));
      if (e < 1 && e > 0.82 && p.y > 15) return Tissue{kTorsoBone, 700, 0.9f};
      if (ell(p, {sx * 92, 5, 8 + kTorsoZ0}, {22, 22, 22}) < 1) return Tissue{kTorsoBone, 450, 1.2f};
    }
  }
  return std::nullopt;
}

// Vessels with contrast (arterial phase for the aorta, portal venous for the IVC).
std::optional<Tissue> vessels(const dvec3& p) {
  const dvec3 q = p;
  auto tube = [&](dvec3 a, dvec3 b, double r) {
    a.z += kTorsoZ0;
    b.z += kTorsoZ0;
    const dvec3 lo = glm::min(a, b) - r, hi = glm::max(a, b) + r;
    if (q.x < lo.x || q.y < lo.y || q.z < lo.z || q.x > hi.x || q.y > hi.y || q.z > hi.z) return false;
    return segmentDistance(q, a, b) < r;
  };
  // Descending aorta, arch, ascending aorta, iliac arteries.
  if (tube({18, 45, 75}, {18, 45, 290}, 11.5)) return Tissue{kTorsoVessel, 320, 1.7f};
  for (int s = 0; s < 12; ++s) {
    const double t0 = 3.14159265358979 * s / 12, t1 = 3.14159265358979 * (s + 1) / 12;
    const dvec3 a(18, 12.5 + 32.5 * std::cos(t0), 290 + 32.5 * std::sin(t0));
    const dvec3 b(18, 12.5 + 32.5 * std::cos(t1), 290 + 32.5 * std::sin(t1));
    if (tube(a, b, 11.5)) return Tissue{kTorsoVessel, 320, 1.7f};
  }
  if (tube({18, -20, 245}, {18, -20, 290}, 13)) return Tissue{kTorsoVessel, 320, 1.7f};
  if (tube({18, 45, 75}, {-55, 35, 5}, 7.5) || tube({18, 45, 75}, {70, 35, 5}, 7.5))
    return Tissue{kTorsoVessel, 320, 1.7f};
  // Carotid/subclavian stubs from the arch.
  if (tube({10, 0, 315}, {20, 0, 352}, 5) || tube({28, 10, 315}, {60, 10, 352}, 5))
    return Tissue{kTorsoVessel, 320, 1.7f};
  // Inferior vena cava into the right atrium.
  if (tube({-22, 40, 70}, {-22, 25, 205}, 11)) return Tissue{kTorsoVessel, 160, 1.7f};
  // Pulmonary trunk and arteries.
  if (tube({2, -45, 250}, {0, -25, 282}, 12) || tube({0, -25, 282}, {-55, 5, 275}, 9) ||
      tube({0, -25, 282}, {55, 5, 275}, 9))
    return Tissue{kTorsoVessel, 260, 1.7f};
  // Renal arteries.
  if (tube({18, 45, 138}, {45, 56, 136}, 3.5) || tube({18, 45, 138}, {-45, 56, 136}, 3.5))
    return Tissue{kTorsoVessel, 320, 1.7f};
  return std::nullopt;
}

// Heart: the left ventricle (phase dependent, left out when lv is null), the other chambers
// filled with contrast.
std::optional<Tissue> heart(const dvec3& p, const LeftVentricle* lv) {
  const int c = lv ? lv->classify(p) : 0;
  if (c == 2) return Tissue{kTorsoHeart, 360, 1.7f};
  if (c == 1) return Tissue{kTorsoHeart, 70, 7.0f};
  const double e = ell(p, {8, -32, 228 + kTorsoZ0}, {62, 52, 56});
  if (e < 1) {
    if (e > 0.80) return Tissue{kTorsoHeart, 65, 3.0f};  // walls of the right heart and atria
    return Tissue{kTorsoHeart, 250, 1.7f};
  }
  return std::nullopt;
}

std::optional<Tissue> lesionOrAirway(const dvec3& p, double lesionSuvScale) {
  // Lesions (CT: soft-tissue nodules / hypodense metastasis).
  for (const Lesion& l : kLesions)
    if (glm::length(p - l.c) < l.r) {
      const TorsoLabel lab = l.c.x < -60 && l.c.z < 200 + kTorsoZ0 ? kTorsoLiver : kTorsoLung;
      return Tissue{lab, l.hu, float(l.suv * lesionSuvScale)};
    }
  auto tube = [&](dvec3 a, dvec3 b, double r) {
    return segmentDistance(p, a + dvec3(0, 0, kTorsoZ0), b + dvec3(0, 0, kTorsoZ0)) < r;
  };
  if (tube({0, 15, 300}, {0, 12, 360}, 9) || tube({0, 15, 300}, {-42, 12, 272}, 6.5) ||
      tube({0, 15, 300}, {42, 12, 270}, 6))
    return Tissue{kTorsoLung, -990, 0.1f};
  return std::nullopt;
}

std::optional<Tissue> lung(const dvec3& p, double z, double depth) {
  // Lungs: ellipsoids inside the rib cage, domed from below by the diaphragm.
  if (z > 175 && depth > 22) {
    for (double sx : {-1.0, 1.0}) {
      const double e = ell(p, {sx * 78, 8, 268 + kTorsoZ0}, {58, 82, 88});
      if (e < 1) {
        // Faint vessel texture from a deterministic pattern.
        const float tex = float(30 * std::sin(p.x * 0.35) * std::sin(p.y * 0.31) * std::sin(z * 0.29));
        return Tissue{kTorsoLung, -850.0f + std::max(0.0f, tex), 0.35f};
      }
    }
  }
  return std::nullopt;
}

// Abdominal organs, then the body wall and the fat inside it (depth: mm under the skin).
Tissue softTissue(const dvec3& p, double z, double depth) {
  // Abdominal organs.
  if (ell(p, {-62, 2, 172 + kTorsoZ0}, {88, 82, 58}) < 1 && p.x < 35 - 0.3 * (p.y + 80))
    return {kTorsoLiver, 105, 2.2f};
  if (ell(p, {90, 42, 178 + kTorsoZ0}, {28, 45, 45}) < 1) return {kTorsoSoftTissue, 95, 1.9f};  // spleen
  for (double sx : {-1.0, 1.0}) {
    const double e = ell(p, {sx * 66, 60, 135 + kTorsoZ0}, {27, 24, 50});
    if (e < 1) {
      if (e < 0.12) return {kTorsoKidney, 15, 25.0f};  // renal pelvis: excreted tracer
      return {kTorsoKidney, e > 0.45 ? 170.0f : 120.0f, 6.0f};
    }
  }
  if (ell(p, {0, -25, 28 + kTorsoZ0}, {45, 35, 30}) < 1) return {kTorsoSoftTissue, 8, 30.0f};  // bladder
  if (ell(p, {0, -62, 112 + kTorsoZ0}, {55, 12, 10}) < 1)
    return {kTorsoSoftTissue, -950, 0.0f};  // transverse colon gas
  if (ell(p, {-45, -40, 70 + kTorsoZ0}, {14, 14, 20}) < 1 ||
      ell(p, {50, -30, 80 + kTorsoZ0}, {12, 12, 25}) < 1)
    return {kTorsoSoftTissue, -900, 0.0f};  // bowel gas
  // Body wall: skin, subcutaneous fat, muscle; mediastinal and visceral fat inside.
  if (depth < 2) return {kTorsoSoftTissue, 20, 0.8f};
  if (depth < 16) return {kTorsoSoftTissue, -100, 0.4f};
  if (depth < 28 && z > 60) return {kTorsoSoftTissue, 45, 1.0f};  // muscle layer
  if (z > 175 && z < 340) return {kTorsoSoftTissue, -60, 0.6f};   // mediastinal fat
  return {kTorsoSoftTissue, 35, 1.0f};
}

}  // namespace

LeftVentricle LeftVentricle::atPhase(double fraction) {
  LeftVentricle lv;
  const double v = esvMl + (edvMl - esvMl) * 0.5 * (1 + std::cos(2 * kPi * fraction));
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

int LeftVentricle::classify(const dvec3& p) const {
  const dvec3 d = p - centre;
  const double a = glm::dot(d, axis);
  const double r2 = glm::dot(d, d) - a * a;
  if (r2 / sq(outerR) + sq(a / outerL) >= 1) return 0;
  // Open base: the cavity reaches the outer surface on the base side (mitral plane).
  if (r2 / sq(cavityR) + sq(a / cavityL) < 1 || (a < -0.55 * outerL && r2 < sq(cavityR * 0.8))) return 2;
  return 1;
}

Tissue torsoTissue(const dvec3& p, const LeftVentricle* lv, double lesionSuvScale) {
  const double z = p.z - kTorsoZ0;  // local
  if (z < -5 || z > 365) return {kTorsoAir, -1000, 0};
  const Outline o = outlineAt(z);
  const double rr = superRadius(p.x, p.y, o);
  if (rr >= 1) return {kTorsoAir, -1000, 0};
  const double depth = (1 - rr) * std::min(o.a, o.b);  // approximate distance under the skin, mm

  if (const auto t = bone(p, z, o)) return *t;
  if (const auto t = vessels(p)) return *t;
  if (const auto t = heart(p, lv)) return *t;
  if (const auto t = lesionOrAirway(p, lesionSuvScale)) return *t;
  if (const auto t = lung(p, z, depth)) return *t;
  return softTissue(p, z, depth);
}

Tissue withVentricle(const Tissue& withoutLv, const dvec3& p, const LeftVentricle& lv) {
  if (withoutLv.label == kTorsoBone || withoutLv.label == kTorsoVessel || withoutLv.label == kTorsoAir)
    return withoutLv;
  const int c = lv.classify(p);
  if (c == 2) return {kTorsoHeart, 360, 1.7f};
  if (c == 1) return {kTorsoHeart, 70, 7.0f};
  return withoutLv;
}

}  // namespace vobj::render::synth
