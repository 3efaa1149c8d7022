#pragma once
// The per-ray and per-sample code shared by every renderer: ray generation, the per-object ray
// interval, the sampling grid, trilinear reconstruction, gradients, classification, Blinn-Phong
// shading, opacity correction and Eq. 1 compositing. Renderers differ only in which samples they
// visit and in how voxels are addressed (the Accessor); what a sample contributes is defined here,
// once, so the segmented renderer and the reference agree to float round-off.
//
// Accessor concept (linear layout: LinearAccessor below; bricked layout: render/bricked*.h):
//   glm::ivec3 dims() const;
//   float fetch(int i, int j, int k) const;   // stored value as float, indices inside the grid
//   and optionally faster gathers with the same results.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/core/volume.h"
#include "vobj/render/image.h"
#include "vobj/render/scene.h"
#include "vobj/render/transfer_function.h"

namespace vobj::render {

// ---------------------------------------------------------------------------------------------
// Rays and the sampling grid (invariant 1): sample k of a ray sits at t_k = k * stepMm from the
// camera plane (t_0 = 0 for every ray), k >= 0. Nothing ever accumulates t += step.

struct Ray {
  dvec3 origin;     // world mm; on the camera plane
  dvec3 direction;  // unit length
};

// Ray through the centre of pixel (x, y); y = 0 is the top row. Throws GeometryError for a
// degenerate camera (position == target, up parallel to the view direction, non-finite values).
class RayGenerator {
 public:
  RayGenerator(const Camera& camera, int width, int height);
  Ray ray(int x, int y) const;
  dvec3 forward() const { return forward_; }

 private:
  Camera::Projection projection_;
  dvec3 position_, forward_, right_, up_;
  double halfHeight_ = 0.0, halfWidth_ = 0.0;  // tan(fov/2) (perspective) or mm (orthographic)
  int width_, height_;
};

inline double sampleT(std::int64_t k, double stepMm) { return double(k) * stepMm; }

// ---------------------------------------------------------------------------------------------
// Per-frame, per-object state, derived from a VObject and the render settings.

struct PreparedRegion {
  TransferTable table;
  Material material;
};

struct PreparedObject {
  const VObject* object = nullptr;
  int index = 0;  // position in Scene::objects: the fixed compositing order
  const Volume* volume = nullptr;
  const Volume* labels = nullptr;
  glm::ivec3 dims{0};
  dmat4 voxelFromWorld{1.0};
  glm::mat3 gradientToWorld{1.0f};  // inverse transpose of worldFromVoxel's linear part
  float rescaleSlope = 1.0f, rescaleIntercept = 0.0f;
  bool shading = true;
  // Clip planes as half-spaces dot(n, p) <= d in voxel coordinates.
  std::vector<glm::dvec4> voxelClipPlanes;
  // Region classification: regionOfLabel[label] indexes regions; labels past the end and
  // unlabelled volumes use region 0, the object's default transfer function and material.
  std::vector<PreparedRegion> regions;
  std::vector<std::uint16_t> regionOfLabel;
  bool fullyTransparent = true;  // every region's table is transparent

