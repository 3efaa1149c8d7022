// `vobj bench accuracy`: frame time against error. Each scene is rendered once by the
// double-precision ground truth (render/renderers/ground_truth.h: the renderers' emission-absorption model
// integrated exactly along every ray), cached on disk; then every option set at every step is
// timed (median of runs) and compared with it (RMSE, maximum error and PSNR on premultiplied
// RGBA). The points on the Pareto front of time against RMSE are marked; --plot draws them
// (scripts/plot-accuracy, python3-matplotlib). docs/accuracy.md has the numbers.
#if defined(VOBJ_HAVE_RENDER) && defined(VOBJ_HAVE_SCENE_IO)
#include <algorithm>
#include <chrono>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "bench.h"
#include "pareto.h"
#include "vobj/core/atomic_file.h"
#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/render/kernels/pre_integration.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/renderers/ground_truth.h"
#include "vobj/render/renderers/segmented_renderer.h"
#include "vobj/render/scene/presets.h"
#include "vobj/render/scene/scene_file.h"
#if defined(VOBJ_HAVE_IO) && __has_include("vobj/io/load.h")
#include "fusion_scene.h"
#define VOBJ_ACCURACY_WITH_IO 1
#endif

#ifndef VOBJ_ACCURACY_CACHE_DIR
#define VOBJ_ACCURACY_CACHE_DIR "out/ground-truth"
#endif
#ifndef VOBJ_ACCURACY_PLOT_SCRIPT
#define VOBJ_ACCURACY_PLOT_SCRIPT "scripts/plot-accuracy"
#endif

