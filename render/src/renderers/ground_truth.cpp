#include "vobj/render/renderers/ground_truth.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

#include "vobj/core/affine.h"
#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/render/scene/validate.h"

namespace vobj::render {

namespace {

using dvec4 = glm::dvec4;
using dmat3 = glm::dmat3;

// Transfer function in double: exactly the piecewise-linear function of TransferFunction.
struct ExactTransfer {
  std::vector<double> value;
  std::vector<dvec4> rgba;  // rgb, alpha (uncorrected)
  explicit ExactTransfer(const TransferFunction& tf) {
    for (const TransferPoint& p : tf.points()) {
      value.push_back(p.value);
      rgba.emplace_back(p.rgb.r, p.rgb.g, p.rgb.b, p.alpha);
    }
  }
  dvec4 operator()(double v) const {
    if (value.empty()) return dvec4(0.0);
    if (!(v > value.front())) return rgba.front();  // NaN classifies as the first point, as the table does
    if (!(v < value.back())) return rgba.back();
    const std::size_t i = std::size_t(std::upper_bound(value.begin(), value.end(), v) - value.begin());
    const double span = value[i] - value[i - 1];
    const double f = span > 0.0 ? (v - value[i - 1]) / span : 1.0;
    return rgba[i - 1] + (rgba[i] - rgba[i - 1]) * f;
  }
};

struct ExactRegion {
  ExactTransfer transfer;
  Material material;
};

struct ExactObject {
  const Volume* volume = nullptr;
  const Volume* labels = nullptr;
  glm::ivec3 dims{0};
  dmat4 voxelFromWorld{1.0};
  dmat3 gradientToWorld{1.0};
  double slope = 1.0, intercept = 0.0;
  bool shading = true;
  std::vector<glm::dvec4> voxelClipPlanes;  // dot(n, p) <= d
  std::vector<ExactRegion> regions;         // [0]: the object's own transfer function
  std::vector<int> regionOfLabel;

