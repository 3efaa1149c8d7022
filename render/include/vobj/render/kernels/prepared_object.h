#pragma once
// Per-frame, per-object state derived from a VObject and the render settings, and the interval
// of a ray where an object is defined.
#include <cstdint>
#include <memory>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/core/volume.h"
#include "vobj/render/kernels/pre_integration.h"
#include "vobj/render/kernels/ray.h"
#include "vobj/render/kernels/reconstruction.h"
#include "vobj/render/scene/scene.h"
#include "vobj/render/scene/transfer_function.h"

namespace vobj::render {

struct PreparedRegion {
  TransferTable table;
  Material material;
  // RenderSettings::preIntegration: the region's table for the frame's step (else null).
  std::shared_ptr<const PreIntegrationTable> preIntegrated;
};

struct PreparedObject {
  const VObject* object = nullptr;
  int index = 0;  // position in Scene::objects: the fixed compositing order
  const Volume* volume = nullptr;
  const Volume* labels = nullptr;
  LabelAccessor labelAccess;  // typed view of *labels (when set) for sampleObject()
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
  // RenderSettings::preIntegration (sampleObjectPreIntegrated()): every region has its table, and
  // preIntegrationReach is how far, in voxels along any axis, a sample's front and back values
  // lie from the sample (half a step through voxelFromWorld).
  bool preIntegrated = false;
  float preIntegrationReach = 0.0f;

  const PreparedRegion& regionAt(int label) const {
    const std::size_t l = std::size_t(label < 0 ? 0 : label);
    return regions[l < regionOfLabel.size() ? regionOfLabel[l] : 0];
  }
};

// Prepares every visible object of a scene that passed validate() (validate.h; the renderers
// call it), in scene order. Throws GeometryError when an object's worldFromVoxel (its transform
// times its source's grid) is singular, naming the object.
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

}  // namespace vobj::render
