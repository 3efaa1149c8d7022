// `vobj bench overlap` and `vobj bench layout`: the segmented renderer measured against the
// reference (the paper's Figure 7) and bricked brick-wise traversal against linear per-ray
// traversal. Ratios measured in one run, medians of several renders; never asserted in tests.
// Numbers and commands: docs/performance.md, section "render".
// `vobj bench accuracy`: both renderers at several steps against the reference renderer at a very
// fine step (the yardstick; float, not double: its own error is measured against half that step).
// Numbers and command: docs/performance.md, section "accuracy".
#if defined(VOBJ_HAVE_RENDER)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.h"
#include "scene_sources.h"
#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#if __has_include("vobj/render/reference_renderer.h")
#include "vobj/render/reference_renderer.h"
#define VOBJ_BENCH_WITH_REFERENCE 1
#endif
#include "vobj/render/image_io.h"
#include "vobj/render/kernel_bound.h"
#include "vobj/render/renderer.h"
#include "vobj/render/scene_file.h"
#include "vobj/render/segmented_renderer.h"
#include "vobj/render/synthetic.h"
#if defined(VOBJ_HAVE_IO) && __has_include("vobj/io/load.h")
#include "vobj/io/load.h"
#define VOBJ_BENCH_WITH_IO 1
#endif

namespace {

using namespace vobj;
using namespace vobj::render;
using nlohmann::json;

struct Opts {
  std::string data = "../shared/data";
  std::string json;
  int width = 512, height = 512;
  int runs = 3;
  int threads = 0;
  double stepMm = 1.0;
  bool synthetic = false;
  bool ceiling = false;  // layout: the kernels' ceiling (small cache-resident volume, every sample shaded)
  std::vector<int> brickSizes{8, 16, 32};
  std::vector<std::string> views, modes;  // layout: subsets by name (empty: all)
  bool scalar = false;                    // overlap: segmented renderer without the packet kernel
  int brick = 0;                          // overlap: segmented brick size (0: the default)
  int tile = 0;                           // overlap, layout: screen tile edge (0: the default)
  // accuracy
  std::string scene;                  // scene file; "" = synthetic torso
  std::string steps = "0.25,0.5,1,2";  // mm
  double fineStepMm = 0.05;
  bool fineCheck = true;  // also render the yardstick at fineStep / 2 and report the difference
  int accWidth = 0, accHeight = 0;     // 0: the scene's (synthetic: 256 x 256)
  // bound
  std::uint64_t boundSteps = 4000000;
  std::vector<int> boundBricks{16, 16, 4};
};

double msSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}
// CPU time of the whole process (all threads): on the shared 2-core machine wall time includes
// whatever other sessions run, CPU time mostly does not. Both are reported.
double processCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return double(ts.tv_sec) * 1e3 + double(ts.tv_nsec) * 1e-6;
}
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : (v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]));
}
double counter(const RenderStats& s, const std::string& name) {
  for (const auto& [k, v] : s.counters)
    if (k == name) return v;
  return 0.0;
}
double phase(const RenderStats& s, const std::string& name) {
  for (const auto& [k, v] : s.phaseMs)
    if (k == name) return v;
  return 0.0;
}

// The CT of the benchmark: the ACRIN CT, else a generated CT phantom series, else the synthetic
// torso. `what` says which.
std::shared_ptr<DataSource> loadCt(const Opts& o, std::string& what) {
  namespace fs = std::filesystem;
#ifdef VOBJ_BENCH_WITH_IO
  if (!o.synthetic) {
    const std::vector<fs::path> candidates = {fs::path(o.data) / "acrin-nsclc-fdg-pet" / "CT",
                                              fs::path("sample_data/out/phantoms")};
    for (const fs::path& p : candidates) {
      if (!fs::exists(p)) continue;
      try {
        std::vector<Volume> v = io::load(p);
        if (v.empty()) continue;
        what = p.string();
        return std::make_shared<DataSource>("ct", std::make_shared<const Volume>(std::move(v.front())));
      } catch (const Error& e) {
        std::fprintf(stderr, "bench: cannot load %s (%s), trying the next CT\n", p.string().c_str(),
                     e.what());
      }
    }
  }
#endif
  what = "synthetic torso CT 256x192x160 at 1.5 mm";
  return synth::makeSource("ct", synth::makeTorsoCt({256, 192, 160}, {1.5, 1.5, 1.5}));
}

