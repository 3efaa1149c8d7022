#include "vobj/render/renderers/reference_renderer.h"

#include <algorithm>
#include <chrono>
#include <variant>

#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/render/kernels/exact_boundaries.h"
#include "vobj/render/scene/validate.h"
#include "kernels/mip.h"
#include "renderers/frame_settings.h"

namespace vobj::render {

namespace {

using Clock = std::chrono::steady_clock;
double msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

using AnyAccessor = std::variant<LinearAccessor<std::uint8_t>, LinearAccessor<std::int16_t>,
                                 LinearAccessor<std::uint16_t>, LinearAccessor<float>>;

AnyAccessor makeAccessor(const Volume& v) {
  return visitVoxelType(v.type(), [&](auto tag) -> AnyAccessor { return LinearAccessor<decltype(tag)>(v); });
}

struct Frame : detail::FrameSettings {
  std::vector<PreparedObject> objects;  // only objects that can contribute (not fully transparent)
  std::vector<AnyAccessor> accessors;
  std::vector<std::uint8_t> mip;              // by position in objects: Compositing::Mip
  std::vector<PreparedObject> mipPrepared;    // detail::mipPrepared() of MIP objects (else unused)
};

struct TileStats {
  std::uint64_t rays = 0, samples = 0, earlyTerminations = 0;
  std::vector<std::uint64_t> perObject;  // by position in Frame::objects
};

// Per-thread scratch reused across the pixels of a tile.
struct RayScratch {
  std::vector<ObjectRay> rays;
  std::vector<BoundarySteps> steps;  // by object, with exact boundaries
  std::vector<int> byStart;  // objects with a non-empty range, sorted by kFirst
  std::vector<int> current;  // objects whose range holds k, in scene order
  std::vector<detail::MipHit> mip;  // by object: a MIP object's sample on this ray
};

// Marches one ray. `sample(a, r, k, p, toViewer, out)` samples object a of the frame at sample k
// of its object ray r (position p); `scanMip(a, r,
// toViewer)` finds MIP object a's sample on its object ray r: the object is then defined at that
// one sample, where it contributes the projected maximum.
template <class Sample, class ScanMip>
glm::vec4 marchRay(const Frame& f, const Ray& ray, RayScratch& s, TileStats& st, const Sample& sample,
                   const ScanMip& scanMip) {
  const std::size_t n = f.objects.size();
  s.byStart.clear();
  s.current.clear();
  for (std::size_t a = 0; a < n; ++a) {
    s.rays[a] = f.exactBoundaries ? intersect(f.objects[a], ray, f.stepMm, s.steps[a])
                                  : intersect(f.objects[a], ray, f.stepMm);
    if (f.mip[a] && !s.rays[a].empty()) {
      s.mip[a] = scanMip(int(a), s.rays[a], -glm::vec3(ray.direction));
      st.perObject[a] += s.mip[a].samples;
      s.rays[a].kFirst = s.mip[a].k;
      s.rays[a].kLast = s.mip[a].visible ? s.mip[a].k : s.mip[a].k - 1;
    }
    if (!s.rays[a].empty()) s.byStart.push_back(int(a));
  }
  glm::vec4 acc(0.0f);
  if (s.byStart.empty()) return acc;
  std::sort(s.byStart.begin(), s.byStart.end(), [&](int a, int b) {
    return s.rays[a].kFirst < s.rays[b].kFirst || (s.rays[a].kFirst == s.rays[b].kFirst && a < b);
  });
  const glm::vec3 toViewer = -glm::vec3(ray.direction);
  std::size_t next = 0;
  std::int64_t k = s.rays[std::size_t(s.byStart[0])].kFirst;
  while (true) {
    // Objects entering at k join in scene order (Frame::objects keeps scene order, so the index is
    // the order); objects that ended before k leave.
    while (next < s.byStart.size() && s.rays[std::size_t(s.byStart[next])].kFirst <= k) {
      const int a = s.byStart[next++];
      s.current.insert(std::upper_bound(s.current.begin(), s.current.end(), a), a);
    }
    std::erase_if(s.current, [&](int a) { return s.rays[std::size_t(a)].kLast < k; });
    if (s.current.empty()) {
      if (next >= s.byStart.size()) break;
      k = s.rays[std::size_t(s.byStart[next])].kFirst;  // gap between objects: nothing is defined there
      continue;
    }
    for (const int a : s.current) {
      if (f.mip[std::size_t(a)]) {
        compositeOver(acc, s.mip[std::size_t(a)].contribution);  // its scan counted its samples
        continue;
      }
      const ObjectRay& r = s.rays[std::size_t(a)];
      const glm::vec3 p = samplePosition(r, k, f.stepMm);
      glm::vec4 c;
      ++st.perObject[std::size_t(a)];
      if (!sample(a, r, k, p, toViewer, c)) continue;
      if (f.exactBoundaries && BoundarySteps::boundary(r, k) &&
          !shortenStep(c, s.steps[std::size_t(a)].at(r, k)))
        continue;
      compositeOver(acc, c);
    }
    if (acc.a >= f.earlyTermination) {
      ++st.earlyTerminations;
      break;
    }
    ++k;
  }
  return acc;
}

}  // namespace

Image ReferenceRenderer::render(const Scene& scene, RenderStats* stats) {
  const auto t0 = Clock::now();
  const RenderSettings& rs = scene.render;
  validate(scene);
  throwIfCancelled();
  const RayGenerator rayGen(scene.camera, rs.width, rs.height);

  Frame f;
  static_cast<detail::FrameSettings&>(f) = detail::FrameSettings::of(scene);
  for (PreparedObject& p : prepareObjects(scene))
    if (!p.fullyTransparent) f.objects.push_back(std::move(p));
  for (const PreparedObject& p : f.objects) {
    f.accessors.push_back(makeAccessor(*p.volume));
    const bool mip = p.object->compositing == Compositing::Mip;
    f.mip.push_back(mip ? 1 : 0);
    f.mipPrepared.push_back(mip ? detail::mipPrepared(p, rs.opacityUnitMm) : PreparedObject{});
  }
  bool uniform = true;
  for (const PreparedObject& p : f.objects)
    uniform = uniform && p.volume->type() == f.objects[0].volume->type();
  const double prepareMs = msSince(t0);

  const auto t1 = Clock::now();
  Image img(rs.width, rs.height);
  const int tilesX = (rs.width + tileSize - 1) / tileSize, tilesY = (rs.height + tileSize - 1) / tileSize;
  const std::int64_t tiles = std::int64_t(tilesX) * tilesY;
  std::vector<TileStats> tileStats(static_cast<std::size_t>(tiles));

  const auto scanMip = [&](int a, const ObjectRay& r, const glm::vec3& toViewer) {
    return std::visit(
        [&](const auto& acc) {
          return detail::mipScan(f.mipPrepared[std::size_t(a)], acc, r, f.stepMm, toViewer, f.lights);
        },
        f.accessors[std::size_t(a)]);
  };
  const auto run = [&](const auto& sample) {
    parallelFor(
        0, tiles,
        [&](std::int64_t t) {
          throwIfCancelled();
          TileStats& st = tileStats[std::size_t(t)];
          st.perObject.assign(f.objects.size(), 0);
          RayScratch s;
          s.rays.resize(f.objects.size());
          s.steps.resize(f.objects.size());
          s.mip.resize(f.objects.size());
          const int x0 = int(t % tilesX) * tileSize, y0 = int(t / tilesX) * tileSize;
          const int x1 = std::min(x0 + tileSize, rs.width), y1 = std::min(y0 + tileSize, rs.height);
          for (int y = y0; y < y1; ++y)
            for (int x = x0; x < x1; ++x) {
              ++st.rays;
              img.at(x, y) = marchRay(f, rayGen.ray(x, y), s, st, sample, scanMip);
            }
        },
        rs.threads, 1);
  };
  // Resolve voxel types once per frame: a scene of one voxel type gets a loop for that type.
  const auto runTyped = [&](auto tag) {
    using T = decltype(tag);
    std::vector<LinearAccessor<T>> acc;
    for (const AnyAccessor& a : f.accessors) acc.push_back(std::get<LinearAccessor<T>>(a));
    run([&](int a, const ObjectRay& r, std::int64_t k, const glm::vec3& p, const glm::vec3& toViewer,
            glm::vec4& out) {
      if (f.preIntegration)
        return sampleObjectPreIntegrated(f.objects[std::size_t(a)], acc[std::size_t(a)], r, k, f.stepMm, toViewer,
                                         f.lights, out);
      return sampleObject(f.objects[std::size_t(a)], acc[std::size_t(a)], p, toViewer, f.lights, out);
    });
  };
  if (f.objects.empty()) {
    // Nothing can contribute: every pixel stays transparent.
  } else if (uniform) {
    visitVoxelType(f.objects[0].volume->type(), runTyped);
  } else {
    run([&](int a, const ObjectRay& r, std::int64_t k, const glm::vec3& p, const glm::vec3& toViewer,
            glm::vec4& out) {
      return std::visit(
          [&](const auto& acc) {
            if (f.preIntegration)
              return sampleObjectPreIntegrated(f.objects[std::size_t(a)], acc, r, k, f.stepMm, toViewer, f.lights,
                                               out);
            return sampleObject(f.objects[std::size_t(a)], acc, p, toViewer, f.lights, out);
          },
          f.accessors[std::size_t(a)]);
    });
  }
  const double marchMs = msSince(t1);

  if (stats) {
    *stats = RenderStats{};
    stats->samplesPerObject.assign(scene.objects.size(), 0);
    stats->rays = std::uint64_t(rs.width) * std::uint64_t(rs.height);
    for (const TileStats& st : tileStats) {
      stats->earlyTerminations += st.earlyTerminations;
      for (std::size_t a = 0; a < st.perObject.size(); ++a) {
        stats->samplesPerObject[std::size_t(f.objects[a].index)] += st.perObject[a];
        stats->samples += st.perObject[a];
      }
    }
    stats->multiSamples = stats->samples;
    stats->phaseMs = {{"prepare", prepareMs}, {"march", marchMs}};
    stats->counters = {{"tiles", double(tiles)},
                       {"threads", double(rs.threads > 0 ? rs.threads : defaultThreadCount())},
                       {"uniform_voxel_type", uniform ? 1.0 : 0.0}};
    stats->totalMs = msSince(t0);
  }
  return img;
}

}  // namespace vobj::render
