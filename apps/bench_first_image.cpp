// `vobj bench first-image`: what a user waits for and what the process holds, from a scene file to
// its first image, for both renderers, each case in a fresh process (`vobj render` as a new user
// runs it): the whole time from the process's start to the first image written as PNG, and the
// process's peak resident memory then. The same process then renders the second frame after a
// camera move and after a transfer-function change, the frames of interaction. Scenes: the ACRIN
// CT (one object, and two objects at 10 % overlap), the generated torso CT of 512x512x900
// (written once as NIfTI into the cache folder), five of twenty generated cardiac phases of
// 512x512x300 fanned side by side, and all twenty played as four fans of five (a scene file
// whose animation steps the five objects' time points), with the peak memory and the segmented
// renderer's derived data against the default memory budget. Measured, never asserted
// (docs/performance.md).
#if defined(VOBJ_HAVE_RENDER) && defined(VOBJ_HAVE_SCENE_IO) && defined(VOBJ_HAVE_IO) && \
    __has_include("vobj/render/renderers/reference_renderer.h")
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "bench.h"
#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/io/load.h"
#include "vobj/io/nifti.h"
#include "vobj/render/accel/brick_slots.h"
#include "vobj/render/image/image_io.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/scene/animation.h"
#include "vobj/render/scene/scene_file.h"
#include "vobj/scene_io/file_resolver.h"

extern char** environ;

