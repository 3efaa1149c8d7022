#pragma once
// Ray segmentation of the segmented renderer (Grimm et al. 2004, section 3.2). Per ray and object,
// the conservative interval of sample indices where the object may be visible: intersect()'s
// [kFirst, kLast] shrunk from both ends by walking the object's visibility octree (the ray-cast
// equivalent of the paper's octree projection with depth test less / greater). The depth-sorted
// interval end points cut the ray into empty, mono-object and multi-object segments.
//
// Sample membership is decided on the very positions the renderers sample (samplePosition() and
// the clamped cell floor(p)), so a sample is left out only when the node holding it is invisible.
#include <cstdint>
#include <vector>

#include <glm/glm.hpp>

#include "vobj/render/accel/visibility.h"
#include "vobj/render/kernels/shading.h"
#include "vobj/render/renderers/render_stats.h"

namespace vobj::render {

// Cell of a sample position: the clamped floor trilinear() reads from.
// (detail::floorInt is std::floor for every sampled position, without a libm call.)
[[gnu::always_inline]] inline glm::ivec3 cellOf(const glm::vec3& p, const glm::ivec3& n) {
  return {std::clamp(detail::floorInt(p.x), 0, n.x - 1), std::clamp(detail::floorInt(p.y), 0, n.y - 1),
          std::clamp(detail::floorInt(p.z), 0, n.z - 1)};
}

// Smallest k' in (k, kEnd + 1] whose sample lies outside the cell box [c0, c1] (inclusive cells;
// sample k is inside). Analytic slab estimate, then corrected on the actual sample positions.
std::int64_t exitSample(const ObjectRay& r, double stepMm, std::int64_t k, std::int64_t kEnd,
                        const glm::ivec3& c0, const glm::ivec3& c1, const glm::ivec3& dims);
// Largest k' in [kBegin - 1, k) whose sample lies outside [c0, c1] (sample k inside).
std::int64_t entrySampleBackward(const ObjectRay& r, double stepMm, std::int64_t k, std::int64_t kBegin,
                                 const glm::ivec3& c0, const glm::ivec3& c1, const glm::ivec3& dims);

// First and last sample in [r.kFirst, r.kLast] whose leaf is visible; false when there is none.
// nodesSkipped counts the invisible nodes jumped over.
bool visibleInterval(const ObjectRay& r, double stepMm, const ObjectVisibility& vis, std::int64_t& kFirst,
                     std::int64_t& kLast, std::uint64_t* nodesSkipped = nullptr);

struct RaySegment {
  std::int64_t kBegin = 0, kEnd = -1;              // inclusive sample indices
  int object = -1;                                 // mono: the object (frame index); multi: -1
  std::uint32_t activeBegin = 0, activeCount = 0;  // multi: objects in `active` pool, ascending
  // One of `singles` (segmentRay()): a segment of that one sample, always in the multi form (its
  // active objects in the pool, object -1), even when one object is active.
  bool single = false;
  bool mono() const { return object >= 0; }
};

// Cuts one ray from its per-object intervals (objects[i] has [kFirst[i], kLast[i]], empty when
// kFirst > kLast). Appends the ray's non-empty segments in depth order to `out`, active object
// lists of multi segments to `activePool`. Each sample index in `singles` (when given, any order,
// repeats allowed) that some interval holds gets a segment of its own, marked `single`: exact
// boundaries (exact_boundaries.h) take the end samples of object intervals out of the mono
// segments this way.
void segmentRay(const std::vector<std::int64_t>& kFirst, const std::vector<std::int64_t>& kLast,
                std::vector<RaySegment>& out, std::vector<std::uint16_t>& activePool,
                const std::vector<std::int64_t>* singles = nullptr);

}  // namespace vobj::render