namespace vobj::bench {
namespace {

using namespace vobj::render;

struct Opts : StudyOpts {
  std::vector<std::string> scenes;  // empty: all
  std::vector<std::string> sets;    // empty: all
  std::string steps = "2,1,0.5,0.25";
  double todayStepMm = 0.5;
  int width = 160, height = 160;
  double tolerance = 1e-6;
  std::string cacheDir = VOBJ_ACCURACY_CACHE_DIR;
  bool noCache = false;
  std::string plot;
  std::string time = "cpu";  // what the front and the goal compare: "cpu" or "wall" median
};

// ------------------------------------------------------------------------------------------
// Scenes

struct BenchScene {
  std::string name;
  std::string what;  // data and classification, one line
  Scene scene;
  double voxelMm = 1.0;  // the finest spacing of the scene's sources: steps are in these
};

const std::vector<std::string> kSceneNames = {"ct-bone", "pet-threshold", "fusion", "overlap-clip"};

struct Box {
  dvec3 lo, hi;
  dvec3 centre() const { return 0.5 * (lo + hi); }
  dvec3 size() const { return hi - lo; }
};
Box worldBoxOf(const Volume& v) {
  Box b{dvec3(1e300), dvec3(-1e300)};
  const glm::ivec3 n = v.dims();
  for (int c = 0; c < 8; ++c) {
    const dvec3 ijk((c & 1) ? n.x - 0.5 : -0.5, (c & 2) ? n.y - 0.5 : -0.5, (c & 4) ? n.z - 0.5 : -0.5);
    const dvec3 p = v.worldPosition(ijk);
    b.lo = glm::min(b.lo, p);
    b.hi = glm::max(b.hi, p);
  }
  return b;
}
double finestSpacing(const Volume& v) {
  const dvec3 s = v.spacing();
  return std::min({s.x, s.y, s.z});
}

// A bone edge 40 HU wide: the transfer function jumps from clear to nearly opaque across a
// fraction of a voxel at a cortex, the hardest case for a sampled march.
TransferFunction sharpBone() {
  const glm::vec3 ivory(0.95f, 0.9f, 0.8f);
  return TransferFunction({{180.0f, ivory, 0.0f}, {220.0f, ivory, 0.9f}, {1500.0f, {1.0f, 1.0f, 0.97f}, 0.95f}});
}
// PET in SUV: nothing below 2.4, half opaque from 2.6 (a threshold 0.2 SUV wide).
TransferFunction steepPet() {
  return TransferFunction({{2.4f, {0.9f, 0.2f, 0.0f}, 0.0f},
                           {2.6f, {1.0f, 0.4f, 0.0f}, 0.5f},
                           {10.0f, {1.0f, 1.0f, 0.3f}, 0.9f}});
}

using Sources = FusionSources;
Sources loadSources(const Opts& o) { return loadFusionSources(o.data, o.synthetic); }

VObject objectOf(const std::string& id, const std::shared_ptr<DataSource>& src, TransferFunction tf) {
  VObject obj;
  obj.id = id;
  obj.source = src;
  obj.transfer = std::move(tf);
  return obj;
}

Scene sceneAround(const Box& box, dvec3 viewDir) {
  Scene s;
  s.camera = synth::framingCamera(box.centre(), 0.5 * std::max(box.size().x, box.size().z), viewDir);
  return s;
}

BenchScene makeScene(const std::string& name, const Sources& src) {
  const Box ctBox = worldBoxOf(src.ct->volume());
  BenchScene b;
  b.name = name;
  b.voxelMm = finestSpacing(src.ct->volume());
  if (name == "ct-bone") {
    b.scene = sceneAround(ctBox, {0, 1, 0});
    b.scene.objects = {objectOf("ct", src.ct, sharpBone())};
    b.what = "CT, bone edge 180-220 HU (alpha 0 to 0.9), shaded, from the front";
  } else if (name == "pet-threshold") {
    b.scene = sceneAround(worldBoxOf(src.pet->volume()), {0, 1, 0});
    VObject pet = objectOf("pet", src.pet, steepPet());
    pet.shading = false;
    b.scene.objects = {pet};
    b.voxelMm = finestSpacing(src.pet->volume());
    b.what = "PET, threshold SUV 2.4-2.6 (alpha 0 to 0.5), unshaded, from the front";
  } else if (name == "fusion") {
#ifdef VOBJ_ACCURACY_WITH_IO
    b.scene = apps::fusionScene(src.ct, src.pet, dmat4(1.0), false);
    b.what = "CT/PET fusion of vobj scene fusion (CT fusion + PET hot iron, intermixed)";
#else
    throw ArgumentError("--scenes fusion needs a build with io/ (vobj scene fusion)");
#endif
  } else if (name == "overlap-clip") {
    // Three objects overlapping in the middle of the body, each cut by its own clip plane, the
    // second one a turned copy of the CT, seen obliquely: intervals end inside every cell.
    const dvec3 c = ctBox.centre(), size = ctBox.size();
    b.scene = sceneAround(ctBox, glm::normalize(dvec3(0.35, 1.0, -0.25)));
    VObject soft = objectOf("soft", src.ct, makePreset("CT soft tissue", Histogram{}));
    soft.clipPlanes = {ClipPlane{{1.0, 0.0, 0.0}, c.x + 0.1 * size.x}};
    VObject bone = objectOf("bone", src.ct, sharpBone());
    bone.clipPlanes = {ClipPlane{{0.0, 0.0, -1.0}, -(c.z - 0.15 * size.z)}};
    bone.worldFromObject = translation(c) * rotation(dvec3(0, 0, 1), 12.0) * translation(-c);
    VObject pet = objectOf("pet", src.pet, makePreset("PET hot iron", Histogram{}));
    pet.shading = false;
    pet.material.emissive = glm::vec3(0.1f, 0.02f, 0.0f);
    pet.clipPlanes = {ClipPlane{{0.0, -1.0, 0.0}, -(c.y - 0.2 * size.y)}};
    b.scene.objects = {soft, bone, pet};
    b.what = "CT soft tissue (clipped x), CT bone edge turned 12 degrees (clipped z), PET hot iron (clipped y), oblique";
  } else {
    throw ArgumentError("--scenes: unknown scene '" + name + "'");
  }
  return b;
}

// ------------------------------------------------------------------------------------------
// Option sets: how a frame is rendered, each measured at every step.

struct OptionSet {
  std::string name;
  std::string summary;
  std::string renderer = "segmented";
  bool exactBoundaries = false;
  bool preIntegration = false;
  int preIntegrationSize = PreIntegrationTable::defaultSize;
  bool opacityCorrection = true;
  bool gradientRecords = true;
  bool earlyTermination = true;  // the scene's threshold; false: every ray runs to its end
};

const std::vector<OptionSet>& optionSets() {
  static const std::vector<OptionSet> all = [] {
    std::vector<OptionSet> v(8);
    v[0].name = "default", v[0].summary = "segmented renderer as shipped: opacity corrected, gradient records";
    v[1].name = "exact", v[1].summary = "exact boundaries (render.exact_boundaries)", v[1].exactBoundaries = true;
    v[2].name = "no-correction",
    v[2].summary = "alpha taken as is per sample (opacity unit = step): no opacity correction",
    v[2].opacityCorrection = false;
    v[3].name = "on-the-fly", v[3].summary = "gradients and values gathered per sample, no gradient records",
    v[3].gradientRecords = false;
    v[4].name = "no-termination", v[4].summary = "no early ray termination (the ground truth has none)",
    v[4].earlyTermination = false;
    v[5].name = "reference", v[5].summary = "brute-force reference renderer", v[5].renderer = "reference";
    v[6].name = "pre-integrated", v[6].summary = "pre-integrated transfer functions (render.pre_integration)",
    v[6].preIntegration = true;
    v[7].name = "pre-integrated-512", v[7].summary = "pre-integration with 512 x 512 tables (render.pre_integration_size)",
    v[7].preIntegration = true, v[7].preIntegrationSize = 512;
    return v;
  }();
  return all;
}

std::unique_ptr<Renderer> rendererFor(const OptionSet& set) {
  if (set.renderer != "segmented") return makeRenderer(set.renderer);
  SegmentedOptions so;
  so.gradientRecords = set.gradientRecords;
  so.recordsFromFirstUse = true;  // steady frames: the warm-up frame fills every record
  return std::make_unique<SegmentedRenderer>(so);
}

Scene configured(const Scene& base, const OptionSet& set, double stepMm) {
  Scene s = base;
  s.render.stepMm = stepMm;
  s.render.exactBoundaries = set.exactBoundaries;
  s.render.preIntegration = set.preIntegration;
  s.render.preIntegrationSize = set.preIntegrationSize;
  // Without correction each sample composites the transfer function's alpha as is: the same as
  // correcting to an opacity unit of one step.
  if (!set.opacityCorrection) s.render.opacityUnitMm = stepMm;
  if (!set.earlyTermination) s.render.earlyTermination = 1.0f;
  return s;
}

// ------------------------------------------------------------------------------------------
// Ground truth, cached on disk under a hash of everything it depends on.

struct Fnv {
  std::uint64_t h = 1469598103934665603ull;
  void add(const void* p, std::size_t n) {
    const auto* b = static_cast<const unsigned char*>(p);
    for (std::size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  }
  void add(const std::string& s) { add(s.data(), s.size()); }
};

std::string hex(std::uint64_t v) {
  char b[17];
  std::snprintf(b, sizeof b, "%016" PRIx64, v);
  return b;
}

std::uint64_t volumeHash(const Volume& v) {
  Fnv f;
  const auto bytes = v.rawBytes();
  f.add(bytes.data(), bytes.size());
  const glm::ivec3 d = v.dims();
  f.add(&d, sizeof d);
  const dmat4 m = v.worldFromVoxel();
  f.add(&m, sizeof m);
  f.add(&v.rescaleSlope, sizeof v.rescaleSlope);
  f.add(&v.rescaleIntercept, sizeof v.rescaleIntercept);
  f.add(toJsonName(v.type()));
  return f.h;
}

// The scene as its JSON (every object, transfer function, clip plane, camera, light and the
// image size), each source named by a hash of its voxels, plus the ground truth's settings.
std::string groundTruthKey(const Scene& scene, const GroundTruthSettings& gs) {
  Scene s = scene;
  s.render.stepMm = 1.0;  // not used by the ground truth
  s.render.exactBoundaries = false;
  s.render.threads = 0;
  std::vector<SourceSpec> specs;
  std::vector<const DataSource*> seen;
  for (const VObject& o : s.objects) {
    if (std::find(seen.begin(), seen.end(), o.source.get()) != seen.end()) continue;
    seen.push_back(o.source.get());
    SourceSpec spec;
    spec.id = o.source->id();
    spec.path = "voxels-" + hex(volumeHash(o.source->volume())) +
                (o.source->labels() ? "-labels-" + hex(volumeHash(*o.source->labels())) : "");
    specs.push_back(spec);
  }
  s.sources.clear();
  Fnv f;
  // Bump the version when the ground truth's integrator changes what it computes.
  // Render settings the ground truth does not depend on are left out, so the cache stays valid
  // when they are added.
  json doc = json::parse(sceneToJson(s, specs));
  for (const char* key : {"pre_integration", "pre_integration_size"}) doc["render"].erase(key);
  doc["render"]["interaction"].erase("budget_ms");
  f.add("vobj ground truth 1\n" + doc.dump(2) + "\n");
  char b[96];
  std::snprintf(b, sizeof b, "\ntolerance %.17g depth %d", gs.tolerance, gs.maxDepth);
  f.add(b);
  return hex(f.h);
}

constexpr char kMagic[8] = {'V', 'O', 'B', 'J', 'G', 'T', '1', '\n'};

bool readCached(const fs::path& file, Image& img) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return false;
  char magic[8] = {};
  std::int32_t wh[2] = {0, 0};
  in.read(magic, 8);
  in.read(reinterpret_cast<char*>(wh), sizeof wh);
  if (!in || std::memcmp(magic, kMagic, 8) != 0 || wh[0] != img.width || wh[1] != img.height) return false;
  in.read(reinterpret_cast<char*>(img.pixels.data()), std::streamsize(img.pixels.size() * sizeof(glm::vec4)));
  return bool(in);
}

void writeCached(const fs::path& file, const Image& img) {
  std::string bytes(kMagic, 8);
  const std::int32_t wh[2] = {img.width, img.height};
  bytes.append(reinterpret_cast<const char*>(wh), sizeof wh);
  bytes.append(reinterpret_cast<const char*>(img.pixels.data()), img.pixels.size() * sizeof(glm::vec4));
  fs::create_directories(file.parent_path());
  writeFileAtomically(file, bytes);
}

struct Truth {
  Image image;
  bool cached = false;
  double ms = 0.0;
  GroundTruthStats stats;
  fs::path file;
};

Truth groundTruth(const BenchScene& b, const Opts& o) {
  GroundTruthSettings gs;
  gs.tolerance = o.tolerance;
  Truth t;
  t.image = Image(b.scene.render.width, b.scene.render.height);
  t.file = fs::path(o.cacheDir) / (b.name + "-" + std::to_string(t.image.width) + "x" +
                                   std::to_string(t.image.height) + "-" + groundTruthKey(b.scene, gs) + ".gt");
  if (!o.noCache && readCached(t.file, t.image)) {
    t.cached = true;
    return t;
  }
  const auto t0 = std::chrono::steady_clock::now();
  t.image = renderGroundTruth(b.scene, gs, &t.stats);
  t.ms = msSince(t0);
  if (!o.noCache) writeCached(t.file, t.image);
  return t;
}

// ------------------------------------------------------------------------------------------

std::vector<double> parseSteps(const std::string& text) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    std::size_t used = 0;
    double v = 0.0;
    try {
      v = std::stod(item, &used);
    } catch (const std::exception&) {
      used = 0;
    }
    if (used != item.size() || !(v > 0.0) || !std::isfinite(v))
      throw ArgumentError("--steps: not a positive number of voxels: '" + item + "'");
    out.push_back(v);
  }
  if (out.empty()) throw ArgumentError("--steps: no steps given");
  return out;
}

