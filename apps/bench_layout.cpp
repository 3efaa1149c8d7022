// `vobj bench layout`: one object of the benchmark CT, linear per-ray traversal against bricked
// brick-wise traversal and the packet kernels, from eight views and several brick sizes.
#if defined(VOBJ_HAVE_RENDER)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "bench.h"
#include "vobj/core/parallel.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/renderers/segmented_renderer.h"

namespace vobj::bench {
namespace {

using namespace vobj::render;

struct Opts : RenderOpts {
  bool ceiling = false;  // the kernels' ceiling (small cache-resident volume, every sample shaded)
  std::vector<int> brickSizes{8, 16, 32};
  std::vector<std::string> views, modes;  // subsets by name (empty: all)
};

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
  const auto ct = o.ceiling ? synth::makeSource("field", synth::makeVolume({64, 64, 64}, {1.0, 1.0, 1.0},
                                                                           VoxelType::Int16, field))
                            : loadCt(o, what);
  if (o.ceiling) what = "ceiling: 64^3 int16 field, every sample shaded";
  const int threads = o.threads > 0 ? o.threads : defaultThreadCount();
  std::printf("layout benchmark: %s, one object, %dx%d, step %.2f mm, %d threads, median of %d\n",
              what.c_str(), o.width, o.height, o.stepMm, threads, o.runs);
  Scene s = overlapScene(ct, 1.0, o);
  s.objects.resize(1);
  if (o.ceiling) {
    s.objects[0].transfer = TransferFunction(
        {{-2000.0f, glm::vec3(0.8f, 0.6f, 0.5f), 0.0005f}, {2000.0f, glm::vec3(0.8f, 0.6f, 0.5f), 0.0015f}});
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
      {"bricked/brick-wise+cache", SegmentedOptions::Layout::Bricked, SegmentedOptions::Traversal::BrickWise,
       true},
      {"bricked/brick-wise+simd", SegmentedOptions::Layout::Bricked, SegmentedOptions::Traversal::BrickWise,
       false, true},
      {"bricked/brick-wise+simd1", SegmentedOptions::Layout::Bricked, SegmentedOptions::Traversal::BrickWise,
       false, true, true, SegmentedRenderer::packetLanesAvailable() / 2},
      {"bricked/brick-wise+simd+gather", SegmentedOptions::Layout::Bricked,
       SegmentedOptions::Traversal::BrickWise, false, true, false}};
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
        so.recordsFromFirstUse = true;  // the steady state: every record filled by the warm-up
        so.simdLanes = m.lanes;
        if (o.tile > 0) so.tileSize = o.tile;
        if (m.simd && !SegmentedRenderer::packetKernelAvailable()) continue;  // no SIMD target here
        SegmentedRenderer r(so);
        RenderStats st;
        r.render(s, &st);  // warm-up and one-time builds (bricks, records: recordsFromFirstUse)
        Timings frames;
        std::vector<double> mono, segmentation;
        for (int i = 0; i < o.runs; ++i) {
          frames.run([&] { r.render(s, &st); });
          mono.push_back(phase(st, "mono"));
          segmentation.push_back(phase(st, "segmentation"));
        }
        // phase "mono" is worker CPU time summed over tiles / threads, so per core = samples / (ms *
        // threads).
        const double monoMs = median(mono) * threads;
        const double rate = double(st.monoSamples) / (monoMs * 1e3);
        const double shaded = counter(st, "contributing_samples") / (monoMs * 1e3);
        std::printf("%-7s %6d %-30s %9.1f %9.1f %12.1f %14.1f %14.1f\n", vname.c_str(), bsz, m.name.c_str(),
                    frames.wallMedian(), frames.cpuMedian(), monoMs, rate, shaded);
        out["cases"].push_back({{"view", vname},
                                {"brick_size", bsz},
                                {"mode", m.name},
                                {"frame_ms", frames.wallMedian()},
                                {"frame_cpu_ms", frames.cpuMedian()},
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
  writeJson(o.json, out);
  return 0;
}

const Registrar reg{
    "layout", "linear per-ray vs bricked brick-wise", [](CLI::App& sub) {
      auto o = std::make_shared<Opts>();
      addRenderOptions(sub, *o);
      sub.add_flag(
          "--ceiling", o->ceiling,
          "a small cache-resident field, every sample shaded, no early termination (the kernels' ceiling)");
      sub.add_option("--bricks", o->brickSizes, "brick sizes");
      sub.add_option("--views", o->views,
                     "views to run (+x -x +y -y +z -z diag -diag; default all; write --views=-x for a view "
                     "starting with '-')");
      sub.add_option("--modes", o->modes,
                     "modes to run (linear/per-ray bricked/per-ray bricked/brick-wise "
                     "bricked/brick-wise+cache bricked/brick-wise+simd (the widest packet kernels, gradient "
                     "records; 32 lanes with AVX-512, 16 with AVX2) bricked/brick-wise+simd1 (one vector "
                     "per value) "
                     "bricked/brick-wise+simd+gather (no gradient records); default all)");
      return [o] { return runLayout(*o); };
    }};

}  // namespace
}  // namespace vobj::bench
#endif