  double stored(int i, int j, int k) const {
    i = std::clamp(i, 0, dims.x - 1);
    j = std::clamp(j, 0, dims.y - 1);
    k = std::clamp(k, 0, dims.z - 1);
    return volume->storedValue(std::size_t(i) + std::size_t(dims.x) * (std::size_t(j) + std::size_t(dims.y) * std::size_t(k)));
  }
  // Trilinear reconstruction of the stored values, indices clamped (reconstruction.h trilinear()).
  double trilinear(const dvec3& p) const {
    const dvec3 fl = glm::floor(p);
    const dvec3 f = p - fl;
    const int i = int(fl.x), j = int(fl.y), k = int(fl.z);
    double c[2][2];
    for (int dz = 0; dz < 2; ++dz)
      for (int dy = 0; dy < 2; ++dy)
        c[dz][dy] = stored(i, j + dy, k + dz) + (stored(i + 1, j + dy, k + dz) - stored(i, j + dy, k + dz)) * f.x;
    const double c0 = c[0][0] + (c[0][1] - c[0][0]) * f.y, c1 = c[1][0] + (c[1][1] - c[1][0]) * f.y;
    return c0 + (c1 - c0) * f.z;
  }
  double value(const dvec3& p) const { return trilinear(p) * slope + intercept; }
  // World gradient of the physical value: central differences of the reconstruction one voxel
  // either side (reconstruction.h gradient()), through the inverse transpose of worldFromVoxel.
  dvec3 worldGradient(const dvec3& p) const {
    dvec3 g;
    for (int a = 0; a < 3; ++a) {
      dvec3 e(0.0);
      e[a] = 1.0;
      g[a] = 0.5 * (trilinear(p + e) - trilinear(p - e));
    }
    return gradientToWorld * (g * slope);
  }
  const ExactRegion& regionAt(const dvec3& p) const {
    if (!labels) return regions[0];
    const int l = labelAt(*labels, glm::vec3(p));
    const std::size_t i = std::size_t(l < 0 ? 0 : l);
    return regions[std::size_t(i < regionOfLabel.size() ? regionOfLabel[i] : 0)];
  }
};

struct ExactLight {
  bool headlight = true;
  dvec3 toLight{0.0, 0.0, 1.0};
  dvec3 intensity{1.0};
};

// Blinn-Phong of shading.h shadeInline(), in double.
dvec3 shade(const dvec3& rgb, const Material& m, const dvec3& g, const dvec3& toViewer,
            const std::vector<ExactLight>& lights) {
  const double len = glm::length(g);
  dvec3 c = dvec3(m.emissive) + rgb * double(m.ambient);
  if (!(len > 1e-6)) {
    for (const ExactLight& l : lights) c += rgb * double(m.diffuse) * l.intensity;
    return c;
  }
  dvec3 n = g / len;
  double ndv = glm::dot(n, toViewer);
  if (ndv < 0.0) {
    n = -n;
    ndv = -ndv;
  }
  for (const ExactLight& l : lights) {
    double ndl = ndv, ndh = ndv;
    if (!l.headlight) {
      ndl = std::max(0.0, glm::dot(n, l.toLight));
      ndh = std::max(0.0, glm::dot(n, glm::normalize(l.toLight + toViewer)));
    }
    const double spec = ndh > 0.0 ? std::pow(ndh, double(m.shininess)) : 0.0;
    c += (rgb * (double(m.diffuse) * ndl) + dvec3(double(m.specular) * spec)) * l.intensity;
  }
  return c;
}

struct Frame {
  std::vector<ExactObject> objects;
  std::vector<ExactLight> lights;
  double opacityUnitMm = 1.0;
};

Frame prepare(const Scene& scene) {
  validate(scene);
  Frame f;
  f.opacityUnitMm = scene.render.opacityUnitMm;
  for (const FrameLights::L& l : FrameLights::from(scene).lights)
    f.lights.push_back({l.headlight, dvec3(l.toLight), dvec3(l.intensity)});
  for (const VObject& obj : scene.objects) {
    if (!obj.visible || !obj.source) continue;
    ExactObject o;
    o.volume = &obj.source->volume();
    o.labels = obj.source->labels();
    o.dims = o.volume->dims();
    const dmat4 worldFromVoxel = obj.worldFromVoxel();
    o.voxelFromWorld = invertAffine(worldFromVoxel, "worldFromVoxel");
    o.gradientToWorld = normalMatrix(worldFromVoxel);
    o.slope = o.volume->rescaleSlope;
    o.intercept = o.volume->rescaleIntercept;
    o.shading = obj.shading;
    const dmat4& objectFromVoxel = o.volume->worldFromVoxel();
    const dmat3 a(objectFromVoxel);
    const dvec3 b(objectFromVoxel[3]);
    for (const ClipPlane& cp : obj.clipPlanes)
      o.voxelClipPlanes.emplace_back(glm::transpose(a) * cp.normal, cp.offset - glm::dot(cp.normal, b));
    bool transparent = obj.transfer.fullyTransparent();
    o.regions.push_back({ExactTransfer(obj.transfer), obj.material});
    int maxLabel = -1;
    for (const Region& r : obj.regions) maxLabel = std::max(maxLabel, r.label);
    o.regionOfLabel.assign(std::size_t(maxLabel + 1), 0);
    for (const Region& r : obj.regions) {
      o.regionOfLabel[std::size_t(r.label)] = int(o.regions.size());
      o.regions.push_back({ExactTransfer(r.transfer), r.material});
      transparent = transparent && r.transfer.fullyTransparent();
    }
    if (!transparent) f.objects.push_back(std::move(o));
  }
  return f;
}

// Where a ray is inside an object: [t0, t1] in millimetres along the ray (t >= 0), exactly.
struct Interval {
  double t0 = 0.0, t1 = -1.0;
  bool empty() const { return !(t1 > t0); }
};
Interval intersect(const ExactObject& o, const dvec3& origin, const dvec3& dir) {
  Interval r{0.0, std::numeric_limits<double>::infinity()};
  for (int a = 0; a < 3; ++a) {
    const double lo = -0.5, hi = double(o.dims[a]) - 0.5;
    if (dir[a] == 0.0) {
      if (origin[a] < lo || origin[a] > hi) return {};
      continue;
    }
    double ta = (lo - origin[a]) / dir[a], tb = (hi - origin[a]) / dir[a];
    if (ta > tb) std::swap(ta, tb);
    r.t0 = std::max(r.t0, ta);
    r.t1 = std::min(r.t1, tb);
  }
  for (const glm::dvec4& plane : o.voxelClipPlanes) {
    const dvec3 n(plane);
    const double dn = glm::dot(n, dir), on = glm::dot(n, origin) - plane.w;
    if (dn == 0.0) {
      if (on > 0.0) return {};
      continue;
    }
    const double t = -on / dn;
    if (dn > 0.0)
      r.t1 = std::min(r.t1, t);
    else
      r.t0 = std::max(r.t0, t);
  }
  return r;
}

// The value along the ray inside one cell is a cubic in t (a product of three linear fractions):
// its coefficients from four evaluations, in s = (t - a) / (b - a) on [0, 1].
struct Cubic {
  double c0, c1, c2, c3;
  double operator()(double s) const { return ((c3 * s + c2) * s + c1) * s + c0; }
};
Cubic fitCubic(double v0, double v1, double v2, double v3) {  // at s = 0, 1/3, 2/3, 1
  // Newton divided differences on the equally spaced nodes, expanded.
  const double d1 = v1 - v0, d2 = v2 - 2.0 * v1 + v0, d3 = v3 - 3.0 * v2 + 3.0 * v1 - v0;
  // p(s) = v0 + 3 d1 s + (9/2) d2 s (s - 1/3) + (9/2) d3 s (s - 1/3) (s - 2/3)
  Cubic c;
  c.c0 = v0;
  c.c1 = 3.0 * d1 - 1.5 * d2 + d3;
  c.c2 = 4.5 * d2 - 4.5 * d3;
  c.c3 = 4.5 * d3;
  return c;
}

// Where a ray piece crosses the breakpoints of the transfer function of its region (t values).
void breakpointCrossings(const ExactObject& o, const dvec3& origin, const dvec3& dir, double a, double b,
                         std::vector<double>& out) {
  const dvec3 mid = origin + dir * (0.5 * (a + b));
  const ExactTransfer& tf = o.regionAt(mid).transfer;
  if (tf.value.size() < 1) return;
  const auto v = [&](double s) { return o.value(origin + dir * (a + (b - a) * s)); };
  const Cubic c = fitCubic(v(0.0), v(1.0 / 3.0), v(2.0 / 3.0), v(1.0));
  // Monotone pieces: split at the extrema (roots of 3 c3 s^2 + 2 c2 s + c1).
  std::vector<double> knots = {0.0, 1.0};
  const double qa = 3.0 * c.c3, qb = 2.0 * c.c2, qc = c.c1;
  if (std::abs(qa) > 1e-300) {
    const double disc = qb * qb - 4.0 * qa * qc;
    if (disc > 0.0) {
      const double r = std::sqrt(disc);
      for (const double s : {(-qb - r) / (2.0 * qa), (-qb + r) / (2.0 * qa)})
        if (s > 0.0 && s < 1.0) knots.push_back(s);
    }
  } else if (std::abs(qb) > 1e-300) {
    const double s = -qc / qb;
    if (s > 0.0 && s < 1.0) knots.push_back(s);
  }
  std::sort(knots.begin(), knots.end());
  for (std::size_t k = 0; k + 1 < knots.size(); ++k) {
    const double s0 = knots[k], s1 = knots[k + 1];
    const double f0 = c(s0), f1 = c(s1);
    for (const double bp : tf.value) {
      if (!((f0 - bp) * (f1 - bp) < 0.0)) continue;
      double lo = s0, hi = s1;
      const bool rising = f1 > f0;
      for (int it = 0; it < 60; ++it) {
        const double m = 0.5 * (lo + hi);
        ((c(m) < bp) == rising ? lo : hi) = m;
      }
      out.push_back(a + (b - a) * 0.5 * (lo + hi));
    }
  }
}

// Every t in (t0, t1) where an object's integrand may not be smooth: cell faces (integer voxel
// coordinates), label boundaries (half-integers), and transfer-function breakpoint crossings.
void objectBreaks(const ExactObject& o, const dvec3& origin, const dvec3& dir, const Interval& iv,
                  std::vector<double>& out) {
  std::vector<double> faces = {iv.t0, iv.t1};
  for (int a = 0; a < 3; ++a) {
    if (dir[a] == 0.0) continue;
    const double x0 = origin[a] + dir[a] * iv.t0, x1 = origin[a] + dir[a] * iv.t1;
    const double lo = std::min(x0, x1), hi = std::max(x0, x1);
    const double stepPer = o.labels ? 0.5 : 1.0;
    for (double x = std::ceil(lo / stepPer) * stepPer; x < hi; x += stepPer) {
      const double t = (x - origin[a]) / dir[a];
      if (t > iv.t0 && t < iv.t1) faces.push_back(t);
    }
  }
  std::sort(faces.begin(), faces.end());
  out.insert(out.end(), faces.begin(), faces.end());
  for (std::size_t i = 0; i + 1 < faces.size(); ++i)
    if (faces[i + 1] > faces[i]) breakpointCrossings(o, origin, dir, faces[i], faces[i + 1], out);
}

struct RayObject {
  const ExactObject* object;
  dvec3 origin, dir;  // voxel space, per world millimetre
  Interval interval;
};

// Extinction and emission (sigma, sigma * shaded rgb) of every object at t.
struct Medium {
  double sigma = 0.0;
  dvec3 emission{0.0};
};
Medium medium(const Frame& f, const std::vector<RayObject>& objs, double t, const dvec3& toViewer) {
  Medium m;
  for (const RayObject& r : objs) {
    if (t < r.interval.t0 || t > r.interval.t1) continue;
    const ExactObject& o = *r.object;
    const dvec3 p = r.origin + r.dir * t;
    const ExactRegion& region = o.regionAt(p);
    const dvec4 c = region.transfer(o.value(p));
    if (!(c.a > 0.0)) continue;
    // alpha 1 is opaque: an extinction whose 1 mm transmits 2^-50 (exp of -sigma underflows
    // gracefully, and the integrand stays finite).
    const double alpha = std::min(c.a, 1.0 - std::ldexp(1.0, -50));
    const double sigma = -std::log1p(-alpha) / f.opacityUnitMm;
    dvec3 rgb(c);
    if (o.shading) rgb = shade(rgb, region.material, o.worldGradient(p), toViewer, f.lights);
    m.sigma += sigma;
    m.emission += sigma * rgb;
  }
  return m;
}

// One piece's contribution: premultiplied colour gathered from its front and its transmittance.
struct Piece {
  dvec3 colour{0.0};
  double transmittance = 1.0;
};
Piece combine(const Piece& front, const Piece& back) {
  return {front.colour + front.transmittance * back.colour, front.transmittance * back.transmittance};
}

// Three-point Gauss-Legendre on [a, b]: the extinction interpolated by the quadratic through the
// nodes gives the transmittance from a to each node; the colour integral is the quadrature of
// transmittance times emission.
Piece estimate(const Frame& f, const std::vector<RayObject>& objs, double a, double b, const dvec3& toViewer,
               GroundTruthStats& st) {
  static const double x[3] = {-std::sqrt(0.6), 0.0, std::sqrt(0.6)};
  static const double w[3] = {5.0 / 9.0, 8.0 / 9.0, 5.0 / 9.0};
  const double h = 0.5 * (b - a), m = 0.5 * (a + b);
  Medium md[3];
  for (int i = 0; i < 3; ++i) md[i] = medium(f, objs, m + h * x[i], toViewer);
  st.evaluations += 3;
  // Quadratic q(u) = q0 + q1 u + q2 u^2 through (x_i, sigma_i), u in [-1, 1].
  const double s0 = md[0].sigma, s1 = md[1].sigma, s2 = md[2].sigma;
  const double q0 = s1, q1 = (s2 - s0) / (2.0 * x[2]), q2 = (s0 + s2 - 2.0 * s1) / (2.0 * x[2] * x[2]);
  const auto depthTo = [&](double u) {  // integral of sigma from a (u = -1) to u, in mm
    const auto prim = [&](double v) { return q0 * v + q1 * v * v / 2.0 + q2 * v * v * v / 3.0; };
    return h * (prim(u) - prim(-1.0));
  };
  Piece p;
  for (int i = 0; i < 3; ++i) p.colour += h * w[i] * std::exp(-depthTo(x[i])) * md[i].emission;
  p.transmittance = std::exp(-depthTo(1.0));
  return p;
}

double difference(const Piece& a, const Piece& b) {
  const dvec3 d = glm::abs(a.colour - b.colour);
  return std::max({d.x, d.y, d.z, std::abs(a.transmittance - b.transmittance)});
}

Piece adaptive(const Frame& f, const std::vector<RayObject>& objs, double a, double b, const Piece& whole,
               const dvec3& toViewer, double tolerance, int depth, GroundTruthStats& st) {
  const double m = 0.5 * (a + b);
  const Piece front = estimate(f, objs, a, m, toViewer, st), back = estimate(f, objs, m, b, toViewer, st);
  const Piece split = combine(front, back);
  if (depth <= 0 || difference(whole, split) <= tolerance) return split;
  return combine(adaptive(f, objs, a, m, front, toViewer, 0.5 * tolerance, depth - 1, st),
                 adaptive(f, objs, m, b, back, toViewer, 0.5 * tolerance, depth - 1, st));
}

dvec4 integrate(const Frame& f, const Ray& ray, const GroundTruthSettings& gs, GroundTruthStats& st) {
  std::vector<RayObject> objs;
  std::vector<double> breaks;
  for (const ExactObject& o : f.objects) {
    RayObject r{&o, transformPoint(o.voxelFromWorld, ray.origin), transformVector(o.voxelFromWorld, ray.direction), {}};
    r.interval = intersect(o, r.origin, r.dir);
    if (r.interval.empty() || !std::isfinite(r.interval.t1)) continue;
    objectBreaks(o, r.origin, r.dir, r.interval, breaks);
    objs.push_back(r);
  }
  if (objs.empty()) return dvec4(0.0);
  std::sort(breaks.begin(), breaks.end());
  breaks.erase(std::unique(breaks.begin(), breaks.end()), breaks.end());
  const dvec3 toViewer = -ray.direction;
  const double length = breaks.back() - breaks.front();
  Piece total;
  for (std::size_t i = 0; i + 1 < breaks.size(); ++i) {
    const double a = breaks[i], b = breaks[i + 1];
    if (!(b > a)) continue;
    ++st.pieces;
    // The tolerance is shared out by length, so the whole ray meets it.
    const double tol = gs.tolerance * std::max((b - a) / length, 1e-6);
    const Piece whole = estimate(f, objs, a, b, toViewer, st);
    total = combine(total, adaptive(f, objs, a, b, whole, toViewer, tol, gs.maxDepth, st));
    if (total.transmittance < 1e-300) break;  // nothing behind can show
  }
  return dvec4(total.colour, 1.0 - total.transmittance);
}

}  // namespace

glm::dvec4 groundTruthRay(const Scene& scene, const Ray& ray, const GroundTruthSettings& settings,
                          GroundTruthStats* stats) {
  const Frame f = prepare(scene);
  GroundTruthStats st;
  const dvec4 c = integrate(f, ray, settings, st);
  if (stats) *stats = st;
  return c;
}

Image renderGroundTruth(const Scene& scene, const GroundTruthSettings& settings, GroundTruthStats* stats) {
  const Frame f = prepare(scene);
  const RenderSettings& rs = scene.render;
  const RayGenerator rays(scene.camera, rs.width, rs.height);
  Image img(rs.width, rs.height);
  std::vector<GroundTruthStats> rowStats(std::size_t(rs.height));
  parallelFor(
      0, rs.height,
      [&](std::int64_t y) {
        GroundTruthStats& st = rowStats[std::size_t(y)];
        for (int x = 0; x < rs.width; ++x)
          img.at(x, int(y)) = glm::vec4(integrate(f, rays.ray(x, int(y)), settings, st));
      },
      rs.threads, 1);
  if (stats) {
    *stats = {};
    for (const GroundTruthStats& s : rowStats) {
      stats->pieces += s.pieces;
      stats->evaluations += s.evaluations;
    }
  }
  return img;
}

}  // namespace vobj::render
