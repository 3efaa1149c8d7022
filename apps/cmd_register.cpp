// `vobj register FIXED MOVING -o T.json`: rigid or affine registration (vobj::registration), written
// as fixedFromMoving (4x4, LPS mm) with how it was found; optionally as an ITK transform file and
// into a scene file's object. `vobj register --series-motion INPUT --reference T`: every time point
// of a series registered to one of them. Formats: docs/registration.md.
#if defined(VOBJ_HAVE_IO) && defined(VOBJ_HAVE_REGISTRATION)
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <cstdio>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "command.h"
#include "vobj/core/atomic_file.h"
#include "vobj/core/error.h"
#include "vobj/io/load.h"
#include "vobj/registration/register.h"
#include "vobj/render/scene/scene_file.h"

namespace {

using namespace vobj::registration;
using json = nlohmann::ordered_json;

struct Opts {
  std::string fixed, moving, output;
  std::string mode = "rigid", init = "auto", metric, sampling = "random", optimiser = "stochastic";
  int levels = 3, samples = 2000, iterations = 200;
  std::vector<std::string> series;
  std::vector<int> time;
  bool refine = false, mask = false, quiet = false;
  std::string itk, applyTo, object, fixedObject;
  std::string seriesMotion;
  int reference = 0;
};

json matrixJson(const vobj::dmat4& m) {
  json rows = json::array();
  for (int r = 0; r < 4; ++r) rows.push_back({m[0][r], m[1][r], m[2][r], m[3][r]});
  return rows;
}

json resultJson(const RegistrationResult& r) {
  json levels = json::array();
  for (const auto& l : r.levels)
    levels.push_back({{"shrink", l.level.shrink},
                      {"sigmaMm", l.level.sigmaMm},
                      {"samples", l.samples},
                      {"iterations", l.iterations},
                      {"firstMetric", l.firstMetric},
                      {"finalMetric", l.finalMetric},
                      {"stop", l.stopReason}});
  return {{"fixedFromMoving", matrixJson(r.fixedFromMoving)},
          {"init", {{"method", toString(r.init.method)}, {"note", r.init.note},
                    {"fixedFromMoving", matrixJson(r.init.fixedFromMoving)}}},
          {"optimised", r.optimised},
          {"finalMetric", r.optimised ? json(r.finalMetric) : json(nullptr)},
          {"levels", levels},
          {"seconds", r.seconds},
          {"maxDisplacementMm", r.maxDisplacementMm},
          {"suspect", r.suspect},
          {"warnings", r.warnings}};
}

void writeJson(const std::string& path, const json& j) { vobj::writeFileAtomically(path, j.dump(2) + "\n"); }

template <class E>
E parseEnum(const std::string& s, const char* what, std::initializer_list<std::pair<const char*, E>> names) {
  std::string all;
  for (const auto& [n, e] : names) {
    if (s == n) return e;
    all += (all.empty() ? "" : "|") + std::string(n);
  }
  throw vobj::ArgumentError(std::string(what) + ": '" + s + "' is not one of " + all);
}

RegistrationParams paramsFrom(const Opts& o, Metric defaultMetric) {
  RegistrationParams p;
  p.mode = parseEnum<Mode>(o.mode, "--mode", {{"rigid", Mode::Rigid}, {"affine", Mode::Affine}});
  p.init = parseEnum<Init>(o.init, "--init",
                           {{"auto", Init::Auto}, {"frame", Init::Frame}, {"moments", Init::Moments}, {"centres", Init::Centres}});
  p.metric = o.metric.empty() ? defaultMetric
                              : parseEnum<Metric>(o.metric, "--metric",
                                                  {{"mi", Metric::MattesMI}, {"ms", Metric::MeanSquares}, {"cc", Metric::Correlation}});
  p.sampling = parseEnum<Sampling>(o.sampling, "--sampling", {{"random", Sampling::Random}, {"regular", Sampling::Regular}});
  p.optimiser = parseEnum<Optimiser>(o.optimiser, "--optimiser",
                                     {{"stochastic", Optimiser::Stochastic}, {"regular-step", Optimiser::RegularStep}});
  p.levels = defaultLevels(o.levels);
  p.samples = o.samples;
  p.maxIterations = o.iterations;
  p.refineSameFrame = o.refine;
  p.fixedMask.enabled = p.movingMask.enabled = o.mask;
  return p;
}

// Progress: on a terminal one bar redrawn in place, otherwise a line per level and every 25
// iterations, so logs stay short.
std::function<bool(const Progress&)> progressPrinter(const std::string& label, bool quiet) {
  if (quiet) return nullptr;
  const bool tty = isatty(fileno(stderr)) != 0;
  auto lastLevel = std::make_shared<int>(-1);
  return [=](const Progress& p) {
    const bool newLevel = p.level != *lastLevel;
    *lastLevel = p.level;
    if (tty) {
      const double done = (p.level + double(p.iteration + 1) / p.maxIterations) / p.levelCount;
      const int width = 30, filled = int(done * width);
      std::fprintf(stderr, "\r%s level %d/%d [%-*s] iteration %4d metric %-12.6g", label.c_str(), p.level + 1,
                   p.levelCount, width, std::string(std::size_t(std::max(0, filled)), '#').c_str(), p.iteration + 1,
                   p.metric);
      std::fflush(stderr);
    } else if (newLevel || (p.iteration + 1) % 25 == 0) {
      std::fprintf(stderr, "%s level %d/%d iteration %d metric %.6g\n", label.c_str(), p.level + 1, p.levelCount,
                   p.iteration + 1, p.metric);
    }
    return true;
  };
}

void endProgress(bool quiet) {
  if (!quiet && isatty(fileno(stderr))) std::fprintf(stderr, "\n");
}

vobj::io::LoadRequest request(const Opts& o, int which) {
  vobj::io::LoadRequest r;
  if (!o.series.empty()) r.seriesUid = o.series[std::size_t(std::min<int>(which, int(o.series.size()) - 1))];
  if (!o.time.empty()) r.timeIndex = o.time[std::size_t(std::min<int>(which, int(o.time.size()) - 1))];
  return r;
}

// The moving object of a scene is placed on the fixed volume's object: its transform becomes
// worldFromMoving = worldFromFixed * fixedFromMoving, where worldFromFixed is the fixed object's
// transform (the identity when the fixed volume has no object in the scene: its patient frame is
// then the world). Only that object's "transform" changes; the rest of the file is kept. Read and
// checked before the registration runs, written after.
struct SceneEdit {
  std::string file;
  json scene;
  std::size_t object = 0;
  vobj::dmat4 worldFromFixed{1.0};
  std::string fixedObject;  // "" when the fixed volume has no object
};

// The fixed volume's object: `fixedObject` when given, otherwise the one object whose source is
// the FIXED file or folder (ArgumentError when several with different transforms are).
SceneEdit readScene(const std::string& file, const std::string& object, const std::string& fixedObject,
                    const std::string& fixedPath) {
  std::ifstream in(file);
  if (!in) throw vobj::IoError("cannot read the scene file", {file});
  std::stringstream text;
  text << in.rdbuf();
  SceneEdit e{file, {}, 0, vobj::dmat4(1.0), ""};
  try {
    e.scene = json::parse(text.str());
  } catch (const json::exception& err) {
    throw vobj::SceneError(std::string("not JSON: ") + err.what(), {file});
  }
  if (!e.scene.is_object() || !e.scene.contains("objects") || !e.scene["objects"].is_array())
    throw vobj::SceneError("no \"objects\" array", {file, "", "/objects"});
  const json& objects = e.scene["objects"];
  bool found = false;
  for (std::size_t i = 0; i < objects.size() && !found; ++i)
    if (objects[i].is_object() && objects[i].contains("id") && objects[i]["id"] == object) {
      e.object = i;
      found = true;
    }
  if (!found) throw vobj::SceneError("no object with id '" + object + "'", {file, "", "/objects"});
  // The whole scene is checked here (the transforms as the renderer reads them), no file loaded.
  const vobj::render::SceneSpec spec = vobj::render::parseSceneSpec(text.str(), file);
  if (!fixedObject.empty()) {
    for (const auto& o : spec.objects)
      if (o.object.id == fixedObject) {
        e.worldFromFixed = o.object.worldFromObject;
        e.fixedObject = fixedObject;
        return e;
      }
    throw vobj::SceneError("no object with id '" + fixedObject + "' (--fixed-object)", {file, "", "/objects"});
  }
  std::error_code ec;
  for (const auto& o : spec.objects) {
    if (o.object.id == object) continue;
    const auto src = std::find_if(spec.sources.begin(), spec.sources.end(),
                                  [&](const vobj::render::SourceSpec& s) { return s.id == o.source; });
    if (src == spec.sources.end() || src->path.empty() || !std::filesystem::equivalent(src->resolved, fixedPath, ec))
      continue;
    if (!e.fixedObject.empty() && e.worldFromFixed != o.object.worldFromObject)
      throw vobj::ArgumentError("objects '" + e.fixedObject + "' and '" + o.object.id + "' both show " + fixedPath +
                                    " with different transforms: name the one to register onto with --fixed-object",
                                {file});
    e.worldFromFixed = o.object.worldFromObject;
    if (e.fixedObject.empty()) e.fixedObject = o.object.id;
  }
  return e;
}

void writeScene(SceneEdit& e, const vobj::dmat4& fixedFromMoving) {
  const vobj::dmat4 m = e.worldFromFixed * fixedFromMoving;
  json flat = json::array();
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) flat.push_back(m[c][r]);
  e.scene["objects"][e.object]["transform"] = {{"matrix", flat}};
  vobj::writeFileAtomically(e.file, e.scene.dump(2) + "\n");
}

