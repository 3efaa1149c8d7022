#include "vobj/render/kernels/shading.h"

#include <cmath>

#include "vobj/core/error.h"
#include "vobj/render/kernels/exact_boundaries.h"
#include "vobj/render/scene/validate.h"

namespace vobj::render {

RayGenerator::RayGenerator(const Camera& c, int width, int height)
    : projection_(c.projection), position_(c.position), width_(width), height_(height) {
  for (const auto& [key, edge] : {std::pair{"width", width}, std::pair{"height", height}})
    if (const auto p = checkImageEdge(key, edge)) throw ArgumentError("render " + p->message);
  validate(c);  // the rule of scene files and renderers (validate.h)
  const dvec3 f = c.target - c.position;
  forward_ = f / glm::length(f);
  const dvec3 r = glm::cross(forward_, c.up);
  right_ = r / glm::length(r);
  up_ = glm::cross(right_, forward_);
  halfHeight_ = projection_ == Camera::Projection::Perspective ? std::tan(glm::radians(c.fovDegrees) * 0.5)
                                                               : c.heightMm * 0.5;
  halfWidth_ = halfHeight_ * double(width) / double(height);
}

Ray RayGenerator::ray(int x, int y) const {
  const double u = ((double(x) + 0.5) / double(width_) * 2.0 - 1.0) * halfWidth_;
  const double v = (1.0 - (double(y) + 0.5) / double(height_) * 2.0) * halfHeight_;
  if (projection_ == Camera::Projection::Perspective)
    return {position_, glm::normalize(forward_ + u * right_ + v * up_)};
  return {position_ + u * right_ + v * up_, forward_};
}

namespace {
// The pre-integration tables of every region of p, over the source's value range (cached on the
// source: one pass over its voxels, the first time) and the transfer function's points.
void preparePreIntegration(PreparedObject& p, const RenderSettings& rs) {
  const VObject& obj = *p.object;
  const auto range = obj.source->derived<std::pair<double, double>>(
      "value-range", [&] { return obj.source->volume().valueRange(); });
  const std::vector<const TransferFunction*> fns = [&] {
    std::vector<const TransferFunction*> v{&obj.transfer};
    for (const Region& r : obj.regions) v.push_back(&r.transfer);
    return v;
  }();
  for (std::size_t i = 0; i < p.regions.size(); ++i)
    p.regions[i].preIntegrated =
        PreIntegrationTable::shared(*fns[i], range.first, range.second, rs.stepMm, rs.opacityUnitMm,
                                    rs.preIntegrationSize);
  p.preIntegrated = true;
  // Half a step in voxels along each axis: the rows of voxelFromWorld's linear part, scaled.
  float reach = 0.0f;
  for (int ax = 0; ax < 3; ++ax) {
    const dvec3 row(p.voxelFromWorld[0][ax], p.voxelFromWorld[1][ax], p.voxelFromWorld[2][ax]);
    reach = std::max(reach, float(0.5 * rs.stepMm * glm::length(row)));
  }
  p.preIntegrationReach = reach;
}
}  // namespace

std::vector<PreparedObject> prepareObjects(const Scene& scene) {
  std::vector<PreparedObject> out;
  const RenderSettings& rs = scene.render;
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const VObject& obj = scene.objects[i];
    if (!obj.visible || !obj.source) continue;
    PreparedObject p;
    p.object = &obj;
    p.index = int(i);
    p.volume = &obj.source->volume();
    p.labels = obj.source->labels();
    if (p.labels) p.labelAccess = LabelAccessor(*p.labels);
    p.dims = p.volume->dims();
    const dmat4 worldFromVoxel = obj.worldFromVoxel();
    try {
      p.voxelFromWorld = invertAffine(worldFromVoxel, "worldFromVoxel");
    } catch (const GeometryError& e) {
      throw GeometryError("object '" + obj.id + "': " + e.message());
    }
    p.gradientToWorld = glm::mat3(normalMatrix(worldFromVoxel));
    p.rescaleSlope = float(p.volume->rescaleSlope);
    p.rescaleIntercept = float(p.volume->rescaleIntercept);
    p.shading = obj.shading;
    const dmat4& objectFromVoxel = p.volume->worldFromVoxel();
    const dmat3 a(objectFromVoxel);
    const dvec3 b(objectFromVoxel[3]);
    for (std::size_t c = 0; c < obj.clipPlanes.size(); ++c) {
      const ClipPlane& cp = obj.clipPlanes[c];
      const dvec3 n = glm::transpose(a) * cp.normal;
      p.voxelClipPlanes.emplace_back(n, cp.offset - glm::dot(cp.normal, b));
    }
    p.regions.push_back({TransferTable(obj.transfer, rs.stepMm, rs.opacityUnitMm), obj.material, nullptr});
    int maxLabel = -1;
    for (const Region& r : obj.regions) maxLabel = std::max(maxLabel, r.label);
    p.regionOfLabel.assign(std::size_t(maxLabel + 1), 0);
    for (const Region& r : obj.regions) {
      if (r.label < 0) throw ArgumentError("object '" + obj.id + "': negative region label");
      p.regionOfLabel[std::size_t(r.label)] = std::uint16_t(p.regions.size());
      p.regions.push_back({TransferTable(r.transfer, rs.stepMm, rs.opacityUnitMm), r.material, nullptr});
    }
    if (rs.preIntegration) preparePreIntegration(p, rs);
    p.fullyTransparent = true;
    for (const PreparedRegion& r : p.regions)
      p.fullyTransparent = p.fullyTransparent && r.table.fullyTransparent();
    out.push_back(std::move(p));
  }
  return out;
}

