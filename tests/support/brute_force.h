#pragma once
// The reference method written out plainly, and image comparisons, for tests: per pixel, the union of the
// objects' intervals, every object defined at a sample in scene order, early termination after each sample,
// and with exact boundaries the end samples of every object's interval shortened to its boundary. It records
// what it samples, so tests can compare sample sets as well as images.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "vobj/render/image/image.h"
#include "vobj/render/kernels/exact_boundaries.h"
#include "vobj/render/kernels/shading.h"
#include "vobj/render/renderers/render_stats.h"
#include "vobj/render/renderers/segmented_renderer.h"
#include "vobj/render/scene/scene.h"

namespace vobj::render::test {

struct BruteSample {
  int x, y, object;
  std::int64_t k;
  bool contributes;
};
inline Image bruteForce(const Scene& scene, std::vector<BruteSample>* samples = nullptr) {
  const RenderSettings& rs = scene.render;
  const RayGenerator gen(scene.camera, rs.width, rs.height);
  const FrameLights lights = FrameLights::from(scene);
  std::vector<PreparedObject> objs;
  for (auto& p : prepareObjects(scene))
    if (!p.fullyTransparent) objs.push_back(std::move(p));
  Image img(rs.width, rs.height);
  for (int y = 0; y < rs.height; ++y)
    for (int x = 0; x < rs.width; ++x) {
      const Ray ray = gen.ray(x, y);
      std::vector<ObjectRay> rr;
      std::vector<BoundarySteps> steps(objs.size());
      std::int64_t k0 = std::numeric_limits<std::int64_t>::max(), k1 = std::numeric_limits<std::int64_t>::min();
      for (std::size_t a = 0; a < objs.size(); ++a) {
        rr.push_back(rs.exactBoundaries ? intersect(objs[a], ray, rs.stepMm, steps[a])
                                        : intersect(objs[a], ray, rs.stepMm));
        if (!rr.back().empty()) {
          k0 = std::min(k0, rr.back().kFirst);
          k1 = std::max(k1, rr.back().kLast);
        }
      }
      glm::vec4 acc(0.0f);
      for (std::int64_t k = k0; k <= k1; ++k) {
        for (std::size_t a = 0; a < objs.size(); ++a) {
          if (k < rr[a].kFirst || k > rr[a].kLast) continue;
          const glm::vec3 p = samplePosition(rr[a], k, rs.stepMm);
          glm::vec4 c;
          bool contributes = false;
          const Volume& v = *objs[a].volume;
          switch (v.type()) {
            case VoxelType::UInt8: contributes = sampleObject(objs[a], LinearAccessor<std::uint8_t>(v), p, -glm::vec3(ray.direction), lights, c); break;
            case VoxelType::Int16: contributes = sampleObject(objs[a], LinearAccessor<std::int16_t>(v), p, -glm::vec3(ray.direction), lights, c); break;
            case VoxelType::UInt16: contributes = sampleObject(objs[a], LinearAccessor<std::uint16_t>(v), p, -glm::vec3(ray.direction), lights, c); break;
            case VoxelType::Float32: contributes = sampleObject(objs[a], LinearAccessor<float>(v), p, -glm::vec3(ray.direction), lights, c); break;
          }
          if (contributes && rs.exactBoundaries && BoundarySteps::boundary(rr[a], k))
            contributes = shortenStep(c, steps[a].at(rr[a], k));
          if (samples) samples->push_back({x, y, objs[a].index, k, contributes});
          if (contributes) compositeOver(acc, c);
        }
        if (acc.a >= rs.earlyTermination) break;
      }
      img.at(x, y) = acc;
    }
  return img;
}

// Largest difference over every channel of two images; infinite when their sizes differ or a
// difference is not finite.
inline float maxDiff(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height) return INFINITY;
  float m = 0.0f;
  for (std::size_t i = 0; i < a.pixels.size(); ++i)
    for (int c = 0; c < 4; ++c) {
      const float d = std::fabs(a.pixels[i][c] - b.pixels[i][c]);
      m = std::isfinite(d) ? std::max(m, d) : INFINITY;
    }
  return m;
}

inline float maxAlpha(const Image& a) {
  float m = 0.0f;
  for (const auto& p : a.pixels) m = std::max(m, p.a);
  return m;
}

// The segmented renderer's kernels the tests compare: brick-wise mono segments with the packet
// kernel (the widest this CPU runs, two vectors per value, then one vector), the scalar one, the
// scalar one over the per-brick corner cache, and per-ray traversal. Other Highway targets run
// these tests through VOBJ_SIMD (tests/render/CMakeLists.txt).
struct KernelVariant {
  const char* name;
  SegmentedOptions::Traversal traversal;
  bool simd, cache;
  bool oneVector;  // SegmentedOptions::simdLanes: one vector's lanes instead of the widest
  bool runsHere() const { return !oneVector || SegmentedRenderer::packetLanesAvailable() > 0; }
  SegmentedOptions options(int brickSize, int tileSize) const {
    SegmentedOptions o;
    o.brickSize = brickSize;
    o.leafSize = brickSize == 8 ? 2 : 4;
    o.tileSize = tileSize;
    o.traversal = traversal;
    o.simd = simd;
    o.brickCache = cache;
    o.simdLanes = oneVector ? SegmentedRenderer::packetLanesAvailable() / 2 : 0;
    return o;
  }
};
inline constexpr KernelVariant kKernelVariants[] = {
    {"widest packet", SegmentedOptions::Traversal::BrickWise, true, false, false},
    {"one-vector packet", SegmentedOptions::Traversal::BrickWise, true, false, true},
    {"scalar", SegmentedOptions::Traversal::BrickWise, false, false, false},
    {"scalar cache", SegmentedOptions::Traversal::BrickWise, false, true, false},
    {"per ray", SegmentedOptions::Traversal::PerRay, false, false, false}};

}  // namespace vobj::render::test
