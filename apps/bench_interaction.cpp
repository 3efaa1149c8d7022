// `vobj bench interaction`: the frames a viewer shows while the camera is dragged. The CT/PET fusion
// of `vobj scene fusion` at the viewer's size orbits in small turns; every frame of the orbit is
// rendered at full detail and at each level of detail (render/renderers/level_of_detail.h) by one segmented
// renderer with the viewer's options, and each level's frames are timed and compared with the full
// frames of the same cameras (RMSE, maximum error and PSNR on premultiplied RGBA, as `vobj bench
// accuracy` reports them). docs/performance.md, "Interaction", has the numbers.
#if defined(VOBJ_HAVE_RENDER) && defined(VOBJ_HAVE_IO) && __has_include("vobj/render/renderers/level_of_detail.h")
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "bench.h"
#include "fusion_scene.h"
#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/render/renderers/level_of_detail.h"
#include "vobj/render/scene/validate.h"

namespace vobj::bench {
namespace {

using namespace vobj::render;

struct Opts : StudyOpts {
  int width = 800, height = 600;
  int frames = 8;
  double degrees = 3.0;
  std::string levels = "1x2,2x1,2x1.5,2x2,3x1,3x1.5,3x2,4x1";
  double budgetMs = 100.0;  // the goal of a frame while dragging; the adaptive drag's budget
};

// "PxS": pixel size P, step scale S ("2x1.5").
std::vector<LevelOfDetail> parseLevels(const std::string& text) {
  std::vector<LevelOfDetail> out;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    LevelOfDetail l;
    char x = 0;
    std::istringstream one(item);
    if (!(one >> l.pixelSize >> x >> l.stepScale) || x != 'x' || !one.eof())
      throw ArgumentError("--levels: '" + item + "' is not PIXELSxSTEPSCALE (e.g. 2x1.5)");
    if (const auto p = check(l)) throw ArgumentError("--levels: '" + item + "': " + p->message);
    out.push_back(l);
  }
  if (out.empty()) throw ArgumentError("--levels: no level given");
  return out;
}

std::string nameOf(const LevelOfDetail& l) {
  char b[48];
  std::snprintf(b, sizeof b, "%dx%g", l.pixelSize, l.stepScale);
  return b;
}

// The camera turned about its up vector through the target, as the viewer's left drag turns it.
Camera orbited(const Camera& c, double degrees) {
  Camera o = c;
  o.position = c.target + transformVector(rotation(glm::normalize(c.up), degrees), c.position - c.target);
  return o;
}

// A drag as the viewer renders it: the orbit's frames in turn, --runs times over, each at the level
// InteractiveDetail chooses from the full frame shown before the drag and the frames before (the
// scene's level and --budget-ms), timed as the viewer's frames are (the whole renderAtDetail
// call, wall clock).
json adaptiveDrag(Renderer& renderer, const std::vector<Scene>& frames, const std::vector<Image>& full,
                  double fullFrameMs, const Opts& o) {
  RenderSettings rs = frames.front().render;
  rs.interactionBudgetMs = o.budgetMs;
  InteractiveDetail detail(rs);
  detail.startFromFullFrame(fullFrameMs);  // as the viewer's drag follows the full frame it showed
  std::vector<double> wall, cpu;
  std::vector<int> sizes;
  double sumSq = 0.0, maxAbs = 0.0;
  int within = 0;
  const int n = std::max(1, o.runs) * int(frames.size());
  for (int i = 0; i < n; ++i) {
    const std::size_t f = std::size_t(i) % frames.size();
    const LevelOfDetail l = detail.next();
    const double cpu0 = processCpuMs();
    const auto t = std::chrono::steady_clock::now();
    const Image img = renderAtDetail(renderer, frames[f], l);
    const double ms = msSince(t);
    detail.record(l, ms);
    wall.push_back(ms);
    cpu.push_back(processCpuMs() - cpu0);
    sizes.push_back(l.pixelSize);
    within += ms <= o.budgetMs ? 1 : 0;
    const FloatDifference d = compareFloat(img, full[f]);
    sumSq += d.rmse * d.rmse;
    maxAbs = std::max(maxAbs, d.maxAbs);
  }
  const double rmse = std::sqrt(sumSq / double(n));
  std::string path;
  for (const int p : sizes) path += (path.empty() ? "" : " ") + std::to_string(p);
  std::printf(
      "adaptive (budget %.0f ms, from the scene's level %s): %d of %d frames within the budget, wall median "
      "%.1f ms, max %.1f ms, CPU median %.1f ms, RMSE %.5f, max error %.4f; pixel sizes: %s\n",
      o.budgetMs, nameOf(rs.interaction).c_str(), within, n, median(wall),
      *std::max_element(wall.begin(), wall.end()), median(cpu), rmse, maxAbs, path.c_str());
  return {{"budget_ms", o.budgetMs},
          {"start", nameOf(rs.interaction)},
          {"frames", n},
          {"within_budget", within},
          {"wall_ms", wall},
          {"cpu_ms", cpu},
          {"pixel_sizes", sizes},
          {"rmse", rmse},
          {"max_abs", maxAbs}};
}

int run(const Opts& o) {
  const std::vector<LevelOfDetail> levels = parseLevels(o.levels);
  if (o.frames < 1) throw ArgumentError("--frames must be at least 1");
  const FusionSources src = loadFusionSources(o.data, o.synthetic);
  Scene base = apps::fusionScene(src.ct, src.pet, dmat4(1.0), false);
  base.render.width = o.width;
  base.render.height = o.height;
  base.render.threads = o.threads;
  validate(base.render);
  const int threads = o.threads > 0 ? o.threads : defaultThreadCount();
  std::printf("interaction benchmark: CT/PET fusion of vobj scene fusion, %s\n", src.what.c_str());
  std::printf("%dx%d, step %.2f mm, %d orbit frames %.1f degrees apart, %d threads, median of %d runs per frame\n",
              o.width, o.height, base.render.stepMm, o.frames, o.degrees, threads, o.runs);
  std::vector<Scene> frames;
  for (int f = 0; f < o.frames; ++f) {
    frames.push_back(base);
    frames.back().camera = orbited(base.camera, o.degrees * f);
  }
  // One renderer for every frame and level with the default options, as the viewer has.
  const auto renderer = makeRenderer("segmented");
  std::vector<LevelOfDetail> all = {LevelOfDetail{}};
  all.insert(all.end(), levels.begin(), levels.end());

  // Warm-up: an orbit at every level builds the octrees, visibility per step and bricks and fills
  // gradient records, so the timed frames are those of a session in progress. The full frames of
  // the last pass are the references of the error.
  std::vector<Image> full(frames.size());
  double firstMs = 0.0;
  for (int pass = 0; pass < 2; ++pass)
    for (std::size_t f = 0; f < frames.size(); ++f)
      for (const LevelOfDetail& l : all) {
        const auto t = std::chrono::steady_clock::now();
        Image img = renderAtDetail(*renderer, frames[f], l);
        if (pass == 0 && f == 0 && l == LevelOfDetail{}) firstMs = msSince(t);
        if (pass == 1 && l == LevelOfDetail{}) full[f] = std::move(img);
      }
  std::printf("first frame (preparing the scene) %.0f ms\n", firstMs);

  struct Row {
    Timings time;
    std::vector<double> upsampleMs;
    double sumSq = 0.0, maxAbs = 0.0;
    std::uint64_t rays = 0, samples = 0;
  };
  std::vector<Row> rows(all.size());
  for (int r = 0; r < o.runs; ++r)
    for (std::size_t f = 0; f < frames.size(); ++f)
      for (std::size_t i = 0; i < all.size(); ++i) {
        Row& row = rows[i];
        Image img;
        RenderStats st;
        row.time.run([&] { img = renderAtDetail(*renderer, frames[f], all[i], &st); });
        row.upsampleMs.push_back(phase(st, "upsample"));
        if (r > 0) continue;
        row.rays += st.rays;
        row.samples += st.samples;
        const FloatDifference d = compareFloat(img, full[f]);
        row.sumSq += d.rmse * d.rmse;
        row.maxAbs = std::max(row.maxAbs, d.maxAbs);
      }

  json out = {{"benchmark", "interaction"}, {"data", src.what},        {"width", o.width},
              {"height", o.height},         {"step_mm", base.render.stepMm}, {"frames", o.frames},
              {"degrees", o.degrees},       {"threads", threads},     {"runs", o.runs},
              {"first_frame_ms", firstMs},  {"levels", json::array()}};
  const double fullWall = rows[0].time.wallMedian(), fullCpu = rows[0].time.cpuMedian();
  std::printf("%8s %9s %9s %8s %9s %8s %10s %10s %8s %9s %9s\n", "level", "pixels", "step mm", "ms", "cpu ms",
              "speedup", "RMSE", "max err", "PSNR dB", "upsample", "samples");
  for (std::size_t i = 0; i < all.size(); ++i) {
    const Row& row = rows[i];
    const LevelOfDetail& l = all[i];
    const double rmse = std::sqrt(row.sumSq / double(frames.size()));
    const double psnr = rmse > 0.0 ? 20.0 * std::log10(1.0 / rmse) : std::numeric_limits<double>::infinity();
    const double wall = row.time.wallMedian(), cpu = row.time.cpuMedian();
    const Scene coarse = coarseScene(base, l);
    std::printf("%8s %4dx%-4d %9.2f %8.1f %9.1f %7.2fx %10.5f %10.4f %8.1f %9.2f %8.1fM%s\n", nameOf(l).c_str(),
                coarse.render.width, coarse.render.height, coarse.render.stepMm, wall, cpu, fullCpu / cpu, rmse,
                row.maxAbs, psnr, median(row.upsampleMs), double(row.samples) / double(frames.size()) * 1e-6,
                l == base.render.interaction ? "  (the scene's interaction level)" : "");
    out["levels"].push_back({{"pixel_size", l.pixelSize},
                             {"step_scale", l.stepScale},
                             {"full", l == LevelOfDetail{}},
                             {"scene_default", l == base.render.interaction},
                             {"coarse_width", coarse.render.width},
                             {"coarse_height", coarse.render.height},
                             {"step_mm", coarse.render.stepMm},
                             {"wall_ms", wall},
                             {"cpu_ms", cpu},
                             {"wall_runs_ms", row.time.wall},
                             {"cpu_runs_ms", row.time.cpu},
                             {"cpu_speedup", fullCpu / cpu},
                             {"wall_speedup", fullWall / wall},
                             {"within_budget", wall <= o.budgetMs},
                             {"upsample_ms", median(row.upsampleMs)},
                             {"samples_per_frame", double(row.samples) / double(frames.size())},
                             {"rmse", rmse},
                             {"max_abs", row.maxAbs},
                             {"psnr", rmse > 0.0 ? json(psnr) : json(nullptr)}});
  }
  std::printf("ms: median wall time per frame (the goal while dragging: %.0f ms); cpu ms: the process's CPU time "
              "per frame; speedup: full frame's CPU time over the level's; errors against the full frame of "
              "the same camera, over all frames\n",
              o.budgetMs);
  out["adaptive"] = adaptiveDrag(*renderer, frames, full, fullWall, o);
  writeJson(o.json, out);
  return 0;
}

const Registrar reg{"interaction",
                    "frames while the camera is dragged: levels of detail against full resolution, time and error",
                    [](CLI::App& sub) {
                      auto o = std::make_shared<Opts>();
                      addCommonOptions(sub, *o, "renders of every orbit frame per level (median)");
                      addStudyOptions(sub, *o);
                      sub.add_option("--width", o->width, "image width (the viewer's)");
                      sub.add_option("--height", o->height, "image height");
                      sub.add_option("--frames", o->frames, "orbit frames");
                      sub.add_option("--degrees", o->degrees, "camera turn between orbit frames");
                      sub.add_option("--levels", o->levels,
                                     "levels of detail as PIXELSxSTEPSCALE, comma separated (full detail is "
                                     "always measured)");
                      sub.add_option("--budget-ms", o->budgetMs,
                                     "wall time a frame while dragging is held to (the adaptive drag)");
                      return [o] { return run(*o); };
                    }};

}  // namespace
}  // namespace vobj::bench
#endif