// Two objects on one CT moved apart along x so that their boxes overlap by `overlap` of the box
// width, seen from the front; one camera for all overlaps (framing the 0% case).
Scene overlapScene(const std::shared_ptr<DataSource>& ct, double overlap, const Opts& o) {
  Scene s;
  s.sources.push_back(ct);
  const Volume& v = ct->volume();
  const dvec3 lo = transformPoint(v.worldFromVoxel(), dvec3(-0.5)),
              hi = transformPoint(v.worldFromVoxel(), dvec3(v.dims()) - 0.5);
  const dvec3 centre = 0.5 * (lo + hi), extent = glm::abs(hi - lo);
  const double shift = (1.0 - overlap) * extent.x;
  for (int i = 0; i < 2; ++i) {
    VObject obj;
    obj.id = i == 0 ? "left" : "right";
    obj.source = ct;
    obj.transfer = synth::ctTransfer();
    if (i == 1) {
      std::vector<TransferPoint> pts = obj.transfer.points();
      for (auto& p : pts) p.rgb = glm::vec3(p.rgb.b, p.rgb.g, p.rgb.r);  // the second one bluish
      obj.transfer = TransferFunction(pts);
    }
    obj.worldFromObject = translation(dvec3((i == 0 ? -0.5 : 0.5) * shift, 0.0, 0.0) - centre);
    s.objects.push_back(obj);
  }
  const double radius = 0.5 * glm::length(dvec3(2.0 * extent.x, extent.y, extent.z));
  s.camera = synth::framingCamera(dvec3(0.0), radius, dvec3(0.0, 1.0, 0.0));
  s.render.width = o.width;
  s.render.height = o.height;
  s.render.stepMm = o.stepMm;
  s.render.threads = o.threads;
  return s;
}

void writeJson(const Opts& o, const json& j) {
  if (o.json.empty()) return;
  std::ofstream f(o.json);
  if (!f) throw IoError("cannot write", {o.json});
  f << j.dump(2) << "\n";
  std::printf("wrote %s\n", o.json.c_str());
}

