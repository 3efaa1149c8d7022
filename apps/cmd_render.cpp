// `vobj render SCENE.json -o OUT.png`: load a scene file, render it, write PNG / npy / stats.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <string>
#include <type_traits>

#include <nlohmann/json.hpp>

#include "command.h"
#include "vobj/core/atomic_file.h"
#include "vobj/core/error.h"
#include "vobj/core/parallel.h"

#if defined(VOBJ_HAVE_RENDER) && defined(VOBJ_HAVE_SCENE_IO)
#include "vobj/render/accel/brick_slots.h"
#include "vobj/render/image/image_io.h"
#include "vobj/render/renderers/renderer.h"
#include "vobj/render/scene/scene_file.h"
#include "vobj/render/scene/validate.h"
#include "vobj/scene_io/file_resolver.h"

namespace {

struct Options {
  std::string scene;
  std::string output;
  std::string floatOutput;
  std::string statsOutput;
  std::string renderer;
  int width = 0, height = 0;
  int threads = 0;
  double stepMm = 0.0;
  double memoryBudgetMb = 0.0;
  bool exactBoundaries = false;
  bool preIntegration = false;
  int preIntegrationSize = 0;
};

// An option checked by the library's rule (vobj/render/scene/validate.h), so the command line refuses
// what a scene file and the renderers refuse, with the same message. Text that is no number at
// all is left to CLI11's conversion error.
template <class T, class Check>
CLI::Validator rule(Check check, const std::string& range) {
  return CLI::Validator(
      [check](std::string& v) -> std::string {
        char* end = nullptr;
        const T d = std::is_integral_v<T> ? T(std::strtoll(v.c_str(), &end, 10)) : T(std::strtod(v.c_str(), &end));
        if (end == v.c_str() || *end != '\0') return "";
        const auto p = check(d);
        return p ? p->message : "";
      },
      range);
}

std::string defaultRenderer() {
  for (const auto& n : vobj::render::rendererNames())
    if (n == "segmented") return n;
  return "reference";
}

void writeStats(const std::string& path, const std::string& renderer, const vobj::render::Scene& scene,
                const vobj::render::RenderStats& st, double loadMs, int threads) {
  nlohmann::json j;
  j["renderer"] = renderer;
  j["width"] = scene.render.width;
  j["height"] = scene.render.height;
  j["step_mm"] = scene.render.stepMm;
  j["exact_boundaries"] = scene.render.exactBoundaries;
  j["pre_integration"] = scene.render.preIntegration;
  j["pre_integration_size"] = scene.render.preIntegrationSize;
  j["threads"] = threads;
  j["rays"] = st.rays;
  j["samples"] = st.samples;
  j["mono_samples"] = st.monoSamples;
  j["multi_samples"] = st.multiSamples;
  j["early_terminations"] = st.earlyTerminations;
  nlohmann::json per = nlohmann::json::object();
  for (std::size_t i = 0; i < st.samplesPerObject.size() && i < scene.objects.size(); ++i)
    per[scene.objects[i].id] = st.samplesPerObject[i];
  j["samples_per_object"] = per;
  nlohmann::json counters = nlohmann::json::object();
  for (const auto& [k, v] : st.counters) counters[k] = v;
  j["counters"] = counters;
  nlohmann::json phases = nlohmann::json::object();
  phases["load"] = loadMs;
  for (const auto& [k, v] : st.phaseMs) phases[k] = v;
  j["phase_ms"] = phases;
  j["total_ms"] = st.totalMs;
  // The whole process's peak resident memory (loading, derived data, image), either renderer.
  j["peak_rss_bytes"] = vobj::render::peakResidentBytes();
  j["memory_budget_bytes"] = vobj::render::defaultMemoryBudget();
  vobj::writeFileAtomically(path, j.dump(2) + "\n");
}

int run(const Options& o) {
  using namespace vobj::render;
  if (o.output.empty() && o.floatOutput.empty())
    throw vobj::ArgumentError("nothing to write: give -o OUT.png and/or --float OUT.npy");
  const auto t0 = std::chrono::steady_clock::now();
  LoadedScene loaded = vobj::scene_io::loadScene(o.scene);
  const double loadMs =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  Scene& scene = loaded.scene;
  // Nothing in this process keeps a pointer into the voxels across the render: the segmented
  // renderer may keep them in its bricks alone (DataSource::singleCopy).
  for (const auto& s : scene.sources) s->setSingleCopy(true);
  // No output may replace the scene or a file it reads.
  std::vector<std::filesystem::path> inputs{o.scene};
  for (const SourceSpec& s : loaded.sources) inputs.insert(inputs.end(), {s.resolved, s.labelResolved});
  for (const std::string* out : {&o.output, &o.floatOutput, &o.statsOutput})
    if (!out->empty()) vobj::refuseOutputOverInput(*out, inputs);
  if (o.width > 0) scene.render.width = o.width;
  if (o.height > 0) scene.render.height = o.height;
  if (o.stepMm > 0.0) scene.render.stepMm = o.stepMm;
  if (o.exactBoundaries) scene.render.exactBoundaries = true;
  if (o.preIntegration) scene.render.preIntegration = true;
  if (o.preIntegrationSize > 0) scene.render.preIntegrationSize = o.preIntegrationSize;
  scene.render.threads = o.threads > 0 ? o.threads : vobj::defaultThreadCount();
  if (o.memoryBudgetMb > 0.0) setDefaultMemoryBudget(std::size_t(o.memoryBudgetMb * 1048576.0));
  const std::string name = o.renderer.empty() ? defaultRenderer() : o.renderer;
  const auto renderer = makeRenderer(name);
  RenderStats stats;
  const Image img = renderer->render(scene, &stats);
  if (!o.output.empty()) writePng(o.output, toRgba8(img, scene.background));
  if (!o.floatOutput.empty()) writeNpy(o.floatOutput, img);
  if (!o.statsOutput.empty()) writeStats(o.statsOutput, name, scene, stats, loadMs, scene.render.threads);
  std::printf("%s: %dx%d, %s, %.1f ms render, %llu samples, peak memory %.0f MB\n",
              o.output.empty() ? o.floatOutput.c_str() : o.output.c_str(), img.width, img.height,
              name.c_str(), stats.totalMs, static_cast<unsigned long long>(stats.samples),
              double(peakResidentBytes()) / 1048576.0);
  return 0;
}

vobj::cli::Registrar reg{
    "render", "Render a scene file to PNG (and float .npy)", [](CLI::App& sub) {
      auto o = std::make_shared<Options>();
      sub.add_option("scene", o->scene, "Scene file (JSON, docs/scene-format.md)")->required();
      sub.add_option("-o,--output", o->output, "PNG to write (8-bit RGBA over the background)");
      sub.add_option("--float", o->floatOutput, "Premultiplied float32 RGBA as NumPy .npy (H x W x 4)");
      sub.add_option("--stats", o->statsOutput, "Counters and timings as JSON");
      using namespace vobj::render;
      const std::string edges = "1-" + std::to_string(kMaxImageEdge);
      sub.add_option("--width", o->width, "Image width (overrides the scene)")
          ->check(rule<long long>([](long long v) { return checkImageEdge("width", v); }, edges));
      sub.add_option("--height", o->height, "Image height (overrides the scene)")
          ->check(rule<long long>([](long long v) { return checkImageEdge("height", v); }, edges));
      // A NaN would pass CLI11's Range (every comparison is false); the library's rule refuses it.
      sub.add_option("--step", o->stepMm, "Sample step in mm (overrides the scene; 0.001 to 1000)")
          ->check(rule<double>(checkStepMm, "0.001-1000 mm"));
      sub.add_flag("--exact-boundaries", o->exactBoundaries,
                   "Shorten the first and last step of every object to its boundary (box, clip planes), "
                   "opacity corrected for the length (overrides the scene's render.exact_boundaries)");
      sub.add_flag("--pre-integration", o->preIntegration,
                   "Pre-integrated transfer functions: each step classified by the integral of the transfer "
                   "function along its linear value ramp (overrides the scene's render.pre_integration)");
      sub.add_option("--pre-integration-size", o->preIntegrationSize,
                     "Entries per axis of the pre-integration tables (overrides render.pre_integration_size)")
          ->check(rule<long long>(checkPreIntegrationSize, "16-1024"));
      std::string names;
      for (const auto& n : vobj::render::rendererNames()) names += (names.empty() ? "" : "|") + n;
      sub.add_option("--renderer", o->renderer,
                     "Renderer: " + names + " (default: " + defaultRenderer() + ")");
      sub.add_option("--memory-budget", o->memoryBudgetMb,
                     "MB of derived brick data (bricks, gradient records) the segmented renderer may keep "
                     "(default: VOBJ_MEMORY_BUDGET_MB, else half the machine's memory)")
          ->check(CLI::PositiveNumber);
      sub.add_option("--threads", o->threads,
                     "Worker threads for this render (default: the global --threads)")
          ->check(CLI::NonNegativeNumber);
      return [o] { return run(*o); };
    }};

}  // namespace
#endif