json phasesOf(const RenderStats& s) {
  json j = json::object();
  for (const auto& [name, ms] : s.phaseMs) j[name] = ms;
  return j;
}

json finiteOrNull(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::string firstLine(const char* path) {
  std::ifstream in(path);
  std::string line, out;
  while (std::getline(in, line))
    if (line.rfind("model name", 0) == 0) return line.substr(line.find(':') + 2);
  return out;
}
std::string loadAverage() {
  std::ifstream in("/proc/loadavg");
  double a = 0, b = 0, c = 0;
  in >> a >> b >> c;
  char s[64];
  std::snprintf(s, sizeof s, "%.2f %.2f %.2f", a, b, c);
  return s;
}

struct Point {
  const OptionSet* set = nullptr;
  std::string label;  // the set's name, or "today" for today's default
  double stepVoxels = 0.0, stepMm = 0.0;
  std::unique_ptr<Renderer> renderer;
  Scene scene;
  Timings time;
  RenderStats stats;
  FloatDifference diff;
};

json runScene(const BenchScene& b, const std::vector<const OptionSet*>& sets, const std::vector<double>& steps,
              const Opts& o) {
  std::printf("\n%s: %s\n  %s, %dx%d, steps in voxels of %.3g mm\n", b.name.c_str(), b.what.c_str(),
              "ground truth", b.scene.render.width, b.scene.render.height, b.voxelMm);
  std::fflush(stdout);
  const Truth truth = groundTruth(b, o);
  if (truth.cached)
    std::printf("  ground truth: cached %s\n", truth.file.string().c_str());
  else
    std::printf("  ground truth: %.1f s, %.2f M pieces, %.1f M evaluations, saved %s\n", truth.ms * 1e-3,
                double(truth.stats.pieces) * 1e-6, double(truth.stats.evaluations) * 1e-6,
                o.noCache ? "(--no-cache: not saved)" : truth.file.string().c_str());

  // What the pre-integration tables of the scene's objects cost, at a step of one voxel.
  json tables = json::array();
  for (const int size : {PreIntegrationTable::defaultSize, 512}) {
    double ms = 0.0;
    std::size_t bytes = 0;
    int count = 0;
    for (const VObject& obj : b.scene.objects) {
      if (!obj.visible || !obj.source) continue;
      const auto range = obj.source->volume().valueRange();
      std::vector<const TransferFunction*> fns{&obj.transfer};
      for (const Region& r : obj.regions) fns.push_back(&r.transfer);
      for (const TransferFunction* fn : fns) {
        const auto t0 = std::chrono::steady_clock::now();
        const PreIntegrationTable t(*fn, range.first, range.second, b.voxelMm, b.scene.render.opacityUnitMm, size);
        ms += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        bytes += t.bytes();
        ++count;
      }
    }
    std::printf("  pre-integration tables %dx%d: %d, %.2f MB, built in %.1f ms\n", size, size, count,
                double(bytes) / 1048576.0, ms);
    tables.push_back({{"size", size}, {"tables", count}, {"bytes", bytes}, {"build_ms", ms}});
  }

  std::vector<Point> points;
  for (const OptionSet* set : sets) {
    for (const double sv : steps) {
      Point p;
      p.set = set, p.label = set->name, p.stepVoxels = sv, p.stepMm = sv * b.voxelMm;
      points.push_back(std::move(p));
    }
  }
  // Today's default: the shipped settings at the shipped step, whatever the voxel size.
  for (const OptionSet* set : sets)
    if (set->name == "default") {
      Point p;
      p.set = set, p.label = "today", p.stepMm = o.todayStepMm, p.stepVoxels = o.todayStepMm / b.voxelMm;
      points.push_back(std::move(p));
    }
  // Warm-up frames build what a renderer keeps between frames (bricks, octrees, records) and
  // give the image; the timed frames then run the points in turn, so drifting load hits all.
  for (Point& p : points) {
    p.renderer = rendererFor(*p.set);
    p.scene = configured(b.scene, *p.set, p.stepMm);
    p.renderer->render(p.scene);
    const Image img = p.renderer->render(p.scene, &p.stats);
    p.diff = compareFloat(img, truth.image);
  }
  for (int r = 0; r < o.runs; ++r)
    for (Point& p : points) p.time.run([&] { p.renderer->render(p.scene); });

  // CPU time of the process by default: on a machine shared with other work the wall time of a
  // frame of tens of milliseconds varies by 2x between runs, its CPU time much less.
  const auto frameMs = [&](const Point& p) { return o.time == "wall" ? p.time.wallMedian() : p.time.cpuMedian(); };
  std::vector<apps::TimeError> te;
  for (const Point& p : points) te.push_back({frameMs(p), p.diff.rmse});
  const std::vector<bool> front = apps::paretoFront(te);

  std::printf("  %-14s %8s %8s %10s %10s %10s %11s %11s %8s %6s\n", "set", "step vx", "step mm", "median ms",
              "cpu ms", "M samples", "RMSE", "max abs", "PSNR dB", "front");
  json jp = json::array();
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Point& p = points[i];
    std::printf("  %-14s %8.3g %8.3g %10.1f %10.1f %10.2f %11.3g %11.3g %8.1f %6s\n", p.label.c_str(), p.stepVoxels,
                p.stepMm, p.time.wallMedian(), p.time.cpuMedian(), double(p.stats.samples) * 1e-6, p.diff.rmse,
                p.diff.maxAbs, p.diff.psnr, front[i] ? "*" : "");
    jp.push_back({{"set", p.label},
                  {"renderer", p.set->renderer},
                  {"exact_boundaries", p.set->exactBoundaries},
                  {"pre_integration", p.set->preIntegration},
                  {"pre_integration_size", p.set->preIntegration ? json(p.set->preIntegrationSize) : json(nullptr)},
                  {"opacity_correction", p.set->opacityCorrection},
                  {"gradient_records", p.set->renderer == "segmented" && p.set->gradientRecords},
                  {"early_termination", p.set->earlyTermination},
                  {"step_voxels", p.stepVoxels},
                  {"step_mm", p.stepMm},
                  {"median_ms", p.time.wallMedian()},
                  {"median_cpu_ms", p.time.cpuMedian()},
                  {"runs_ms", p.time.wall},
                  {"frame_ms", frameMs(p)},
                  {"samples", p.stats.samples},
                  {"phases_ms", phasesOf(p.stats)},
                  {"rmse", p.diff.rmse},
                  {"max_abs", p.diff.maxAbs},
                  {"psnr_db", finiteOrNull(p.diff.psnr)},
                  {"pareto", bool(front[i])}});
  }
  json js = {{"name", b.name},
             {"description", b.what},
             {"voxel_mm", b.voxelMm},
             {"width", b.scene.render.width},
             {"height", b.scene.render.height},
             {"early_termination", b.scene.render.earlyTermination},
             {"ground_truth",
              {{"cached", truth.cached},
               {"file", truth.file.string()},
               {"ms", truth.cached ? json(nullptr) : json(truth.ms)},
               {"pieces", truth.cached ? json(nullptr) : json(truth.stats.pieces)},
               {"evaluations", truth.cached ? json(nullptr) : json(truth.stats.evaluations)}}},
             {"pre_integration_tables", tables},
             {"points", jp}};
  // The goal in numbers: at most today's error, how much faster than today's default.
  const auto today = std::find_if(points.begin(), points.end(), [](const Point& p) { return p.label == "today"; });
  if (today != points.end()) {
    const Point* best = &*today;
    for (std::size_t i = 0; i < points.size(); ++i)
      if (front[i] && points[i].diff.rmse <= today->diff.rmse && te[i].time < frameMs(*best)) best = &points[i];
    const double speedup = frameMs(*today) / std::max(1e-9, frameMs(*best));
    std::printf("  at today's RMSE (%.3g, step %.3g mm, %.1f %s ms): fastest on the front is %s at %.3g voxels, "
                "%.1f ms (RMSE %.3g): %.2fx\n",
                today->diff.rmse, today->stepMm, frameMs(*today), o.time.c_str(), best->label.c_str(), best->stepVoxels,
                frameMs(*best), best->diff.rmse, speedup);
    js["at_today_error"] = {{"today_ms", frameMs(*today)},
                            {"today_rmse", today->diff.rmse},
                            {"fastest_set", best->label},
                            {"fastest_step_voxels", best->stepVoxels},
                            {"fastest_ms", frameMs(*best)},
                            {"fastest_rmse", best->diff.rmse},
                            {"speedup", speedup}};
  }
  std::fflush(stdout);
  return js;
}

