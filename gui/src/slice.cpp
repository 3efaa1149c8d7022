#include "vobj/gui/slice.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "vobj/core/error.h"

namespace vobj::gui {

glm::dvec2 SliceGeometry::pixelOf(const dvec3& world) const {
  const dvec3 d = world - origin;
  return {glm::dot(d, right) / glm::dot(right, right) - 0.5, glm::dot(d, down) / glm::dot(down, down) - 0.5};
}

SliceGeometry sliceGeometry(SliceAxis axis, const dvec3& point, const dvec3& lo, const dvec3& hi, int width,
                            int height) {
  if (width < 1 || height < 1) throw ArgumentError("a slice needs at least one pixel");
  // Screen right and down in world (LPS) axes, radiological convention.
  dvec3 r, d;
  int normal;
  switch (axis) {
    case SliceAxis::Axial: r = {1, 0, 0}, d = {0, 1, 0}, normal = 2; break;
    case SliceAxis::Coronal: r = {1, 0, 0}, d = {0, 0, -1}, normal = 1; break;
    default: r = {0, 1, 0}, d = {0, 0, -1}, normal = 0; break;
  }
  const dvec3 extent = glm::max(hi - lo, dvec3(1e-6));
  const double er = std::abs(glm::dot(extent, r)), ed = std::abs(glm::dot(extent, d));
  const double pixel = std::max(er / width, ed / height);
  dvec3 centre = 0.5 * (lo + hi);
  centre[normal] = point[normal];
  SliceGeometry g;
  g.right = r * pixel;
  g.down = d * pixel;
  g.width = width;
  g.height = height;
  g.origin = centre - 0.5 * double(width) * g.right - 0.5 * double(height) * g.down;
  return g;
}

namespace {
// Trilinear value at continuous voxel coordinates; NaN outside the grid (half a voxel around the
// outer voxel centres, where the value of the outer voxel holds).
double valueAtVoxel(const Volume& v, const dvec3& p) {
  const glm::ivec3 n = v.dims();
  for (int a = 0; a < 3; ++a)
    if (!(p[a] >= -0.5 && p[a] <= n[a] - 0.5)) return std::numeric_limits<double>::quiet_NaN();
  const dvec3 c = glm::clamp(p, dvec3(0.0), dvec3(n - 1));
  const glm::ivec3 i0 = glm::min(glm::ivec3(glm::floor(c)), glm::max(n - 2, glm::ivec3(0)));
  const dvec3 f = c - dvec3(i0);
  double sum = 0.0;
  for (int corner = 0; corner < 8; ++corner) {
    const glm::ivec3 o((corner & 1) ? 1 : 0, (corner & 2) ? 1 : 0, (corner & 4) ? 1 : 0);
    const glm::ivec3 q = glm::min(i0 + o, n - 1);
    const double w = (o.x ? f.x : 1.0 - f.x) * (o.y ? f.y : 1.0 - f.y) * (o.z ? f.z : 1.0 - f.z);
    if (w != 0.0) sum += w * v.value(q.x, q.y, q.z);
  }
  return sum;
}
}  // namespace

double sampleValue(const render::VObject& object, const dvec3& world) {
  if (!object.source) return std::numeric_limits<double>::quiet_NaN();
  const Volume& v = object.source->volume();
  return valueAtVoxel(v, transformPoint(invertAffine(object.worldFromVoxel(), "worldFromVoxel"), world));
}

std::vector<float> sampleSlice(const render::VObject& object, const SliceGeometry& g) {
  std::vector<float> out(std::size_t(g.width) * std::size_t(g.height), std::numeric_limits<float>::quiet_NaN());
  if (!object.source) return out;
  const Volume& v = object.source->volume();
  const dmat4 voxelFromWorld = invertAffine(object.worldFromVoxel(), "worldFromVoxel");
  const dvec3 o = transformPoint(voxelFromWorld, g.worldAt(0, 0));
  const dvec3 r = transformVector(voxelFromWorld, g.right), d = transformVector(voxelFromWorld, g.down);
  for (int j = 0; j < g.height; ++j)
    for (int i = 0; i < g.width; ++i)
      out[std::size_t(j) * std::size_t(g.width) + std::size_t(i)] = float(valueAtVoxel(v, o + double(i) * r + double(j) * d));
  return out;
}

double WindowLevel::grey(double value) const {
  const double w = std::max(window, 1e-9);
  return std::clamp((value - (level - 0.5 * w)) / w, 0.0, 1.0);
}

const std::vector<WindowPreset>& ctWindowPresets() {
  static const std::vector<WindowPreset> presets{{"Soft tissue", {400.0, 40.0}},
                                                 {"Lung", {1500.0, -600.0}},
                                                 {"Bone", {2000.0, 300.0}},
                                                 {"Brain", {80.0, 40.0}},
                                                 {"Liver", {150.0, 60.0}}};
  return presets;
}

std::string describeValue(const Volume& volume, double value) {
  if (std::isnan(value)) return "outside";
  char buf[128];
  const VolumeMetadata& m = volume.metadata;
  if (m.modality == "CT" || m.valueUnit == "HU") {
    std::snprintf(buf, sizeof buf, "%.0f HU", value);
  } else if (m.suvFactor && *m.suvFactor > 0.0 && m.valueUnit != "SUV") {
    std::snprintf(buf, sizeof buf, "SUV %.2f (%.4g %s)", value * *m.suvFactor, value, m.valueUnit.c_str());
  } else if (m.valueUnit == "SUV") {
    std::snprintf(buf, sizeof buf, "SUV %.2f", value);
  } else {
    std::snprintf(buf, sizeof buf, "%.4g %s", value, m.valueUnit.c_str());
  }
  std::string s = buf;
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

}  // namespace vobj::gui