int runPair(const Opts& o) {
  if (o.fixed.empty() || o.moving.empty()) throw vobj::ArgumentError("give FIXED and MOVING (or --series-motion INPUT)");
  if (o.output.empty()) throw vobj::ArgumentError("give -o T.json for the transform");
  if (o.applyTo.empty() != o.object.empty()) throw vobj::ArgumentError("--apply-to SCENE.json and --object ID go together");
  if (!o.fixedObject.empty() && o.applyTo.empty()) throw vobj::ArgumentError("--fixed-object goes with --apply-to");
  const RegistrationParams base = paramsFrom(o, Metric::MattesMI);
  vobj::refuseOutputOverInput(o.output, {o.fixed, o.moving});
  if (!o.itk.empty()) vobj::refuseOutputOverInput(o.itk, {o.fixed, o.moving, o.output});
  std::optional<SceneEdit> scene;
  if (!o.applyTo.empty()) {
    scene = readScene(o.applyTo, o.object, o.fixedObject, o.fixed);
    std::fprintf(stderr, "register: object '%s' of %s goes onto %s\n", o.object.c_str(), o.applyTo.c_str(),
                 scene->fixedObject.empty() ? "the fixed volume's patient frame (no object of the scene shows it)"
                                            : ("object '" + scene->fixedObject + "', with its transform").c_str());
  }
  const vobj::Volume fixed = vobj::io::loadOne(o.fixed, request(o, 0));
  const vobj::Volume moving = vobj::io::loadOne(o.moving, request(o, 1));
  RegistrationParams p = base;
  p.progress = progressPrinter("register", o.quiet);
  const Initialisation init = chooseInitialisation(fixed, moving, p);
  std::fprintf(stderr, "register: %s %s, metric %s, initialisation %s: %s\n", toString(p.mode),
               o.fixed.c_str(), toString(p.metric), toString(init.method), init.note.c_str());
  RegistrationResult r;
  try {
    r = registerVolumes(fixed, moving, p);
  } catch (...) {
    endProgress(o.quiet);
    throw;
  }
  endProgress(o.quiet);
  json j{{"fixed", o.fixed}, {"moving", o.moving}, {"mode", toString(p.mode)}, {"metric", toString(p.metric)}};
  j.update(resultJson(r));
  writeJson(o.output, j);
  if (!o.itk.empty()) writeItkTransform(r, o.itk);
  if (scene) writeScene(*scene, r.fixedFromMoving);
  for (const auto& w : r.warnings) std::fprintf(stderr, "register: warning: %s\n", w.c_str());
  std::printf("%s: %s, %s%s, final metric %.6g, %.2f s\n", o.output.c_str(), toString(p.mode),
              toString(r.init.method), r.optimised ? " + optimised" : " (same Frame of Reference, not optimised)",
              r.finalMetric, r.seconds);
  return 0;
}