// Differences of two premultiplied float images over all four channels, accumulated in double.
struct FloatDifference {
  double rmse = 0.0;
  double maxAbs = 0.0;
  double psnr = 0.0;  // 20 log10(1 / rmse), peak 1 (premultiplied values are in [0, 1]); inf when equal
};
FloatDifference compareFloat(const Image& a, const Image& b) {
  if (a.width != b.width || a.height != b.height) throw ArgumentError("image sizes differ");
  double sum = 0.0, mx = 0.0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i)
    for (int c = 0; c < 4; ++c) {
      const double d = double(a.pixels[i][c]) - double(b.pixels[i][c]);
      sum += d * d;
      mx = std::max(mx, std::abs(d));
    }
  FloatDifference r;
  r.rmse = std::sqrt(sum / std::max<double>(1.0, 4.0 * double(a.pixels.size())));
  r.maxAbs = mx;
  r.psnr = r.rmse > 0.0 ? 20.0 * std::log10(1.0 / r.rmse) : std::numeric_limits<double>::infinity();
  return r;
}
int runOverlap(const Opts& o) {
#ifndef VOBJ_BENCH_WITH_REFERENCE
  (void)o;
  std::fprintf(stderr, "vobj bench overlap: built without the reference renderer\n");
  return 1;
#else
  std::string what;
  const auto ct = loadCt(o, what);
  const int threads = o.threads > 0 ? o.threads : defaultThreadCount();
  std::printf("overlap benchmark: %s (%dx%dx%d), %dx%d, step %.2f mm, %d threads, median of %d\n",
              what.c_str(), ct->volume().dims().x, ct->volume().dims().y, ct->volume().dims().z, o.width,
              o.height, o.stepMm, threads, o.runs);
  json out = {{"benchmark", "overlap"}, {"data", what},       {"width", o.width}, {"height", o.height},
              {"step_mm", o.stepMm},    {"threads", threads}, {"runs", o.runs},   {"cases", json::array()}};
  ReferenceRenderer ref;
  SegmentedOptions so;
  so.simd = !o.scalar;
  if (o.brick > 0) so.brickSize = o.brick;
  if (o.tile > 0) so.tileSize = o.tile;
  out["segmented_tile_size"] = so.tileSize;
  out["segmented_brick_size"] = so.brickSize;
  SegmentedRenderer seg(so);
  const std::string kernel = so.simd ? SegmentedRenderer::packetKernelName() : "scalar";
  out["segmented_kernel"] = kernel;
  std::printf("segmented renderer's kernels (mono and multi segments): %s, bricks of %d^3\n", kernel.c_str(), so.brickSize);
  std::printf("%8s %12s %10s %10s %8s %10s %10s %8s %10s %10s\n", "overlap", "multi/total", "ref ms",
              "seg ms", "speedup", "ref cpu", "seg cpu", "cpu x", "max diff", "setup ms");
  for (const double overlap : {0.0, 0.05, 0.10, 0.25, 0.50, 1.0}) {
    const Scene s = overlapScene(ct, overlap, o);
    // Warm-up: builds bricks, octrees and visibility once (reported as setup), warms caches.
    const auto tw = std::chrono::steady_clock::now();
    RenderStats st;
    const Image a = seg.render(s, &st);
    const double setupMs = msSince(tw);
    RenderStats rst;
    const Image b = ref.render(s, &rst);
    const double diff = compareFloat(a, b).maxAbs;
    std::vector<double> tr, ts, cr, cs;
    for (int r = 0; r < o.runs; ++r) {  // interleaved, so drift in machine load hits both
      auto t = std::chrono::steady_clock::now();
      double c = processCpuMs();
      ref.render(s);
      tr.push_back(msSince(t));
      cr.push_back(processCpuMs() - c);
      t = std::chrono::steady_clock::now();
      c = processCpuMs();
      seg.render(s, &st);
      ts.push_back(msSince(t));
      cs.push_back(processCpuMs() - c);
    }
    const double mono = counter(st, "mono_length"), multi = counter(st, "multi_length");
    const double ratio = multi / std::max(1.0, mono + multi);
    const double rm = median(tr), sm = median(ts), rc = median(cr), sc = median(cs);
    std::printf("%7.0f%% %12.3f %10.1f %10.1f %7.2fx %10.1f %10.1f %7.2fx %10.2g %10.1f\n", overlap * 100.0,
                ratio, rm, sm, rm / sm, rc, sc, rc / sc, diff, setupMs);
    std::printf(
        "         samples ref %.1fM seg %.1fM (mono %.1fM multi %.1fM, contributing %.1fM); seg phases: "
        "segmentation %.0f mono %.0f multi %.0f compositing %.1f ms\n",
        rst.samples * 1e-6, st.samples * 1e-6, st.monoSamples * 1e-6, st.multiSamples * 1e-6,
        counter(st, "contributing_samples") * 1e-6, phase(st, "segmentation"), phase(st, "mono"),
        phase(st, "multi"), phase(st, "compositing"));
    out["cases"].push_back({{"overlap", overlap},
                            {"reference_samples", rst.samples},
                            {"multi_length_ratio", ratio},
                            {"reference_ms", rm},
                            {"segmented_ms", sm},
                            {"speedup", rm / sm},
                            {"reference_cpu_ms", rc},
                            {"segmented_cpu_ms", sc},
                            {"cpu_speedup", rc / sc},
                            {"reference_cpu_runs_ms", cr},
                            {"segmented_cpu_runs_ms", cs},
                            {"max_abs_diff", diff},
                            {"reference_runs_ms", tr},
                            {"segmented_runs_ms", ts},
                            {"segmented_first_frame_ms", setupMs},
                            {"mono_samples", st.monoSamples},
                            {"multi_samples", st.multiSamples},
                            {"phase_ms",
                             {{"segmentation", phase(st, "segmentation")},
                              {"mono", phase(st, "mono")},
                              {"multi", phase(st, "multi")},
                              {"compositing", phase(st, "compositing")}}}});
  }
  writeJson(o, out);
  return 0;
#endif
}

