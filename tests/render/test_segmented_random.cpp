// Differential test over random scenes: the segmented renderer (every kernel: packet at each
// width, scalar, scalar over the corner cache, per-ray; bricks 8, 16 and 32) gives the reference
// renderer's image to 1e-4 per channel on scenes drawn from a seeded generator, and takes a
// subset of the reference's samples that holds every contributing one. The generator
// reaches what hand-written scenes rarely combine: 1-voxel-thick grids, anisotropic and oblique
// sheared grids, reflections, negative rescale slopes, every voxel type, values beyond the
// gradient records' range, label regions, clip planes that cut everything away, non-integer
// shininess, directional lights, cameras inside objects, steps from 0.2 to 3 mm, and several
// early-termination thresholds.
//
// A failure prints the seed; `VOBJ_RANDOM_SEED=S test_segmented_random` re-runs that scene alone,
// and VOBJ_RANDOM_SCENES=N runs N scenes (default 500: a few seconds).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <random>
#include <set>
#include <sstream>

#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/renderers/reference_renderer.h"
#include "vobj/render/renderers/segmented_renderer.h"
#include "brute_force.h"

using namespace vobj;
using namespace vobj::render;
using vobj::render::test::maxDiff;

namespace {

struct Rng {
  std::mt19937 g;
  explicit Rng(std::uint32_t seed) : g(seed) {}
  double uni(double a, double b) { return std::uniform_real_distribution<double>(a, b)(g); }
  int integer(int a, int b) { return std::uniform_int_distribution<int>(a, b)(g); }
  bool coin(double p) { return uni(0.0, 1.0) < p; }
  dvec3 unit() {
    for (;;) {
      const dvec3 v(uni(-1, 1), uni(-1, 1), uni(-1, 1));
      const double l = glm::length(v);
      if (l > 0.1 && l <= 1.0) return v / l;
    }
  }
};

// Stored-value range of a voxel type used by the generator.
std::pair<double, double> storedRange(VoxelType t, bool extreme) {
  switch (t) {
    case VoxelType::UInt8: return {0.0, 255.0};
    case VoxelType::Int16: return extreme ? std::pair{-32768.0, 32767.0} : std::pair{-1000.0, 2000.0};
    case VoxelType::UInt16: return extreme ? std::pair{0.0, 65535.0} : std::pair{0.0, 4000.0};
    case VoxelType::Float32: return {-500.0, 500.0};
  }
  return {0.0, 1.0};
}

struct SourceInfo {
  double lo = 0.0, hi = 1.0;  // physical value range the transfer functions are placed in
  dvec3 halfExtent{1.0};      // of the grid in object space, mm
  bool labelled = false;
};

// contentSalt != 0 moves the pattern's centre and noise (the same draws from r otherwise): a
// source of the same grid, type and value range with other voxels.
std::shared_ptr<DataSource> randomSource(Rng& r, int index, SourceInfo& info, std::ostringstream& log,
                                         std::uint32_t contentSalt) {
  const VoxelType types[] = {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16, VoxelType::Float32};
  const VoxelType type = types[r.integer(0, 3)];
  glm::ivec3 dims;
  for (int a = 0; a < 3; ++a) dims[a] = r.integer(4, 36);
  if (r.coin(0.2)) dims[r.integer(0, 2)] = r.integer(1, 3);  // a slice, or two or three
  dvec3 spacing;
  for (int a = 0; a < 3; ++a) spacing[a] = r.uni(0.4, 3.0);
  dmat4 wfv = synth::centeredWorldFromVoxel(dims, spacing);
  if (r.coin(0.3)) {  // oblique grid, sometimes sheared like a tilted gantry
    dmat4 m = rotation(r.unit(), r.uni(-40.0, 40.0));
    if (r.coin(0.5)) m[2][1] = r.uni(-0.4, 0.4);
    wfv = m * wfv;
  }
  Volume v(dims, type, wfv);
  const bool extreme = r.coin(0.15);
  const auto [slo, shi] = storedRange(type, extreme);
  const int pattern = r.integer(0, 4);
  dvec3 c(r.uni(0, dims.x - 1), r.uni(0, dims.y - 1), r.uni(0, dims.z - 1));
  const double radius = r.uni(0.35, 0.8) * std::max({dims.x, dims.y, dims.z});
  std::uint32_t noiseSeed = std::uint32_t(r.integer(0, 1 << 30));
  if (contentSalt != 0) {
    Rng salt(contentSalt * 977u + std::uint32_t(index));
    c = dvec3(salt.uni(0, dims.x - 1), salt.uni(0, dims.y - 1), salt.uni(0, dims.z - 1));
    noiseSeed = std::uint32_t(salt.integer(0, 1 << 30));
  }
  for (int k = 0; k < dims.z; ++k)
    for (int j = 0; j < dims.y; ++j)
      for (int i = 0; i < dims.x; ++i) {
        double u = 0.0;  // in [0, 1]
        const double d = glm::length(dvec3(i, j, k) - c);
        switch (pattern) {
          case 0: u = 0.5 + 0.5 * synth::hashNoise(i, j, k, noiseSeed); break;              // noise
          case 1: u = std::clamp(1.0 - d / radius, 0.0, 1.0); break;                        // ball
          case 2: u = d < radius ? 0.9 : 0.1; break;                                        // sharp edge
          case 3: u = (i + 2.0 * j + 3.0 * k) / (dims.x + 2.0 * dims.y + 3.0 * dims.z); break;  // ramp
          default: u = std::clamp(1.0 - d / radius, 0.0, 1.0) * (0.8 + 0.2 * synth::hashNoise(i, j, k, noiseSeed));
        }
        v.setStoredValue(v.index(i, j, k), slo + u * (shi - slo));
      }
  if (r.coin(0.25)) {
    v.rescaleSlope = r.coin(0.3) ? -r.uni(0.5, 2.0) : r.uni(0.25, 3.0);
    v.rescaleIntercept = r.uni(-200.0, 200.0);
  }
  const double p0 = slo * v.rescaleSlope + v.rescaleIntercept, p1 = shi * v.rescaleSlope + v.rescaleIntercept;
  info.lo = std::min(p0, p1);
  info.hi = std::max(p0, p1);
  info.halfExtent = 0.5 * dvec3(dims) * spacing;
  std::optional<Volume> labels;
  if (r.coin(0.3)) {
    Volume lab(dims, r.coin(0.5) ? VoxelType::UInt8 : VoxelType::Int16, wfv);
    const int cut = r.integer(0, std::max(0, dims.x - 1));
    for (int k = 0; k < dims.z; ++k)
      for (int j = 0; j < dims.y; ++j)
        for (int i = 0; i < dims.x; ++i)
          lab.setStoredValue(lab.index(i, j, k), i < cut ? 1 : (j + k) % 3 == 0 ? 2 : 0);
    labels = std::move(lab);
    info.labelled = true;
  }
  log << " source" << index << "{" << dims.x << "x" << dims.y << "x" << dims.z << " type " << int(type)
      << " pattern " << pattern << (extreme ? " extreme" : "") << " slope " << v.rescaleSlope
      << (info.labelled ? " labels" : "") << "}";
  return synth::makeSource("s" + std::to_string(index), std::move(v), std::move(labels));
}

TransferFunction randomTransfer(Rng& r, const SourceInfo& s) {
  const double span = s.hi - s.lo;
  const glm::vec3 rgb(float(r.uni(0, 1)), float(r.uni(0, 1)), float(r.uni(0, 1)));
  switch (r.integer(0, 7)) {
    case 0: return TransferFunction();                                     // fully transparent
    case 1: return synth::constantTransfer(rgb, float(r.uni(0.0, 0.3)));  // everywhere
    case 2: {  // a narrow band: most bricks empty
      const double mid = s.lo + r.uni(0.2, 0.8) * span, w = r.uni(0.01, 0.1) * span;
      return TransferFunction({{float(mid - w), rgb, 0.0f}, {float(mid), rgb, float(r.uni(0.2, 1.0))},
                               {float(mid + w), rgb, 0.0f}});
    }
    default: {
      const double a = s.lo + r.uni(0.05, 0.5) * span;
      return synth::rampTransfer(float(a), float(a + r.uni(0.01, 0.5) * span), rgb, float(r.uni(0.05, 1.0)));
    }
  }
}

Material randomMaterial(Rng& r) {
  Material m;
  m.ambient = float(r.uni(0.0, 0.6));
  m.diffuse = float(r.uni(0.0, 1.0));
  m.specular = float(r.uni(0.0, 0.8));
  const float shininess[] = {1.0f, 8.0f, 32.0f, 100.0f, 12.5f};
  m.shininess = shininess[r.integer(0, 4)];
  if (r.coin(0.2)) m.emissive = glm::vec3(float(r.uni(0, 0.3)), float(r.uni(0, 0.3)), float(r.uni(0, 0.3)));
  return m;
}

// What randomScene() drew, for edits of the scene afterwards.
struct SceneInfo {
  std::vector<SourceInfo> sources;
  std::vector<int> sourceOf;  // per object
};

Scene randomScene(std::uint32_t seed, std::string& description, SceneInfo* drawn = nullptr,
                  std::uint32_t contentSalt = 0) {
  Rng r(seed);
  std::ostringstream log;
  log << "seed " << seed;
  if (contentSalt != 0) log << " salt " << contentSalt;
  log << ":";
  Scene s;
  const int sourceCount = r.integer(1, 3);
  std::vector<SourceInfo> infos(static_cast<std::size_t>(sourceCount));
  for (int i = 0; i < sourceCount; ++i) s.sources.push_back(randomSource(r, i, infos[std::size_t(i)], log, contentSalt));
  const int objectCount = r.coin(0.2) ? 8 : r.integer(1, 4);
  double sceneRadius = 1.0;
  for (int n = 0; n < objectCount; ++n) {
    const int si = r.integer(0, sourceCount - 1);
    const SourceInfo& info = infos[std::size_t(si)];
    VObject o;
    o.id = "o" + std::to_string(n);
    o.source = s.sources[std::size_t(si)];
    o.transfer = randomTransfer(r, info);
    o.material = randomMaterial(r);
    o.shading = !r.coin(0.15);
    if (info.labelled)
      for (int label = 1; label <= 2; ++label)
        if (r.coin(0.7)) o.regions.push_back({label, randomTransfer(r, info), randomMaterial(r)});
    const int planes = r.coin(0.3) ? r.integer(1, 3) : 0;
    for (int p = 0; p < planes; ++p)  // offsets below -|extent| cut the object away entirely
      o.clipPlanes.push_back({r.unit() * r.uni(0.5, 2.0), r.uni(-0.3, 0.7) * glm::length(info.halfExtent)});
    dvec3 scale(r.uni(0.6, 1.6), r.uni(0.6, 1.6), r.uni(0.6, 1.6));
    if (r.coin(0.1)) scale.x = -scale.x;  // a reflection
    const double spread = 0.6 * glm::length(info.halfExtent);
    const dvec3 t(r.uni(-spread, spread), r.uni(-spread, spread), r.uni(-spread, spread));
    o.worldFromObject = translation(t) * rotation(r.unit(), r.uni(0.0, 180.0)) * scaling(scale);
    sceneRadius = std::max(sceneRadius, glm::length(t) + std::max({scale.x, scale.y, scale.z}) *
                                                            glm::length(info.halfExtent));
    log << " o" << n << "{source " << si << " regions " << o.regions.size() << " planes " << planes
        << (o.shading ? "" : " unshaded") << "}";
    s.objects.push_back(std::move(o));
  }
  // Sometimes the whole scene 100 m from the origin: sample positions then round in the 4th
  // decimal of a millimetre, identically in every renderer or not at all.
  const dvec3 far = r.coin(0.1) ? r.unit() * 1e5 : dvec3(0.0);
  for (auto& o : s.objects) o.worldFromObject = translation(far) * o.worldFromObject;
  const dvec3 dir = r.unit();
  const bool inside = r.coin(0.15);
  const double fov = r.uni(20.0, 70.0);
  // Outside: the scene's bounding sphere fills 60-130% of the view's height.
  const double distance = inside ? r.uni(0.0, 0.3) * sceneRadius
                                 : sceneRadius / std::tan(glm::radians(0.5 * fov)) * r.uni(0.8, 1.6);
  if (r.coin(0.3)) {
    s.camera = synth::orthographicCamera(far, r.uni(1.5, 3.0) * sceneRadius, dir, distance + sceneRadius);
  } else {
    s.camera = synth::perspectiveCamera(far, std::max(distance, 1.0), dir, fov);
  }
  if (r.coin(0.3)) {
    Light l;
    l.type = Light::Type::Directional;
    l.direction = r.unit();
    l.color = glm::vec3(1.0f, float(r.uni(0.5, 1.0)), float(r.uni(0.5, 1.0)));
    l.intensity = float(r.uni(0.3, 1.0));
    if (r.coin(0.5)) s.lights.clear();
    s.lights.push_back(l);
  }
  s.render.width = r.integer(20, 40);
  s.render.height = r.integer(20, 40);
  s.render.stepMm = r.uni(0.2, 3.0);
  s.render.opacityUnitMm = r.uni(0.5, 4.0);
  const float terminations[] = {0.5f, 0.95f, 0.99f, 1.0f};
  s.render.earlyTermination = terminations[r.integer(0, 3)];
  s.render.threads = r.integer(1, 2);  // tiles and bricks over one or two threads: the same image
  // A third of the scenes with exact boundaries, from the seed (the generator's draws unchanged).
  s.render.exactBoundaries = (seed / 3) % 3 == 0;
  log << (s.camera.projection == Camera::Projection::Orthographic ? " ortho" : " perspective")
      << (s.render.exactBoundaries ? " exact boundaries" : "") << (inside ? " inside" : "")
      << (far.x != 0.0 ? " 100 m away" : "") << " step " << s.render.stepMm << " et "
      << s.render.earlyTermination << " threads " << s.render.threads;
  description = log.str();
  if (drawn) {
    drawn->sources = infos;
    drawn->sourceOf.clear();
    for (const VObject& o : s.objects)
      for (std::size_t i = 0; i < s.sources.size(); ++i)
        if (o.source == s.sources[i]) drawn->sourceOf.push_back(int(i));
  }
  return s;
}

int envInt(const char* name, int fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::atoi(v) : fallback;
}

}  // namespace