int runSeriesMotion(const Opts& o) {
  if (o.output.empty()) throw vobj::ArgumentError("give -o MOTION.json for the transforms");
  vobj::refuseOutputOverInput(o.output, {o.seriesMotion});
  RegistrationParams p = paramsFrom(o, Metric::Correlation);
  p.refineSameFrame = true;  // one Frame of Reference, and the motion is what is asked
  vobj::io::LoadRequest req;
  if (!o.series.empty()) req.seriesUid = o.series.front();
  const std::vector<vobj::Volume> points = vobj::io::load(o.seriesMotion, req);
  if (o.reference < 0 || o.reference >= int(points.size()))
    throw vobj::ArgumentError("--reference " + std::to_string(o.reference) + ": the series has time points 0 to " +
                                  std::to_string(points.size() - 1),
                              {o.seriesMotion});
  const vobj::Volume& ref = points[std::size_t(o.reference)];
  json list = json::array();
  for (std::size_t t = 0; t < points.size(); ++t) {
    json e{{"timeIndex", int(t)},
           {"timeValueMs", points[t].metadata.timeValueMs ? json(*points[t].metadata.timeValueMs) : json(nullptr)}};
    if (int(t) == o.reference) {
      e["fixedFromMoving"] = matrixJson(vobj::dmat4(1.0));
      e["reference"] = true;
    } else {
      RegistrationParams pt = p;
      pt.progress = progressPrinter("time point " + std::to_string(t), o.quiet);
      RegistrationResult r;
      try {
        r = registerVolumes(ref, points[t], pt);
      } catch (...) {
        endProgress(o.quiet);
        std::fprintf(stderr, "register: time point %zu of %s failed\n", t, o.seriesMotion.c_str());
        throw;
      }
      endProgress(o.quiet);
      e.update(resultJson(r));
      const vobj::dvec3 shift(r.fixedFromMoving[3]);
      std::printf("time point %zu: shift %.2f %.2f %.2f mm, %.2f s\n", t, shift.x, shift.y, shift.z, r.seconds);
    }
    list.push_back(e);
  }
  writeJson(o.output, json{{"input", o.seriesMotion},
                           {"reference", o.reference},
                           {"mode", toString(p.mode)},
                           {"metric", toString(p.metric)},
                           {"timePoints", list}});
  std::printf("%s: %zu time points against time point %d\n", o.output.c_str(), points.size(), o.reference);
  return 0;
}