int runLayout(const Opts& o) {
  std::string what;
  // --ceiling: a 64^3 int16 field (bricked voxels 0.5 MiB, gradient records 2 MiB: cache
  // resident) of smooth waves and noise, with a transfer function of small non-zero opacity
  // everywhere (below), so every sample is taken, classified and shaded and no ray terminates: the
  // kernels' rate without the CT's empty space, zero-alpha samples and memory misses.
  const auto field = [](const dvec3& p) {
    return 400.0 * std::sin(p.x / 5.0) * std::cos(p.y / 7.0) + 300.0 * std::sin(p.z / 4.0) +
           50.0 * synth::hashNoise(int(std::floor(p.x)), int(std::floor(p.y)), int(std::floor(p.z)), 1u);
  };
  const auto ct = o.ceiling
                      ? synth::makeSource("field", synth::makeVolume({64, 64, 64}, {1.0, 1.0, 1.0}, VoxelType::Int16, field))
                      : loadCt(o, what);
  if (o.ceiling) what = "ceiling: 64^3 int16 field, every sample shaded";
  const int threads = o.threads > 0 ? o.threads : defaultThreadCount();
  std::printf("layout benchmark: %s, one object, %dx%d, step %.2f mm, %d threads, median of %d\n",
              what.c_str(), o.width, o.height, o.stepMm, threads, o.runs);
  Scene s = overlapScene(ct, 1.0, o);
  s.objects.resize(1);
  if (o.ceiling) {
    s.objects[0].transfer = TransferFunction({{-2000.0f, glm::vec3(0.8f, 0.6f, 0.5f), 0.0005f},
                                              {2000.0f, glm::vec3(0.8f, 0.6f, 0.5f), 0.0015f}});
    s.objects[0].regions.clear();
  }
  s.objects[0].worldFromObject =
      translation(-0.5 * (transformPoint(ct->volume().worldFromVoxel(), dvec3(-0.5)) +
                          transformPoint(ct->volume().worldFromVoxel(), dvec3(ct->volume().dims()) - 0.5)));
  const Volume& v = ct->volume();
  const double radius = 0.5 * glm::length(dvec3(v.dims()) * v.spacing());
  const std::vector<std::pair<std::string, dvec3>> views = {
      {"+x", {1, 0, 0}},    {"-x", {-1, 0, 0}},    {"+y", {0, 1, 0}},   {"-y", {0, -1, 0}},
      {"+z", {0, 0.02, 1}}, {"-z", {0, 0.02, -1}}, {"diag", {1, 1, 1}}, {"-diag", {-1, 0.7, -0.4}}};
  json out = {{"benchmark", "layout"}, {"data", what},       {"width", o.width}, {"height", o.height},
              {"step_mm", o.stepMm},   {"threads", threads}, {"runs", o.runs},   {"cases", json::array()}};
  struct Mode {
    std::string name;
    SegmentedOptions::Layout layout;
    SegmentedOptions::Traversal traversal;
    bool brickCache = false;
    bool simd = false;
    bool records = true;
    int lanes = 0;  // SegmentedOptions::simdLanes
  };
  const std::vector<Mode> modes = {
      {"linear/per-ray", SegmentedOptions::Layout::Linear, SegmentedOptions::Traversal::PerRay},
      {"bricked/per-ray", SegmentedOptions::Layout::Bricked, SegmentedOptions::Traversal::PerRay},
      {"bricked/brick-wise", SegmentedOptions::Layout::Bricked, SegmentedOptions::Traversal::BrickWise},
      {"bricked/brick-wise+cache", SegmentedOptions::Layout::Bricked, SegmentedOptions::Traversal::BrickWise, true},
      {"bricked/brick-wise+simd", SegmentedOptions::Layout::Bricked, SegmentedOptions::Traversal::BrickWise, false,
       true},
      {"bricked/brick-wise+avx512", SegmentedOptions::Layout::Bricked, SegmentedOptions::Traversal::BrickWise, false,
       true, true, 16},
      {"bricked/brick-wise+avx2", SegmentedOptions::Layout::Bricked, SegmentedOptions::Traversal::BrickWise, false,
       true, true, 8},
      {"bricked/brick-wise+simd+gather", SegmentedOptions::Layout::Bricked, SegmentedOptions::Traversal::BrickWise,
       false, true, false}};
  std::printf("%-7s %6s %-30s %9s %9s %12s %14s %14s\n", "view", "brick", "mode", "frame ms", "cpu ms",
              "mono cpu ms", "M samples/s/c", "M shaded/s/c");
  const auto wanted = [](const std::vector<std::string>& list, const std::string& name) {
    return list.empty() || std::find(list.begin(), list.end(), name) != list.end();
  };
  for (const auto& [vname, dir] : views) {
    if (!wanted(o.views, vname)) continue;
    s.camera = synth::framingCamera(dvec3(0.0), radius, dir);
    if (std::abs(dir.z) > 0.9) s.camera.up = dvec3(0.0, -1.0, 0.0);
    for (const int bsz : o.brickSizes)
      for (const Mode& m : modes) {
        if (!wanted(o.modes, m.name)) continue;
        SegmentedOptions so;
        so.brickSize = bsz;
        so.leafSize = std::min(4, bsz);
        so.layout = m.layout;
        so.traversal = m.traversal;
        so.brickCache = m.brickCache;
        so.simd = m.simd;
        so.gradientRecords = m.records;
        so.simdLanes = m.lanes;
        if (o.tile > 0) so.tileSize = o.tile;
        if (m.simd && !SegmentedRenderer::packetKernelAvailable()) continue;  // no AVX2 here
        // A narrower kernel only where +simd (the widest) is wider: otherwise it is +simd again.
        if (m.lanes > 0 && SegmentedRenderer::packetLanesAvailable() <= m.lanes) continue;
        SegmentedRenderer r(so);
        RenderStats st;
        r.render(s, &st);  // warm-up and one-time builds
        std::vector<double> frame, frameCpu, mono, segmentation;
        for (int i = 0; i < o.runs; ++i) {
          const auto t = std::chrono::steady_clock::now();
          const double c = processCpuMs();
          r.render(s, &st);
          frame.push_back(msSince(t));
          frameCpu.push_back(processCpuMs() - c);
          mono.push_back(phase(st, "mono"));
          segmentation.push_back(phase(st, "segmentation"));
        }
        // phase "mono" is worker CPU time summed over tiles / threads, so per core = samples / (ms *
        // threads).
        const double monoMs = median(mono) * threads;
        const double rate = double(st.monoSamples) / (monoMs * 1e3);
        const double shaded = counter(st, "contributing_samples") / (monoMs * 1e3);
        std::printf("%-7s %6d %-30s %9.1f %9.1f %12.1f %14.1f %14.1f\n", vname.c_str(), bsz, m.name.c_str(),
                    median(frame), median(frameCpu), monoMs, rate, shaded);
        out["cases"].push_back({{"view", vname},
                                {"brick_size", bsz},
                                {"mode", m.name},
                                {"frame_ms", median(frame)},
                                {"frame_cpu_ms", median(frameCpu)},
                                {"mono_thread_ms", monoMs},
                                {"segmentation_thread_ms", median(segmentation) * threads},
                                {"mono_samples", st.monoSamples},
                                {"contributing_samples", counter(st, "contributing_samples")},
                                {"packet_steps", counter(st, "packet_steps")},
                                {"packet_shade_calls", counter(st, "packet_shade_calls")},
                                {"packet_record_samples", counter(st, "packet_record_samples")},
                                {"packet_lanes", counter(st, "packet_lanes")},
                                {"leaf_samples_skipped", counter(st, "leaf_samples_skipped")},
                                {"nodes_skipped", counter(st, "nodes_skipped")},
                                {"bricks_skipped", counter(st, "bricks_skipped")},
                                {"mono_segments", counter(st, "mono_segments")},
                                {"msamples_per_s_per_core", rate},
                                {"mshaded_per_s_per_core", shaded}});
      }
  }
  writeJson(o, out);
  return 0;
}