TEST(SegmentedRandom, EveryKernelGivesTheReferenceImage) {
  const int single = envInt("VOBJ_RANDOM_SEED", -1);
  const int count = single >= 0 ? 1 : envInt("VOBJ_RANDOM_SCENES", 500);
  int shown = 0, packetScenes = 0;
  std::size_t contributingSamples = 0;
  for (int n = 0; n < count; ++n) {
    const std::uint32_t seed = single >= 0 ? std::uint32_t(single) : std::uint32_t(1000 + n);
    std::string what;
    const Scene scene = randomScene(seed, what);
    SCOPED_TRACE(what);
    ReferenceRenderer ref;
    const Image expected = ref.render(scene);
    std::vector<test::BruteSample> brute;
    EXPECT_LE(maxDiff(test::bruteForce(scene, &brute), expected), 1e-6f) << "the brute-force loop differs";
    std::set<SampleRecord> all, contributing;
    for (const test::BruteSample& b : brute) {
      all.insert({b.x, b.y, b.object, b.k});
      if (b.contributes) contributing.insert({b.x, b.y, b.object, b.k});
    }
    contributingSamples += contributing.size();
    float alpha = 0.0f;
    for (const auto& p : expected.pixels) alpha = std::max(alpha, p.a);
    shown += alpha > 0.05f;
    for (const test::KernelVariant& v : test::kKernelVariants) {
      if (!v.runsHere()) continue;
      // Bricks 8, 16, 32 in turn over the scenes; tiles of 7 with bricks of 16.
      const int brick = 8 << (seed % 3);
      const SegmentedOptions o = v.options(brick, brick == 16 ? 7 : 16);
      SegmentedRenderer seg(o);
      std::vector<SampleRecord> rec;
      seg.setSampleRecorder(&rec);
      RenderStats st;
      const Image got = seg.render(scene, &st);
      EXPECT_LE(maxDiff(got, expected), 1e-4f) << v.name << ", brick " << brick;
      const std::set<SampleRecord> taken(rec.begin(), rec.end());
      EXPECT_EQ(taken.size(), rec.size()) << v.name << ": a sample was taken twice";
      EXPECT_TRUE(std::includes(all.begin(), all.end(), taken.begin(), taken.end()))
          << v.name << ": a sample the reference does not take";
      EXPECT_TRUE(std::includes(taken.begin(), taken.end(), contributing.begin(), contributing.end()))
          << v.name << ": a contributing sample was skipped";
      EXPECT_EQ(st.samples, rec.size()) << v.name;
      if (&v == &test::kKernelVariants[0])
        for (const auto& [name, value] : st.counters) packetScenes += name == "packet_brick_passes" && value > 0;
    }
  }
  // The generator must show something in most scenes, or the comparison says little.
  if (single < 0) {
    EXPECT_GE(shown, count / 2) << shown << " of " << count << " scenes show anything";
    EXPECT_GE(contributingSamples, std::size_t(count) * 100) << "too few contributing samples to compare";
    // The packet kernels must have run, or the comparison covers only the scalar ones.
    if (SegmentedRenderer::packetLanesAvailable() > 0) {
      EXPECT_GE(packetScenes, count / 2) << "the packet kernels ran in " << packetScenes << " scenes only";
    }
  }
}