  const PreparedRegion& regionAt(int label) const {
    const std::size_t l = std::size_t(label < 0 ? 0 : label);
    return regions[l < regionOfLabel.size() ? regionOfLabel[l] : 0];
  }
};

// Prepares every visible object of the scene in scene order. Throws GeometryError for a
// singular object transform, naming the object.
std::vector<PreparedObject> prepareObjects(const Scene& scene);

// The segment of a ray where an object is defined: inside the voxel box [-0.5, n - 0.5]^3 and
// inside every clip plane, in voxel coordinates, as the sample index range [kFirst, kLast]
// (empty when kFirst > kLast). Both renderers use exactly this to decide where an object exists.
struct ObjectRay {
  glm::vec3 origin;     // ray origin in voxel coordinates
  glm::vec3 direction;  // voxel-space displacement per world millimetre along the ray
  std::int64_t kFirst = 1, kLast = 0;
  bool empty() const { return kFirst > kLast; }
};
ObjectRay intersect(const PreparedObject& obj, const Ray& ray, double stepMm);

// Voxel-space position of sample k: the only formula for it.
inline glm::vec3 samplePosition(const ObjectRay& r, std::int64_t k, double stepMm) {
  return r.origin + r.direction * float(sampleT(k, stepMm));
}

// ---------------------------------------------------------------------------------------------
// Reconstruction.

template <class T>
struct LinearAccessor {
  const T* data = nullptr;
  glm::ivec3 dims_{0};
  std::size_t strideY = 0, strideZ = 0;
  explicit LinearAccessor(const Volume& v)
      : data(v.voxels<T>().data()), dims_(v.dims()), strideY(std::size_t(v.dims().x)),
        strideZ(std::size_t(v.dims().x) * std::size_t(v.dims().y)) {}
  glm::ivec3 dims() const { return dims_; }
  float fetch(int i, int j, int k) const {
    return float(data[std::size_t(i) + strideY * std::size_t(j) + strideZ * std::size_t(k)]);
  }
};

// Trilinear interpolation of stored values at voxel position p, indices clamped to the grid.
template <class Accessor>
inline float trilinear(const Accessor& a, const glm::vec3& p) {
  const glm::ivec3 n = a.dims();
  const glm::vec3 fl = glm::floor(p);
  const glm::vec3 f = p - fl;
  const int x0 = std::clamp(int(fl.x), 0, n.x - 1), x1 = std::clamp(int(fl.x) + 1, 0, n.x - 1);
  const int y0 = std::clamp(int(fl.y), 0, n.y - 1), y1 = std::clamp(int(fl.y) + 1, 0, n.y - 1);
  const int z0 = std::clamp(int(fl.z), 0, n.z - 1), z1 = std::clamp(int(fl.z) + 1, 0, n.z - 1);
  const float c000 = a.fetch(x0, y0, z0), c100 = a.fetch(x1, y0, z0);
  const float c010 = a.fetch(x0, y1, z0), c110 = a.fetch(x1, y1, z0);
  const float c001 = a.fetch(x0, y0, z1), c101 = a.fetch(x1, y0, z1);
  const float c011 = a.fetch(x0, y1, z1), c111 = a.fetch(x1, y1, z1);
  const float c00 = c000 + (c100 - c000) * f.x, c10 = c010 + (c110 - c010) * f.x;
  const float c01 = c001 + (c101 - c001) * f.x, c11 = c011 + (c111 - c011) * f.x;
  const float c0 = c00 + (c10 - c00) * f.y, c1 = c01 + (c11 - c01) * f.y;
  return c0 + (c1 - c0) * f.z;
}

// Gradient of the stored values in voxel space: central differences of the trilinear
// reconstruction one voxel either side along each axis (equal to trilinearly interpolated voxel
// central differences).
template <class Accessor>
inline glm::vec3 gradient(const Accessor& a, const glm::vec3& p) {
  return 0.5f * glm::vec3(trilinear(a, p + glm::vec3(1, 0, 0)) - trilinear(a, p - glm::vec3(1, 0, 0)),
                          trilinear(a, p + glm::vec3(0, 1, 0)) - trilinear(a, p - glm::vec3(0, 1, 0)),
                          trilinear(a, p + glm::vec3(0, 0, 1)) - trilinear(a, p - glm::vec3(0, 0, 1)));
}

// Label at voxel position p: nearest voxel, clamped.
int labelAt(const Volume& labels, const glm::vec3& p);

// ---------------------------------------------------------------------------------------------
// Shading and compositing.

// Lights of a frame, resolved to world directions towards the light.
struct FrameLights {
  struct L {
    bool headlight = false;
    glm::vec3 toLight{0.0f, 0.0f, 1.0f};
    glm::vec3 intensity{1.0f};
  };
  std::vector<L> lights;
  static FrameLights from(const Scene& scene);
};

// Blinn-Phong, two-sided: the normal is the normalised world gradient flipped to face the viewer.
// A zero gradient shades as fully lit diffuse with no specular highlight.
glm::vec3 shade(const glm::vec3& rgb, const Material& m, const glm::vec3& worldGradient,
                const glm::vec3& toViewer, const FrameLights& lights);

// Classified, shaded, opacity-corrected contribution of one object at voxel position p:
// premultiplied (rgb * alpha', alpha'). Returns false (and leaves out untouched) when alpha' == 0,
// without computing a gradient.
template <class Accessor>
inline bool sampleObject(const PreparedObject& o, const Accessor& a, const glm::vec3& p, const glm::vec3& toViewer,
                         const FrameLights& lights, glm::vec4& out) {
  const float stored = trilinear(a, p);
  const float value = stored * o.rescaleSlope + o.rescaleIntercept;
  const PreparedRegion& region = o.labels ? o.regionAt(labelAt(*o.labels, p)) : o.regions[0];
  const glm::vec4 c = region.table.lookup(value);
  if (!(c.a > 0.0f)) return false;
  glm::vec3 rgb(c);
  if (o.shading) {
    const glm::vec3 g = o.gradientToWorld * (gradient(a, p) * o.rescaleSlope);
    rgb = shade(rgb, region.material, g, toViewer, lights);
  }
  out = glm::vec4(rgb * c.a, c.a);
  return true;
}

// Eq. 1 of the paper, front to back, premultiplied: acc += (1 - acc.a) * s.
inline void compositeOver(glm::vec4& acc, const glm::vec4& s) { acc += (1.0f - acc.a) * s; }

// ---------------------------------------------------------------------------------------------
// Counters every renderer reports (`vobj render --stats`).
struct RenderStats {
  std::uint64_t rays = 0;
  std::uint64_t samples = 0;       // object samples taken (one per object per grid point visited)
  std::uint64_t monoSamples = 0;   // segmented renderer: samples in mono-object segments
  std::uint64_t multiSamples = 0;  // samples in multi-object segments (reference: all)
  std::uint64_t earlyTerminations = 0;
  std::vector<std::uint64_t> samplesPerObject;  // by scene object index
  std::vector<std::pair<std::string, double>> counters;  // renderer-specific extras
  std::vector<std::pair<std::string, double>> phaseMs;   // wall time per phase
  double totalMs = 0.0;
};

}  // namespace vobj::render
