// `vobj bench overlap`: the segmented renderer against the reference renderer on two objects of one
// CT overlapping by 0-100 % of their width (the paper's Figure 7). Medians of interleaved renders.
#if defined(VOBJ_HAVE_RENDER) && __has_include("vobj/render/renderers/reference_renderer.h")
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include "bench.h"
#include "vobj/core/parallel.h"
#include "vobj/render/renderers/reference_renderer.h"
#include "vobj/render/renderers/segmented_renderer.h"

namespace vobj::bench {
namespace {

using namespace vobj::render;

struct Opts : RenderOpts {
  bool scalar = false;  // segmented renderer without the packet kernel
  int brick = 0;        // segmented brick size (0: the default)
};

int runOverlap(const Opts& o) {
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
  so.recordsFromFirstUse = true;  // the steady state: every record filled by the warm-up
  if (o.brick > 0) so.brickSize = o.brick;
  if (o.tile > 0) so.tileSize = o.tile;
  out["segmented_tile_size"] = so.tileSize;
  out["segmented_brick_size"] = so.brickSize;
  SegmentedRenderer seg(so);
  const std::string kernel = so.simd ? SegmentedRenderer::packetKernelName() : "scalar";
  out["segmented_kernel"] = kernel;
  std::printf("segmented renderer's kernels (mono and multi segments): %s, bricks of %d^3\n", kernel.c_str(),
              so.brickSize);
  std::printf("%8s %12s %10s %10s %8s %10s %10s %8s %10s %10s\n", "overlap", "multi/total", "ref ms",
              "seg ms", "speedup", "ref cpu", "seg cpu", "cpu x", "max diff", "setup ms");
  for (const double overlap : {0.0, 0.05, 0.10, 0.25, 0.50, 1.0}) {
    const Scene s = overlapScene(ct, overlap, o);
    // Warm-up: builds octrees and visibility and fills the bricks and their gradient records
    // (reported as setup), warms caches; the timed frames are those of an interactive session
    // once its records are in.
    const auto tw = std::chrono::steady_clock::now();
    RenderStats st;
    const Image a = seg.render(s, &st);
    const double setupMs = msSince(tw);
    RenderStats rst;
    const Image b = ref.render(s, &rst);
    const double diff = compareFloat(a, b).maxAbs;
    Timings refTime, segTime;
    for (int r = 0; r < o.runs; ++r) {
      refTime.run([&] { ref.render(s); });
      segTime.run([&] { seg.render(s, &st); });
    }
    const std::vector<double>&tr = refTime.wall, &ts = segTime.wall, &cr = refTime.cpu, &cs = segTime.cpu;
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
  writeJson(o.json, out);
  return 0;
}

const Registrar reg{
    "overlap", "segmented vs reference at 0-100% overlap (the paper's Figure 7)", [](CLI::App& sub) {
      auto o = std::make_shared<Opts>();
      addRenderOptions(sub, *o);
      sub.add_flag("--scalar", o->scalar, "segmented renderer without the packet kernels");
      sub.add_option("--brick", o->brick, "segmented renderer's brick size (default: the renderer's)");
      return [o] { return runOverlap(*o); };
    }};

}  // namespace
}  // namespace vobj::bench
#endif