vobj::cli::Registrar reg{
    "register", "Register MOVING onto FIXED (rigid/affine, ITK): fixedFromMoving as JSON", [](CLI::App& sub) {
      auto o = std::make_shared<Opts>();
      sub.add_option("fixed", o->fixed, "Fixed volume: DICOM folder/file or NIfTI");
      sub.add_option("moving", o->moving, "Moving volume, registered onto the fixed one");
      sub.add_option("-o,--output", o->output, "JSON file to write (fixedFromMoving, init, metric, levels, time)");
      sub.add_option("--mode", o->mode, "rigid|affine (default rigid)");
      sub.add_option("--init", o->init, "auto|frame|moments|centres (default auto)");
      sub.add_option("--metric", o->metric, "mi|ms|cc (default mi; cc for --series-motion)");
      sub.add_option("--sampling", o->sampling, "random|regular metric sampling (default random)");
      sub.add_option("--levels", o->levels, "Pyramid levels, shrink 2^(N-1)..1 (default 3)")->check(CLI::Range(1, 8));
      sub.add_option("--optimiser", o->optimiser,
                     "stochastic (new samples every iteration, default) | regular-step (one sample set per level)");
      sub.add_option("--samples", o->samples,
                     "Metric samples per iteration (stochastic) or per level (regular-step); default 2000")
          ->check(CLI::Range(200, 100000000));
      sub.add_option("--iterations", o->iterations, "Largest number of iterations per level (default 200)")
          ->check(CLI::Range(1, 100000));
      sub.add_option("--series", o->series, "SeriesInstanceUID to load: one for both inputs, or FIXED MOVING")
          ->expected(1, 2);
      sub.add_option("--time", o->time, "Time index to load: one for both inputs, or FIXED MOVING")->expected(1, 2);
      sub.add_flag("--refine", o->refine, "Optimise also when both share a Frame of Reference (auto gives the identity)");
      sub.add_flag("--mask", o->mask, "Use only the bodies (values above a body threshold) in the metric");
      sub.add_flag("-q,--quiet", o->quiet, "No progress output");
      sub.add_option("--itk", o->itk, "Also write the ITK transform (.tfm; maps fixed to moving points)");
      sub.add_option("--apply-to", o->applyTo,
                     "Scene file whose object --object is placed on the fixed volume's object (its transform "
                     "times fixedFromMoving)");
      sub.add_option("--object", o->object, "Object id in the --apply-to scene (the moving volume's object)");
      sub.add_option("--fixed-object", o->fixedObject,
                     "Object id of the fixed volume in the --apply-to scene (default: the object showing FIXED); "
                     "--object goes onto it, with its transform");
      sub.add_option("--series-motion", o->seriesMotion,
                     "Register every time point of this 4D series to --reference (one transform each)");
      sub.add_option("--reference", o->reference, "Reference time point for --series-motion (default 0)");
      return [o] { return o->seriesMotion.empty() ? runPair(*o) : runSeriesMotion(*o); };
    }};

}  // namespace
#endif