namespace {

// One random edit of the kind the viewer makes between frames; returns what it changed.
std::string randomEdit(Rng& r, Scene& s, const SceneInfo& info) {
  const std::size_t n = std::size_t(r.integer(0, int(s.objects.size()) - 1));
  VObject& o = s.objects[n];
  const SourceInfo& si = info.sources[std::size_t(info.sourceOf[n])];
  switch (r.integer(0, 6)) {
    case 0:
      o.worldFromObject = translation(r.unit() * r.uni(0.0, 10.0)) * rotation(r.unit(), r.uni(0.0, 60.0)) * o.worldFromObject;
      return "moved o" + std::to_string(n);
    case 1:
      o.transfer = randomTransfer(r, si);
      return "transfer of o" + std::to_string(n);
    case 2:
      if (o.regions.empty()) return "nothing";
      o.regions[std::size_t(r.integer(0, int(o.regions.size()) - 1))].transfer = randomTransfer(r, si);
      return "region transfer of o" + std::to_string(n);
    case 3:
      if (o.clipPlanes.empty() || r.coin(0.5))
        o.clipPlanes.push_back({r.unit(), r.uni(-0.3, 0.7) * glm::length(si.halfExtent)});
      else
        o.clipPlanes.pop_back();
      return "clip planes of o" + std::to_string(n);
    case 4:
      s.render.stepMm = r.uni(0.2, 3.0);
      s.render.opacityUnitMm = r.uni(0.5, 4.0);
      return "step";
    case 5:
      o.visible = !o.visible;
      return "visibility of o" + std::to_string(n);
    default:
      s.camera.position = s.camera.target + (s.camera.position - s.camera.target) * r.uni(0.7, 1.3);
      s.camera.position += r.unit() * 0.2 * glm::length(s.camera.position - s.camera.target);
      return "camera";
  }
}

}  // namespace