namespace {
ObjectRay intersectWith(const PreparedObject& obj, const Ray& ray, double stepMm, BoundarySteps* steps) {
  ObjectRay r;
  const dvec3 o = transformPoint(obj.voxelFromWorld, ray.origin);
  const dvec3 d = transformVector(obj.voxelFromWorld, ray.direction);
  r.origin = glm::vec3(o);
  r.direction = glm::vec3(d);
  double t0 = 0.0, t1 = std::numeric_limits<double>::infinity();
  for (int axis = 0; axis < 3; ++axis) {
    const double lo = -0.5, hi = double(obj.dims[axis]) - 0.5;
    if (d[axis] == 0.0) {
      if (o[axis] < lo || o[axis] > hi) return r;
      continue;
    }
    double ta = (lo - o[axis]) / d[axis], tb = (hi - o[axis]) / d[axis];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  for (const glm::dvec4& plane : obj.voxelClipPlanes) {
    const dvec3 n(plane);
    const double nd = glm::dot(n, d), rhs = plane.w - glm::dot(n, o);
    if (nd == 0.0) {
      if (rhs < 0.0) return r;
    } else if (nd > 0.0) {
      t1 = std::min(t1, rhs / nd);
    } else {
      t0 = std::max(t0, rhs / nd);
    }
  }
  if (!(t0 <= t1) || !std::isfinite(t0) || !std::isfinite(t1)) return r;
  double kf = std::ceil(t0 / stepMm), kl = std::floor(t1 / stepMm);
  // Exact boundaries: an interval between two samples goes to the nearer one (exact_boundaries.h).
  if (steps && kf > kl && t1 > t0) kf = kl = std::round(0.5 * (t0 + t1) / stepMm);
  if (!(kf <= kl) || kl > 1e15) return r;
  r.kFirst = std::int64_t(kf);
  r.kLast = std::int64_t(kl);
  if (steps) {
    if (r.kFirst == r.kLast) {
      steps->first = steps->last = float((t1 - t0) / stepMm);
    } else {
      steps->first = float(kf + 0.5 - t0 / stepMm);
      steps->last = float(t1 / stepMm - (kl - 0.5));
    }
  }
  return r;
}
}  // namespace

ObjectRay intersect(const PreparedObject& obj, const Ray& ray, double stepMm) {
  return intersectWith(obj, ray, stepMm, nullptr);
}

ObjectRay intersect(const PreparedObject& obj, const Ray& ray, double stepMm, BoundarySteps& steps) {
  steps = {};
  return intersectWith(obj, ray, stepMm, &steps);
}

int labelAt(const Volume& labels, const glm::vec3& p) {
  return LabelAccessor(labels).at(p);
}

FrameLights FrameLights::from(const Scene& scene) {
  FrameLights f;
  for (const Light& l : scene.lights) {
    FrameLights::L x;
    x.headlight = l.type == Light::Type::Headlight;
    if (!x.headlight) {
      const double len = glm::length(l.direction);
      if (!(len > 0.0) || !std::isfinite(len))
        throw GeometryError("directional light needs a non-zero direction");
      x.toLight = glm::vec3(-l.direction / len);
    }
    x.intensity = l.color * l.intensity;
    f.lights.push_back(x);
  }
  return f;
}

glm::vec3 shade(const glm::vec3& rgb, const Material& m, const glm::vec3& g, const glm::vec3& toViewer,
                const FrameLights& lights) {
  return detail::shadeInline(rgb, m, g, toViewer, lights);
}

}  // namespace vobj::render