int plot(const std::string& jsonPath, const std::string& png) {
  const char* env = std::getenv("VOBJ_PYTHON");
  const std::string python = env && *env ? env : "/usr/bin/python3";
  const std::string script = VOBJ_ACCURACY_PLOT_SCRIPT;
  const auto quoted = [](const std::string& s) {
    std::string q = "'";
    for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
    return q + "'";
  };
  const auto noPlot = [&](const std::string& why) {
    std::fprintf(stderr, "vobj bench accuracy: no plot written (%s); the results are in %s\n", why.c_str(),
                 jsonPath.c_str());
    return 0;
  };
  if (!fs::exists(script)) return noPlot("the plotting script " + script + " is not there");
  if (std::system((quoted(python) + " -c 'import matplotlib' >/dev/null 2>&1").c_str()) != 0)
    return noPlot(python + " with matplotlib is needed: apt-get install python3-matplotlib");
  if (std::system((quoted(python) + " " + quoted(script) + " " + quoted(jsonPath) + " " + quoted(png)).c_str()) != 0)
    return noPlot(script + " failed");
  return 0;
}

int runAccuracy(Opts o) {
  const std::vector<double> steps = parseSteps(o.steps);
  if (o.width < 1 || o.height < 1 || o.width > 4096 || o.height > 4096)
    throw ArgumentError("--width/--height: 1 to 4096 pixels");
  if (!(o.tolerance > 0.0)) throw ArgumentError("--tolerance must be positive");
  if (!(o.todayStepMm > 0.0)) throw ArgumentError("--today-step must be positive");
  if (o.time != "cpu" && o.time != "wall") throw ArgumentError("--time: '" + o.time + "' is not one of cpu|wall");
  std::vector<const OptionSet*> sets;
  for (const OptionSet& s : optionSets())
    if (o.sets.empty() || std::find(o.sets.begin(), o.sets.end(), s.name) != o.sets.end()) sets.push_back(&s);
  for (const std::string& n : o.sets)
    if (std::none_of(optionSets().begin(), optionSets().end(), [&](const OptionSet& s) { return s.name == n; })) {
      std::string known;
      for (const OptionSet& s : optionSets()) known += (known.empty() ? "" : ", ") + s.name;
      throw ArgumentError("--sets: unknown option set '" + n + "' (known: " + known + ")");
    }
  const std::vector<std::string> names = o.scenes.empty() ? kSceneNames : o.scenes;
  for (const std::string& n : names)
    if (std::find(kSceneNames.begin(), kSceneNames.end(), n) == kSceneNames.end()) {
      std::string known;
      for (const auto& k : kSceneNames) known += (known.empty() ? "" : ", ") + k;
      throw ArgumentError("--scenes: unknown scene '" + n + "' (known: " + known + ")");
    }
  if (!o.plot.empty() && o.json.empty()) o.json = fs::path(o.plot).replace_extension(".json").string();

  const int threads = o.threads > 0 ? o.threads : defaultThreadCount();
  const Sources src = loadSources(o);
  const std::string loadStart = loadAverage();
  std::printf("accuracy benchmark: %s\n%dx%d, %d threads, median of %d runs, ground truth tolerance %.3g per ray, "
              "load average %s\n",
              src.what.c_str(), o.width, o.height, threads, o.runs, o.tolerance, loadStart.c_str());
  json out = {{"benchmark", "accuracy"},
              {"data", src.what},
              {"machine",
               {{"cpu", firstLine("/proc/cpuinfo")},
                {"hardware_threads", int(std::thread::hardware_concurrency())},
                {"load_average_start", loadStart}}},
              {"threads", threads},
              {"runs", o.runs},
              {"steps_voxels", steps},
              {"today_step_mm", o.todayStepMm},
              {"frame_time", o.time == "wall" ? "median wall time" : "median CPU time of the process (all threads)"},
              {"ground_truth_tolerance", o.tolerance},
              {"metrics",
               "premultiplied RGBA (background not included), all four channels, against the ground truth "
               "(render/renderers/ground_truth.h); PSNR = 20 log10(1 / RMSE); Pareto front of frame_ms against rmse"},
              {"sets", json::array()},
              {"scenes", json::array()}};
  for (const OptionSet* s : sets) out["sets"].push_back({{"name", s->name}, {"summary", s->summary}});
  for (const std::string& n : names) {
    BenchScene b = makeScene(n, src);
    b.scene.render.width = o.width;
    b.scene.render.height = o.height;
    b.scene.render.threads = threads;
    out["scenes"].push_back(runScene(b, sets, steps, o));
  }
  out["machine"]["load_average_end"] = loadAverage();
  std::printf("load average at the end: %s\n", loadAverage().c_str());
  writeJson(o.json, out);
  if (!o.plot.empty()) return plot(o.json, o.plot);
  return 0;
}