// One renderer per kernel for a whole session of scenes and edits, as in the viewer: its caches
// (visibility per transfer function, clip planes and step; derived data per source) must give
// the reference image after every edit and for every new scene. Each scene is followed by its
// twin: the same grids, transfer functions and clip planes over other voxels, as when the next
// study is opened with the same preset; its sources may be allocated where the freed ones were.
TEST(SegmentedRandom, OneRendererAcrossScenesAndEdits) {
  const int count = envInt("VOBJ_RANDOM_SESSIONS", 60);
  SegmentedOptions packet, scalar;
  scalar.simd = false;
  scalar.brickCache = true;
  SegmentedRenderer segPacket(packet), segScalar(scalar);
  ReferenceRenderer ref;
  for (int n = 0; n < 2 * count; ++n) {
    const std::uint32_t seed = std::uint32_t(5000 + n / 2);
    std::string what;
    SceneInfo info;
    Scene scene = randomScene(seed, what, &info, std::uint32_t(n % 2));
    Rng r(seed * 7919u + 13u);
    std::string edits;
    for (int e = 0; e < (n % 2 == 0 ? 4 : 1); ++e) {
      if (e > 0) edits += (edits.empty() ? "" : ", ") + randomEdit(r, scene, info);
      SCOPED_TRACE(what + " | edits: " + edits);
      const Image expected = ref.render(scene);
      EXPECT_LE(maxDiff(segPacket.render(scene), expected), 1e-4f) << "packet kernels";
      EXPECT_LE(maxDiff(segScalar.render(scene), expected), 1e-4f) << "scalar kernels";
    }
  }
}
