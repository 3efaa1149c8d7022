// `vobj bench accuracy`: both renderers at several steps against the reference renderer at a very
// fine step (the yardstick; float, not double: its own error is measured against half that step).
#if defined(VOBJ_HAVE_RENDER) && defined(VOBJ_HAVE_SCENE_IO)
#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "bench.h"
#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/render/image_io.h"
#include "vobj/render/scene_file.h"
#include "vobj/render/synthetic.h"
#include "vobj/scene_io/file_resolver.h"

namespace vobj::bench {
namespace {

using namespace vobj::render;
using nlohmann::json;

struct Opts : CommonOpts {
  std::string scene;                   // scene file; "" = synthetic torso
  std::string steps = "0.25,0.5,1,2";  // mm
  double fineStepMm = 0.05;
  bool fineCheck = true;      // also render the yardstick at fineStep / 2 and report the difference
  int width = 0, height = 0;  // 0: the scene's (synthetic: 256 x 256)
};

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

json psnrJson(double p) {
  return std::isfinite(p) ? json(p) : json(nullptr);
}

int runAccuracy(const Opts& o) {
  const std::vector<double> steps = parseSteps(o.steps);
  if (!(o.fineStepMm > 0.0)) throw ArgumentError("--fine-step must be positive");
  Scene scene;
  std::string what;
  if (!o.scene.empty()) {
    scene = scene_io::loadScene(o.scene).scene;
    what = o.scene;
  } else {
    scene = synth::torsoScene({96, 64, 80}, {4.0, 4.0, 4.0}, 256, 256);
    what = "synthetic torsoScene 96x64x80 at 4 mm";
  }
  if (o.width > 0) scene.render.width = o.width;
  if (o.height > 0) scene.render.height = o.height;
  const int threads = o.threads > 0 ? o.threads : defaultThreadCount();
  scene.render.threads = threads;
  const auto ref = makeRenderer("reference");
  const auto seg = makeRenderer("segmented");
  std::printf(
      "accuracy benchmark: %s, %dx%d, %d threads, median of %d; yardstick: reference at %.3g mm (float)\n",
      what.c_str(), scene.render.width, scene.render.height, threads, o.runs, o.fineStepMm);
  json out = {{"benchmark", "accuracy"},
              {"data", what},
              {"width", scene.render.width},
              {"height", scene.render.height},
              {"threads", threads},
              {"runs", o.runs},
              {"fine_step_mm", o.fineStepMm},
              {"yardstick", "reference renderer, float32 arithmetic, at fine_step_mm"},
              {"metrics",
               "premultiplied RGBA, all four channels, differences accumulated in double; "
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
    seg->render(s);  // fills the gradient records of the bricks entered again
    const double segRef = compareFloat(si, ri).maxAbs;
    Timings tr, ts;
    for (int r = 0; r < o.runs; ++r) {
      tr.run([&] { ref->render(s); });
      ts.run([&] { seg->render(s); });
    }
    const struct {
      const char* name;
      const Image& img;
      const RenderStats& st;
      const Timings& time;
    } rows[] = {{"segmented", si, sst, ts}, {"reference", ri, rst, tr}};
    for (const auto& row : rows) {
      const FloatDifference d = compareFloat(row.img, yard);
      const ImageDifference d8 = compareImages(toRgba8(row.img, scene.background), yard8);
      std::printf("%-10s %8.3g %10.1f %10.1f %10.2f %11.3g %11.3g %9.1f %7d %12.3g\n", row.name, step,
                  row.time.wallMedian(), row.time.cpuMedian(), row.st.samples * 1e-6, d.rmse, d.maxAbs,
                  d.psnr, d8.maxAbs, segRef);
      out["cases"].push_back({{"renderer", row.name},
                              {"step_mm", step},
                              {"median_ms", row.time.wallMedian()},
                              {"median_cpu_ms", row.time.cpuMedian()},
                              {"runs_ms", row.time.wall},
                              {"samples", row.st.samples},
                              {"rmse", d.rmse},
                              {"max_abs", d.maxAbs},
                              {"psnr_db", psnrJson(d.psnr)},
                              {"max_abs_8bit", d8.maxAbs},
                              {"rmse_8bit", d8.rmse},
                              {"segmented_vs_reference_max_abs", segRef}});
    }
  }
  writeJson(o.json, out);
  return 0;
}

const Registrar reg{
    "accuracy", "both renderers at several steps vs the reference at a fine step", [](CLI::App& sub) {
      auto o = std::make_shared<Opts>();
      sub.add_option("--scene", o->scene, "scene file (default: synthetic torso scene)");
      sub.add_option("--steps", o->steps, "comma-separated sample steps in mm (0.25,0.5,1,2)");
      sub.add_option("--fine-step", o->fineStepMm, "yardstick step in mm (0.05)");
      sub.add_flag("!--no-fine-check", o->fineCheck, "skip rendering the yardstick again at half its step");
      sub.add_option("--width", o->width, "image width (default: the scene's; synthetic 256)");
      sub.add_option("--height", o->height, "image height (default: the scene's; synthetic 256)");
      addCommonOptions(sub, *o, "timed renders per case (median)");
      return [o] { return runAccuracy(*o); };
    }};

}  // namespace
}  // namespace vobj::bench
#endif