const Registrar reg{
    "accuracy", "frame time against error to the double-precision ground truth, per option set and step",
    [](CLI::App& sub) {
      auto o = std::make_shared<Opts>();
      sub.add_option("--scenes", o->scenes, "scenes (default all: ct-bone pet-threshold fusion overlap-clip)");
      sub.add_option("--sets", o->sets, "option sets (default all: default exact no-correction on-the-fly no-termination reference pre-integrated pre-integrated-512)");
      sub.add_option("--steps", o->steps, "comma-separated sample steps in voxels of the finest spacing (2,1,0.5,0.25)");
      sub.add_option("--today-step", o->todayStepMm, "the shipped default step in mm, measured as 'today' (0.5)");
      addStudyOptions(sub, *o);
      sub.add_option("--width", o->width, "image width (160)");
      sub.add_option("--height", o->height, "image height (160)");
      sub.add_option("--tolerance", o->tolerance, "ground truth: absolute error per ray and channel (1e-6)");
      sub.add_option("--cache-dir", o->cacheDir, "folder of cached ground-truth images (the build's out/ground-truth)");
      sub.add_flag("--no-cache", o->noCache, "compute the ground truth again and do not save it");
      sub.add_option("--time", o->time, "frame time of the front: cpu (process CPU, default) or wall median");
      sub.add_option("--plot", o->plot, "PNG of time against error per scene (python3-matplotlib)");
      addCommonOptions(sub, *o, "timed frames per point (median)");
      return [o] { return runAccuracy(*o); };
    }};

}  // namespace
}  // namespace vobj::bench
#endif