// ---------------------------------------------------------------------------------------------
// bench accuracy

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
      throw ArgumentError("--steps: not a positive number: '" + item + "'");
    out.push_back(v);
  }
  if (out.empty()) throw ArgumentError("--steps: no steps given");
  return out;
}

json psnrJson(double p) { return std::isfinite(p) ? json(p) : json(nullptr); }

int runAccuracy(const Opts& o) {
  const std::vector<double> steps = parseSteps(o.steps);
  if (!(o.fineStepMm > 0.0)) throw ArgumentError("--fine-step must be positive");
  Scene scene;
  std::string what;
  if (!o.scene.empty()) {
    scene = loadScene(o.scene, vobj::cli::fileResolver()).scene;
    what = o.scene;
  } else {
    scene = synth::torsoScene({96, 64, 80}, {4.0, 4.0, 4.0}, 256, 256);
    what = "synthetic torsoScene 96x64x80 at 4 mm";
  }
  if (o.accWidth > 0) scene.render.width = o.accWidth;
  if (o.accHeight > 0) scene.render.height = o.accHeight;
  const int threads = o.threads > 0 ? o.threads : defaultThreadCount();
  scene.render.threads = threads;
  const auto ref = makeRenderer("reference");
  const auto seg = makeRenderer("segmented");
  std::printf("accuracy benchmark: %s, %dx%d, %d threads, median of %d; yardstick: reference at %.3g mm (float)\n",
              what.c_str(), scene.render.width, scene.render.height, threads, o.runs, o.fineStepMm);
  json out = {{"benchmark", "accuracy"},
              {"data", what},
              {"width", scene.render.width},
              {"height", scene.render.height},
              {"threads", threads},
              {"runs", o.runs},
              {"fine_step_mm", o.fineStepMm},
              {"yardstick", "reference renderer, float32 arithmetic, at fine_step_mm"},
              {"metrics", "premultiplied RGBA, all four channels, differences accumulated in double; "
                          "PSNR = 20 log10(1 / RMSE) (peak 1); max_abs_8bit from compareImages on the "
                          "8-bit composited images"},
              {"cases", json::array()}};

  Scene fine = scene;
  fine.render.stepMm = o.fineStepMm;
  RenderStats fst;
  auto t0 = std::chrono::steady_clock::now();
  const Image yard = ref->render(fine, &fst);
  const double yardMs = msSince(t0);
  const Rgba8Image yard8 = toRgba8(yard, scene.background);
  std::printf("yardstick: %.1f M samples, %.0f ms\n", fst.samples * 1e-6, yardMs);
  out["yardstick_samples"] = fst.samples;
  out["yardstick_ms"] = yardMs;
  if (o.fineCheck) {
    Scene finer = scene;
    finer.render.stepMm = 0.5 * o.fineStepMm;
    RenderStats hst;
    t0 = std::chrono::steady_clock::now();
    const Image half = ref->render(finer, &hst);
    const double halfMs = msSince(t0);
    const FloatDifference d = compareFloat(half, yard);
    std::printf(
        "yardstick self-check: reference at %.3g mm vs %.3g mm: RMSE %.3g, max abs %.3g, PSNR %.1f dB "
        "(%.1f M samples, %.0f ms)\n",
        0.5 * o.fineStepMm, o.fineStepMm, d.rmse, d.maxAbs, d.psnr, hst.samples * 1e-6, halfMs);
    out["yardstick_check"] = {{"step_mm", 0.5 * o.fineStepMm}, {"rmse", d.rmse},
                              {"max_abs", d.maxAbs},           {"psnr_db", psnrJson(d.psnr)},
                              {"samples", hst.samples},        {"ms", halfMs}};
  }

  std::printf("%-10s %8s %10s %10s %10s %11s %11s %9s %7s %12s\n", "renderer", "step mm", "median ms",
              "cpu ms", "M samples", "RMSE", "max abs", "PSNR dB", "max 8b", "seg-ref max");
  for (const double step : steps) {
    Scene s = scene;
    s.render.stepMm = step;
    // Warm-up renders give the images (and the segmented renderer's one-time builds).
    RenderStats rst, sst;
    const Image ri = ref->render(s, &rst);
    const Image si = seg->render(s, &sst);
    const double segRef = compareFloat(si, ri).maxAbs;
    std::vector<double> tr, ts, cr, cs;
    for (int r = 0; r < o.runs; ++r) {  // interleaved, so drift in machine load hits both
      auto t = std::chrono::steady_clock::now();
      double c = processCpuMs();
      ref->render(s);
      tr.push_back(msSince(t));
      cr.push_back(processCpuMs() - c);
      t = std::chrono::steady_clock::now();
      c = processCpuMs();
      seg->render(s);
      ts.push_back(msSince(t));
      cs.push_back(processCpuMs() - c);
    }
    const struct {
      const char* name;
      const Image& img;
      const RenderStats& st;
      const std::vector<double>& wall;
      const std::vector<double>& cpu;
    } rows[] = {{"segmented", si, sst, ts, cs}, {"reference", ri, rst, tr, cr}};
    for (const auto& row : rows) {
      const FloatDifference d = compareFloat(row.img, yard);
      const ImageDifference d8 = compareImages(toRgba8(row.img, scene.background), yard8);
      std::printf("%-10s %8.3g %10.1f %10.1f %10.2f %11.3g %11.3g %9.1f %7d %12.3g\n", row.name, step,
                  median(row.wall), median(row.cpu), row.st.samples * 1e-6, d.rmse, d.maxAbs, d.psnr, d8.maxAbs,
                  segRef);
      out["cases"].push_back({{"renderer", row.name},
                              {"step_mm", step},
                              {"median_ms", median(row.wall)},
                              {"median_cpu_ms", median(row.cpu)},
                              {"runs_ms", row.wall},
                              {"samples", row.st.samples},
                              {"rmse", d.rmse},
                              {"max_abs", d.maxAbs},
                              {"psnr_db", psnrJson(d.psnr)},
                              {"max_abs_8bit", d8.maxAbs},
                              {"rmse_8bit", d8.rmse},
                              {"segmented_vs_reference_max_abs", segRef}});
    }
  }
  writeJson(o, out);
  return 0;
}