namespace vobj::bench {
namespace {

using namespace vobj::render;

struct Opts : CommonOpts {
  std::string data = kDataDir;
  std::string cache;  // "": <temporary folder>/vobj-bench-first-image
  std::vector<std::string> only;
  // Child mode: one case in this process.
  std::string childScene, childRenderer, childOut;
};

std::int64_t nowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// -- the child: one renderer on one scene, three frames ------------------------------------------

void orbit(Camera& c, double degrees) {
  const dmat4 r = rotation(c.up, degrees);
  c.position = c.target + dvec3(r * glm::dvec4(c.position - c.target, 0.0));
}

TransferFunction shifted(const TransferFunction& tf, float by) {
  std::vector<TransferPoint> p = tf.points();
  for (TransferPoint& x : p) x.value += by;
  return TransferFunction(p);
}

// The scene's sources and those its animation's time-point tracks switch to, each once.
std::vector<std::shared_ptr<DataSource>> allSources(const LoadedScene& l) {
  std::vector<std::shared_ptr<DataSource>> all = l.scene.sources;
  for (const Track& t : l.animation.tracks)
    for (const auto& [n, src] : t.sources)
      if (std::find(all.begin(), all.end(), src) == all.end()) all.push_back(src);
  return all;
}

int runChild(const Opts& o) {
  const auto t0 = std::chrono::steady_clock::now();
  LoadedScene loaded = scene_io::loadScene(o.childScene);
  json out;
  out["load_ms"] = msSince(t0);
  const std::vector<std::shared_ptr<DataSource>> sources = allSources(loaded);
  for (const auto& src : sources) src->setSingleCopy(true);  // as `vobj render` does
  if (o.threads > 0) loaded.scene.render.threads = o.threads;
  // An animated scene is played as `vobj animate` does, one frame per second of it: the first
  // image is its frame at 0 s, then the later frames, then the interaction frames on the last.
  double end = 0.0;
  for (const Track& tr : loaded.animation.tracks) end = std::max(end, tr.keys.back().time);
  const int frames = int(std::floor(end)) + 1;
  Scene s = frames > 1 ? sceneAt(loaded.scene, loaded.animation, 0.0) : loaded.scene;
  const auto renderer = makeRenderer(o.childRenderer);
  auto t = std::chrono::steady_clock::now();
  RenderStats st;
  const Image first = renderer->render(s, &st);
  writePng(o.childOut + ".png", toRgba8(first, s.background));
  out["first_image_clock_ns"] = nowNs();
  out["first_render_ms"] = msSince(t);
  for (const auto& [k, v] : st.phaseMs) out["first_phase_ms"][k] = v;
  out["first_peak_rss_bytes"] = peakResidentBytes();
  double derivedPeak = counter(st, "derived_peak_bytes");
  std::size_t voxels = 0;
  for (const auto& src : sources) voxels += src->volume().byteSize();
  out["voxel_bytes"] = voxels;
  out["frames"] = frames;
  double laterMs = 0.0;
  for (int frame = 1; frame < frames; ++frame) {
    s = sceneAt(loaded.scene, loaded.animation, double(frame));
    t = std::chrono::steady_clock::now();
    renderer->render(s, &st);
    laterMs += msSince(t);
    derivedPeak = std::max(derivedPeak, counter(st, "derived_peak_bytes"));
  }
  out["later_frames_ms"] = laterMs;
  // Interaction: the camera orbits 15 degrees about its up axis, then every transfer function
  // moves 100 units down (more of the data becomes visible).
  orbit(s.camera, 15.0);
  t = std::chrono::steady_clock::now();
  renderer->render(s, &st);
  out["camera_move_ms"] = msSince(t);
  for (VObject& obj : s.objects) {
    obj.transfer = shifted(obj.transfer, -100.0f);
    for (Region& r : obj.regions) r.transfer = shifted(r.transfer, -100.0f);
  }
  t = std::chrono::steady_clock::now();
  renderer->render(s, &st);
  out["transfer_change_ms"] = msSince(t);
  out["peak_rss_bytes"] = peakResidentBytes();
  out["derived_peak_bytes"] = std::max(derivedPeak, counter(st, "derived_peak_bytes"));
  out["memory_budget_bytes"] = defaultMemoryBudget();
  std::ofstream(o.childOut + ".json") << out.dump() << "\n";
  return 0;
}

// -- the parent: scenes, cases, table -------------------------------------------------------------

struct Case {
  std::string name, what;
  fs::path scene;
  bool oneObject = false;
};

SourceSpec fileSource(const std::string& id, const fs::path& path) {
  SourceSpec s;
  s.id = id;
  s.path = fs::absolute(path).string();
  return s;
}

// One object with the CT preset, framed from the front; `dims` and `worldFromVoxel` are the CT's
// (`ct` may be a stand-in of the same id: only the scene file is written from this scene).
Scene ctScene(const std::shared_ptr<DataSource>& ct, glm::ivec3 dims, const dmat4& worldFromVoxel, int size) {
  Scene s;
  s.sources = {ct};
  VObject o;
  o.id = "ct";
  o.source = ct;
  o.transfer = synth::ctTransfer();
  const dvec3 lo = transformPoint(worldFromVoxel, dvec3(-0.5)), hi = transformPoint(worldFromVoxel, dvec3(dims) - 0.5);
  s.objects = {o};
  s.camera = synth::framingCamera(0.5 * (lo + hi), 0.5 * glm::length(hi - lo), dvec3(0.0, 1.0, 0.0));
  s.render.width = s.render.height = size;
  s.render.stepMm = 1.0;
  return s;
}

std::vector<Case> prepareCases(const Opts& o, const fs::path& dir) {
  std::vector<Case> cases;
  const auto wanted = [&](const std::string& n) {
    return o.only.empty() || std::find(o.only.begin(), o.only.end(), n) != o.only.end();
  };
  const fs::path acrin = fs::path(o.data) / "acrin-nsclc-fdg-pet" / "CT";
  if ((wanted("acrin-ct") || wanted("acrin-ct-overlap")) && fs::exists(acrin)) {
    std::vector<Volume> v = io::load(acrin);
    auto ct = std::make_shared<DataSource>("ct", std::make_shared<const Volume>(std::move(v.front())));
    const std::vector<SourceSpec> sources = {fileSource("ct", acrin)};
    if (wanted("acrin-ct")) {
      const fs::path f = dir / "acrin_ct.json";
      saveScene(f, ctScene(ct, ct->volume().dims(), ct->volume().worldFromVoxel(), 512), sources);
      cases.push_back({"acrin-ct", "ACRIN CT 512x512x135, one object, 512x512", f, true});
    }
    if (wanted("acrin-ct-overlap")) {
      RenderOpts ro;
      ro.width = ro.height = 256;
      ro.stepMm = 1.0;
      const fs::path f = dir / "acrin_ct_overlap.json";
      saveScene(f, overlapScene(ct, 0.10, ro), sources);
      cases.push_back({"acrin-ct-overlap", "ACRIN CT, two objects at 10 % overlap, 256x256", f, false});
    }
  } else if (wanted("acrin-ct") || wanted("acrin-ct-overlap")) {
    std::printf("first-image: %s absent, ACRIN cases skipped\n", acrin.string().c_str());
  }
  if (wanted("torso-900")) {
    const fs::path nii = dir / "torso_ct_512x512x900.nii";
    const glm::ivec3 dims(512, 512, 900);
    const dvec3 spacing(0.8, 0.8, 0.5);
    if (!fs::exists(nii)) {
      std::printf("first-image: writing %s (once)\n", nii.string().c_str());
      std::fflush(stdout);
      io::writeNifti(synth::makeTorsoCt(dims, spacing), nii);
    }
    const io::NiftiVolumeInfo info = io::readNiftiInfo(nii).front();
    const auto standIn = synth::makeSource("ct", Volume({1, 1, 1}, VoxelType::Int16, info.worldFromVoxel));
    const fs::path f = dir / "torso_900.json";
    saveScene(f, ctScene(standIn, info.dims, info.worldFromVoxel, 512), {fileSource("ct", nii)});
    cases.push_back({"torso-900", "generated torso CT 512x512x900 (NIfTI), one object, 512x512", f, true});
  }
  if (wanted("cardiac-fan") || wanted("cardiac-20")) {
    // Five of twenty phases of a beating heart, side by side (the paper's fanning in time): one
    // generated source per shown phase, so the scene pays for five.
    const glm::ivec3 dims(512, 512, 300);
    const dvec3 spacing(0.4, 0.4, 0.4);
    Scene s;
    std::vector<SourceSpec> specs;
    const double width = spacing.x * dims.x;
    for (int i = 0; i < 5; ++i) {
      SourceSpec spec;
      spec.id = "phase" + std::to_string(4 * i);
      spec.phantom = synth::PhantomSpec{"cardiac", dims, spacing, VoxelType::Int16,
                                        {{"phase", double(4 * i)}, {"phase_count", 20.0}}};
      specs.push_back(spec);
      auto src = synth::makeSource(spec.id, Volume({1, 1, 1}, VoxelType::Int16, dmat4(1.0)));
      s.sources.push_back(src);
      VObject obj;
      obj.id = spec.id;
      obj.source = src;
      obj.transfer = synth::rampTransfer(150.0f, 300.0f, glm::vec3(0.9f, 0.3f + 0.15f * float(i), 0.3f), 0.4f);
      obj.worldFromObject = translation(dvec3((double(i) - 2.0) * 0.8 * width, 0.0, 0.0));
      s.objects.push_back(obj);
    }
    s.camera = synth::framingCamera(dvec3(0.0), 2.2 * width, dvec3(0.0, 1.0, 0.0));
    s.render.width = 768;
    s.render.height = 384;
    s.render.stepMm = 0.5;
    if (wanted("cardiac-fan")) {
      const fs::path f = dir / "cardiac_fan.json";
      saveScene(f, s, specs);
      cases.push_back(
          {"cardiac-fan", "5 of 20 generated cardiac phases 512x512x300, fanned, 768x384", f, false});
    }
    if (wanted("cardiac-20")) {
      // All twenty: the same fan steps through phases 0-4, 5-9, 10-14 and 15-19, one fan a second
      // (each object a step track of its source's time point; the scene loads every phase a track
      // names).
      for (int i = 0; i < 5; ++i) {
        specs[std::size_t(i)].id = "phase" + std::to_string(i);
        specs[std::size_t(i)].phantom->params["phase"] = double(i);
        s.sources[std::size_t(i)] =
            synth::makeSource(specs[std::size_t(i)].id, Volume({1, 1, 1}, VoxelType::Int16, dmat4(1.0)));
        s.objects[std::size_t(i)].source = s.sources[std::size_t(i)];
      }
      const fs::path f = dir / "cardiac_20.json";
      saveScene(f, s, specs);
      json doc = json::parse(std::ifstream(f));
      json tracks = json::array();
      for (int i = 0; i < 5; ++i) {
        json keys = json::array();
        for (int fan = 0; fan < 4; ++fan) keys.push_back({{"time", fan}, {"value", 5 * fan + i}});
        tracks.push_back({{"object", s.objects[std::size_t(i)].id},
                          {"property", "time_index"},
                          {"interpolation", "step"},
                          {"keys", keys}});
      }
      doc["animation"] = {{"tracks", tracks}};
      std::ofstream(f) << doc.dump(2) << "\n";
      cases.push_back({"cardiac-20",
                       "all 20 generated cardiac phases 512x512x300 as four fans of five, 768x384", f,
                       false});
    }
  }
  return cases;
}

struct Result {
  double firstMs = 0, loadMs = 0, renderMs = 0, firstPeakMb = 0, cameraMs = 0, transferMs = 0, peakMb = 0,
         voxelMb = 0, cpuMs = 0, laterFramesMs = 0, derivedPeakMb = 0, budgetMb = 0;
  int frames = 1;
};

Result runCase(const Opts& o, const Case& c, const std::string& renderer, const fs::path& dir) {
  const std::string out = (dir / (c.name + "-" + renderer)).string();
  std::vector<std::string> args = {"/proc/self/exe", "bench", "first-image", "--child-scene", c.scene.string(),
                                   "--child-renderer", renderer, "--child-out", out};
  if (o.threads > 0) args.insert(args.end(), {"--threads", std::to_string(o.threads)});
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const std::int64_t start = nowNs();
  pid_t pid = 0;
  if (posix_spawn(&pid, "/proc/self/exe", nullptr, nullptr, argv.data(), environ) != 0)
    throw IoError("first-image: cannot start a child process (/proc/self/exe)");
  int status = 0;
  rusage ru{};
  wait4(pid, &status, 0, &ru);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw ArgumentError("first-image: the " + renderer + " case of " + c.name + " failed (exit status " +
                        std::to_string(status) + ")");
  std::ifstream in(out + ".json");
  const json j = json::parse(in);
  Result r;
  r.firstMs = double(j["first_image_clock_ns"].get<std::int64_t>() - start) * 1e-6;
  r.firstPeakMb = j["first_peak_rss_bytes"].get<double>() / 1048576.0;
  r.cameraMs = j["camera_move_ms"].get<double>();
  r.transferMs = j["transfer_change_ms"].get<double>();
  r.loadMs = j["load_ms"].get<double>();
  r.renderMs = j["first_render_ms"].get<double>();
  r.peakMb = j["peak_rss_bytes"].get<double>() / 1048576.0;
  r.voxelMb = j["voxel_bytes"].get<double>() / 1048576.0;
  r.frames = j["frames"].get<int>();
  r.laterFramesMs = j["later_frames_ms"].get<double>();
  r.derivedPeakMb = j["derived_peak_bytes"].get<double>() / 1048576.0;
  r.budgetMb = j["memory_budget_bytes"].get<double>() / 1048576.0;
  r.cpuMs = double(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) * 1e3 + double(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) * 1e-3;
  return r;
}

int runFirstImage(const Opts& o) {
  if (!o.childScene.empty()) return runChild(o);
  const fs::path dir = o.cache.empty() ? fs::temp_directory_path() / "vobj-bench-first-image" : fs::path(o.cache);
  fs::create_directories(dir);
  const std::vector<Case> cases = prepareCases(o, dir);
  const int threads = o.threads > 0 ? o.threads : defaultThreadCount();
  std::printf("first-image benchmark: whole process (start to first PNG), %d threads, median of %d runs, "
              "each in a fresh process; then the 2nd frame after a 15 degree orbit and after a transfer "
              "function 100 units lower\n",
              threads, o.runs);
  std::printf("%-17s %-10s %9s %8s %9s %9s %9s %9s %10s %8s %9s %9s\n", "scene", "renderer", "first ms",
              "load ms", "render ms", "peak MB", "voxel MB", "bound MB", "camera ms", "tf ms", "peak2 MB", "cpu ms");
  json out = {{"benchmark", "first-image"}, {"threads", threads}, {"runs", o.runs}, {"cases", json::array()}};
  for (const Case& c : cases) {
    std::vector<Result> ref, seg;
    for (int run = 0; run < o.runs; ++run) {  // interleaved: drift in the machine's load hits both
      ref.push_back(runCase(o, c, "reference", dir));
      seg.push_back(runCase(o, c, "segmented", dir));
    }
    const auto med = [](const std::vector<Result>& rs, double Result::*m) {
      std::vector<double> v;
      for (const Result& r : rs) v.push_back(r.*m);
      return median(v);
    };
    json jc = {{"scene", c.name}, {"what", c.what}};
    for (const auto& [name, rs] : {std::pair<std::string, const std::vector<Result>*>{"reference", &ref},
                                   std::pair<std::string, const std::vector<Result>*>{"segmented", &seg}}) {
      const double voxel = med(*rs, &Result::voxelMb);
      const double bound = c.oneObject ? 1.5 * voxel + 200.0 : 0.0;
      std::printf("%-17s %-10s %9.0f %8.0f %9.0f %9.0f %9.0f %9s %10.0f %8.0f %9.0f %9.0f\n", c.name.c_str(),
                  name.c_str(), med(*rs, &Result::firstMs), med(*rs, &Result::loadMs), med(*rs, &Result::renderMs),
                  med(*rs, &Result::firstPeakMb), voxel, c.oneObject ? std::to_string(int(bound)).c_str() : "-",
                  med(*rs, &Result::cameraMs), med(*rs, &Result::transferMs), med(*rs, &Result::peakMb),
                  med(*rs, &Result::cpuMs));
      jc[name] = {{"first_image_ms", med(*rs, &Result::firstMs)},
                  {"load_ms", med(*rs, &Result::loadMs)},
                  {"first_render_ms", med(*rs, &Result::renderMs)},
                  {"first_peak_rss_mb", med(*rs, &Result::firstPeakMb)},
                  {"camera_move_ms", med(*rs, &Result::cameraMs)},
                  {"transfer_change_ms", med(*rs, &Result::transferMs)},
                  {"peak_rss_mb", med(*rs, &Result::peakMb)},
                  {"process_cpu_ms", med(*rs, &Result::cpuMs)},
                  {"voxel_mb", voxel},
                  {"frames", rs->front().frames},
                  {"later_frames_ms", med(*rs, &Result::laterFramesMs)},
                  {"derived_peak_mb", med(*rs, &Result::derivedPeakMb)},
                  {"memory_budget_mb", med(*rs, &Result::budgetMb)}};
      if (rs->front().frames > 1)
        std::printf(
            "%-17s %-10s %d frames: later frames %.0f ms in all; peak %.0f MB, derived data at most %.0f MB, "
            "default memory budget %.0f MB\n",
            "", name.c_str(), rs->front().frames, med(*rs, &Result::laterFramesMs), med(*rs, &Result::peakMb),
            med(*rs, &Result::derivedPeakMb), med(*rs, &Result::budgetMb));
    }
    const double speedup = med(ref, &Result::firstMs) / med(seg, &Result::firstMs);
    const double renderSpeedup = med(ref, &Result::renderMs) / med(seg, &Result::renderMs);
    std::printf("%-17s segmented/reference speed: first image %.2fx, its render alone %.2fx; %s\n", "", speedup,
                renderSpeedup, c.what.c_str());
    jc["first_image_speedup"] = speedup;
    jc["first_render_speedup"] = renderSpeedup;
    out["cases"].push_back(jc);
  }
  writeJson(o.json, out);
  return 0;
}

const Registrar reg{"first-image",
                    "scene file to first image (whole process) and peak memory, both renderers, plus the "
                    "frames after a camera move and a transfer-function change",
                    [](CLI::App& sub) {
                      auto o = std::make_shared<Opts>();
                      o->runs = 3;
                      addCommonOptions(sub, *o, "fresh processes per case (median)");
                      addDataOption(sub, o->data);
                      sub.add_option("--cache", o->cache,
                                     "folder for the scene files and the generated torso (default: the "
                                     "temporary folder's vobj-bench-first-image)");
                      sub.add_option(
                          "--only", o->only,
                          "cases to run: acrin-ct, acrin-ct-overlap, torso-900, cardiac-fan, cardiac-20");
                      sub.add_option("--child-scene", o->childScene)->group("");  // one case (internal)
                      sub.add_option("--child-renderer", o->childRenderer)->group("");
                      sub.add_option("--child-out", o->childOut)->group("");
                      return [o] { return runFirstImage(*o); };
                    }};

}  // namespace
}  // namespace vobj::bench
#endif