// `vobj bench bound`: the packet kernel's per-sample work alone (render/kernel_bound.h), on one
// core: cache resident with 100 / 75 / 50 / 25 % of the lanes working, and streaming a CT-sized
// volume's records brick by brick with and without the kernel's prefetch.
int runBound(const Opts& o) {
  struct Row {
    std::string name;
    KernelBoundCase c;
  };
  const int lanes = SegmentedRenderer::packetLanesAvailable();
  std::vector<Row> rows;
  for (const int m : {lanes, lanes * 3 / 4, lanes / 2, lanes / 4}) {
    Row r;
    r.name = "resident, " + std::to_string(m) + " working";
    r.c.workLanes = m;
    r.c.steps = o.boundSteps;
    r.c.runs = o.runs;
    rows.push_back(r);
  }
  for (const bool pf : {true, false}) {
    Row r;
    r.c.streaming = true;
    r.c.prefetch = pf;
    r.c.bricksX = o.boundBricks[0];  // three values: CLI11 expected(3)
    r.c.bricksY = o.boundBricks[1];
    r.c.bricksZ = o.boundBricks[2];
    r.c.runs = o.runs;
    r.name = std::string("streaming, ") + (pf ? "prefetch" : "no prefetch");
    rows.push_back(r);
  }
  for (const Row& r : rows) checkKernelBoundCase(r.c);  // every case before the first one runs
  if (lanes == 0) {
    std::printf("kernel bound: no packet kernel on this CPU (or VOBJ_SIMD=0): nothing to measure\n");
    writeJson(o, json{{"benchmark", "bound"}, {"kernel", "scalar"}, {"cases", json::array()}});
    return 0;
  }
  json out = {{"benchmark", "bound"}, {"kernel", SegmentedRenderer::packetKernelName()}, {"lanes", lanes},
              {"runs", o.runs}, {"cases", json::array()}};
  std::printf("kernel bound: %s (%d lanes), one core, best of %d; default material, one headlight, every sample shaded\n",
              SegmentedRenderer::packetKernelName().c_str(), lanes, std::max(1, o.runs));
  std::printf("%-26s %10s %12s %14s %10s\n", "case", "records MiB", "calls", "M shaded/s", "ns/call");
  for (const Row& r : rows) {
    const KernelBoundResult k = measureKernelBound(r.c);
    VOBJ_CHECK(k.finite && k.recordSamples == k.shadedSamples,
               "kernel bound: case " + r.name + " composited a non-finite colour or left the gradient records");
    std::printf("%-26s %10.1f %12llu %14.1f %10.1f\n", r.name.c_str(), k.recordMiB,
                static_cast<unsigned long long>(k.steps), k.shadedPerSecond() / 1e6, k.nsPerCall());
    out["cases"].push_back({{"case", r.name},
                            {"streaming", r.c.streaming},
                            {"prefetch", r.c.prefetch},
                            {"working_lanes", r.c.workLanes},
                            {"record_mib", k.recordMiB},
                            {"calls", k.steps},
                            {"shaded_samples", k.shadedSamples},
                            {"seconds", k.seconds},
                            {"mshaded_per_s", k.shadedPerSecond() / 1e6},
                            {"ns_per_call", k.nsPerCall()}});
  }
  writeJson(o, out);
  return 0;
}

vobj::cli::Registrar reg{
    "bench", "Render benchmarks: `bench overlap` (paper Fig. 7), `bench layout`, `bench accuracy`, `bench bound`", [](CLI::App& sub) {
      auto o = std::make_shared<Opts>();
      sub.require_subcommand(1);
      const auto common = [o](CLI::App* c) {
        c->add_option("--data", o->data, "folder of real studies (../shared/data)");
        c->add_option("--json", o->json, "write results as JSON");
        c->add_option("--width", o->width, "image width");
        c->add_option("--height", o->height, "image height");
        c->add_option("--runs", o->runs, "renders per case (median)");
        c->add_option("--threads", o->threads, "threads (0: default)");
        c->add_option("--step", o->stepMm, "sample step in mm");
        c->add_flag("--synthetic", o->synthetic, "use the synthetic torso CT");
        c->add_option("--tile", o->tile, "segmented renderer's screen tile edge in pixels (default: the renderer's)");
      };
      CLI::App* overlap = sub.add_subcommand("overlap", "segmented vs reference at 0-100% overlap");
      CLI::App* layout = sub.add_subcommand("layout", "linear per-ray vs bricked brick-wise");
      common(overlap);
      overlap->add_flag("--scalar", o->scalar, "segmented renderer without the packet kernels (AVX2/AVX-512)");
      overlap->add_option("--brick", o->brick, "segmented renderer's brick size (default: the renderer's)");
      common(layout);
      layout->add_flag("--ceiling", o->ceiling,
                       "a small cache-resident field, every sample shaded, no early termination (the kernels' ceiling)");
      layout->add_option("--bricks", o->brickSizes, "brick sizes");
      layout->add_option("--views", o->views,
                         "views to run (+x -x +y -y +z -z diag -diag; default all; write --views=-x for a view "
                         "starting with '-')");
      layout->add_option("--modes", o->modes,
                         "modes to run (linear/per-ray bricked/per-ray bricked/brick-wise "
                         "bricked/brick-wise+cache bricked/brick-wise+simd (the widest packet kernels, gradient "
                         "records; 32 lanes with AVX-512) bricked/brick-wise+avx512 (16 lanes) bricked/brick-wise+avx2 (8 lanes) "
                         "bricked/brick-wise+simd+gather (no gradient records); default all)");
      CLI::App* accuracy =
          sub.add_subcommand("accuracy", "both renderers at several steps vs the reference at a fine step");
      accuracy->add_option("--scene", o->scene, "scene file (default: synthetic torso scene)");
      accuracy->add_option("--steps", o->steps, "comma-separated sample steps in mm (0.25,0.5,1,2)");
      accuracy->add_option("--fine-step", o->fineStepMm, "yardstick step in mm (0.05)");
      accuracy->add_flag("!--no-fine-check", o->fineCheck,
                         "skip rendering the yardstick again at half its step");
      accuracy->add_option("--width", o->accWidth, "image width (default: the scene's; synthetic 256)");
      accuracy->add_option("--height", o->accHeight, "image height (default: the scene's; synthetic 256)");
      accuracy->add_option("--runs", o->runs, "timed renders per case (median)");
      accuracy->add_option("--threads", o->threads, "threads (0: default)");
      accuracy->add_option("--json", o->json, "write results as JSON");
      CLI::App* bound = sub.add_subcommand(
          "bound", "the packet kernel's per-sample work alone, no traversal (the ceiling of any traversal)");
      bound->add_option("--runs", o->runs, "runs per case (best)");
      bound->add_option("--steps", o->boundSteps, "kernel calls of each cache-resident case (4000000)");
      bound->add_option("--bricks", o->boundBricks, "streaming volume in bricks of 32^3: x y z (16 16 4: 256 MiB)")
          ->expected(3);
      bound->add_option("--json", o->json, "write results as JSON");
      // Typed errors reach main(): "vobj: <kind>: ...", exit 2.
      return [o, overlap, layout, accuracy, bound] {
        if (overlap->parsed()) return runOverlap(*o);
        if (layout->parsed()) return runLayout(*o);
        if (accuracy->parsed()) return runAccuracy(*o);
        if (bound->parsed()) return runBound(*o);
        return 2;
      };
    }};

}  // namespace
#endif
