// `vobj animate SCENE.json -o DIR`: every frame of a scene file's key-frame animation as PNG, and
// a video through ffmpeg. One renderer renders every frame, so what it derives per data source
// (bricks, octrees, gradient records) and per transfer function (visibility) is built once and
// reused: a transform key rebuilds nothing, a transfer-function key one object's visibility.
// --presentation plays the scene file's teaching tour instead (its bookmarks with animated
// transitions, presentation.h); a scene with a presentation and no animation plays it anyway.
// Under `mpirun -np N` the N processes share the frames (frame_share.h); the images are the same.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "command.h"
#include "frame_share.h"
#include "vobj/core/atomic_file.h"
#include "vobj/core/error.h"
#include "vobj/core/parallel.h"

#if defined(VOBJ_HAVE_RENDER) && defined(VOBJ_HAVE_SCENE_IO)
#include "vobj/render/image/image_io.h"
#include "vobj/render/renderers/renderer.h"
#include "vobj/render/scene/animation.h"
#include "vobj/render/scene/scene_file.h"
#include "vobj/render/scene/validate.h"
#include "vobj/scene_io/file_resolver.h"

namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

struct Options {
  std::string scene;
  std::string outDir;
  std::string video;
  std::string statsOutput;
  std::string renderer = "segmented";
  std::string size;
  std::string frames;
  double fps = 0.0;
  double stepMm = -1.0;  // -1: the scene's
  bool quiet = false;
  bool presentation = false;
};

// "WxH" -> width, height (each checked by the library's image-edge rule).
std::pair<int, int> parseSize(const std::string& s) {
  const auto x = s.find('x');
  char* end = nullptr;
  if (x == std::string::npos) throw vobj::ArgumentError("--size: '" + s + "' is not WxH (e.g. 640x480)");
  const long long w = std::strtoll(s.c_str(), &end, 10);
  if (end != s.c_str() + x) throw vobj::ArgumentError("--size: '" + s + "' is not WxH (e.g. 640x480)");
  const long long h = std::strtoll(s.c_str() + x + 1, &end, 10);
  if (*end != '\0' || end == s.c_str() + x + 1) throw vobj::ArgumentError("--size: '" + s + "' is not WxH (e.g. 640x480)");
  for (const auto& [key, v] : {std::pair{"width", w}, std::pair{"height", h}})
    if (const auto p = vobj::render::checkImageEdge(key, v)) throw vobj::ArgumentError("--size: " + p->message);
  return {int(w), int(h)};
}

// "A:B" (inclusive frame indices, either side may be empty) within [0, count - 1].
std::pair<int, int> parseFrames(const std::string& s, int count) {
  if (s.empty()) return {0, count - 1};
  const auto c = s.find(':');
  const auto num = [&](const std::string& t, int dflt) {
    if (t.empty()) return dflt;
    char* end = nullptr;
    const long long v = std::strtoll(t.c_str(), &end, 10);
    if (*end != '\0') throw vobj::ArgumentError("--frames: '" + s + "' is not A:B (frame numbers from 0)");
    return int(std::clamp<long long>(v, -1, 1LL << 30));
  };
  const int a = c == std::string::npos ? num(s, 0) : num(s.substr(0, c), 0);
  const int b = c == std::string::npos ? a : num(s.substr(c + 1), count - 1);
  if (a < 0 || b < a || b >= count)
    throw vobj::ArgumentError("--frames: '" + s + "' is not within 0:" + std::to_string(count - 1) + " (the animation has " +
                              std::to_string(count) + " frames)");
  return {a, b};
}

// The ffmpeg executable on PATH, or "" when there is none.
std::string findOnPath(const std::string& name) {
  const char* path = std::getenv("PATH");
  std::string p = path ? path : "";
  std::size_t start = 0;
  while (start <= p.size()) {
    const std::size_t end = std::min(p.find(':', start), p.size());
    const fs::path candidate = fs::path(end > start ? p.substr(start, end - start) : ".") / name;
    if (::access(candidate.c_str(), X_OK) == 0 && fs::is_regular_file(candidate)) return candidate.string();
    start = end + 1;
  }
  return "";
}

// Runs argv[0] with arguments (no shell: paths need no quoting); its exit code.
int runProcess(const std::vector<std::string>& args) {
  std::vector<char*> argv;
  for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) throw vobj::IoError("cannot start " + args[0]);
  if (pid == 0) {
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0)
    if (errno != EINTR) throw vobj::IoError("lost " + args[0]);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

std::string frameName(int i) {
  char b[32];
  std::snprintf(b, sizeof b, "frame_%05d.png", i);
  return b;
}

// Everything the renderer may derive data for: the scene's sources and every time point.
std::uint64_t derivedBuilds(const vobj::render::Scene& base, const vobj::render::Animation& a) {
  std::set<const vobj::render::DataSource*> all;
  for (const auto& s : base.sources) all.insert(s.get());
  for (const auto& o : base.objects) all.insert(o.source.get());
  for (const auto& t : a.tracks)
    for (const auto& [n, s] : t.sources) all.insert(s.get());
  std::uint64_t n = 0;
  for (const auto* s : all)
    if (s) n += s->derivedBuildCount();
  return n;
}

double counter(const vobj::render::RenderStats& st, const char* name) {
  for (const auto& [k, v] : st.counters)
    if (k == name) return v;
  return 0.0;
}

void progress(int done, int total, double elapsedS, bool tty) {
  const double perFrame = done > 0 ? elapsedS / done : 0.0;
  const double left = perFrame * (total - done);
  const int width = 30, filled = total > 0 ? done * width / total : width;
  std::fprintf(stderr, "%sanimate: [%s%s] %d/%d frames, %.2f s/frame, %.0f s left%s", tty ? "\r" : "",
               std::string(std::size_t(filled), '#').c_str(), std::string(std::size_t(width - filled), '.').c_str(),
               done, total, perFrame, left, tty ? (done == total ? "\n" : "") : "\n");
  std::fflush(stderr);
}

// What the frames of one process gave: their statistics as one JSON object a line.
struct Rendered {
  std::string frameLines;
  std::string ffmpeg;
  double fps = 0.0, loadS = 0.0;
  int first = 0, last = -1, width = 0, height = 0, tourSteps = -1;  // tourSteps -1: an animation
};

// Loads the scene and renders this process's share of the frames: every share.size()-th one.
Rendered renderShare(const Options& o, const vobj::cli::FrameShare& share) {
  using namespace vobj::render;
  if (o.outDir.empty()) throw vobj::ArgumentError("give -o DIR for the frames");
  Rendered r;
  // A missing ffmpeg is said before any frame is rendered.
  if (!o.video.empty()) {
    r.ffmpeg = findOnPath("ffmpeg");
    if (r.ffmpeg.empty())
      throw vobj::ArgumentError("--video needs ffmpeg, which is not on PATH: install it (Debian package 'ffmpeg', "
                                "listed in scripts/packages.txt) or leave --video out to write the PNG frames only");
  }
  const auto t0 = Clock::now();
  LoadedScene loaded = vobj::scene_io::loadScene(o.scene);
  r.loadS = std::chrono::duration<double>(Clock::now() - t0).count();
  std::vector<fs::path> inputs{o.scene};
  for (const SourceSpec& s : loaded.sources) inputs.insert(inputs.end(), {s.resolved, s.labelResolved});
  for (const std::string* out : {&o.video, &o.statsOutput})
    if (!out->empty()) vobj::refuseOutputOverInput(*out, inputs);
  Scene& base = loaded.scene;
  if (!o.size.empty()) std::tie(base.render.width, base.render.height) = parseSize(o.size);
  if (o.stepMm != -1.0) {
    if (const auto p = checkStepMm(o.stepMm)) throw vobj::ArgumentError("--step: " + p->message);
    base.render.stepMm = o.stepMm;
  }
  // The processes on one machine split its cores.
  base.render.threads = std::max(1, vobj::defaultThreadCount() / share.localSize());
  r.width = base.render.width;
  r.height = base.render.height;
  const Animation& anim = loaded.animation;
  const Presentation& tour = loaded.presentation;
  if (o.presentation && tour.empty())
    throw vobj::ArgumentError("--presentation: the scene has no \"presentation\" (docs/scene-format.md)",
                              {o.scene});
  const bool touring = o.presentation || (anim.empty() && !tour.empty());
  if (touring) r.tourSteps = int(tour.steps.size());
  r.fps = o.fps > 0.0 ? o.fps : (touring ? tour.fps : anim.fps);
  const int count = touring ? tour.frameCount(r.fps) : anim.frameCount(r.fps);
  std::tie(r.first, r.last) = parseFrames(o.frames, count);
  fs::create_directories(o.outDir);
  for (int i = r.first; i <= r.last; ++i) vobj::refuseOutputOverInput(fs::path(o.outDir) / frameName(i), inputs);

  const auto renderer = makeRenderer(o.renderer);
  // Only the first process shows progress, of its own share (the others' take as long).
  const bool show = !o.quiet && share.leader();
  const bool tty = show && ::isatty(2);
  const auto tr = Clock::now();
  int mine = 0, done = 0;
  for (int i = r.first; i <= r.last; ++i) mine += (i - r.first) % share.size() == share.rank();
  if (show && share.size() > 1)
    std::fprintf(stderr, "animate: %d processes share the %d frames; the progress is of the first one's %d\n",
                 share.size(), r.last - r.first + 1, mine);
  for (int i = r.first; i <= r.last; ++i) {
    if ((i - r.first) % share.size() != share.rank()) continue;
    const double t = double(i) / r.fps;
    const Scene scene = touring ? presentationAt(base, tour, t) : sceneAt(base, anim, t);
    const std::uint64_t builds0 = derivedBuilds(base, anim);
    RenderStats st;
    const Image img = renderer->render(scene, &st);
    const std::uint64_t builds = derivedBuilds(base, anim) - builds0;
    writePng(fs::path(o.outDir) / frameName(i), toRgba8(img, scene.background));
    const nlohmann::json frame{{"frame", i},
                               {"time_s", t},
                               {"step", touring ? nlohmann::json(tour.steps[std::size_t(tour.stepAt(t))].bookmark)
                                                : nlohmann::json(nullptr)},
                               {"process", share.rank()},
                               {"render_ms", st.totalMs},
                               {"samples", st.samples},
                               {"derived_builds", builds},
                               {"visibility_builds", counter(st, "visibility_builds")},
                               {"bricks_filled", counter(st, "bricks_filled")}};
    r.frameLines += frame.dump() + "\n";
    ++done;
    if (show && (tty || done == mine || done % std::max(1, mine / 10) == 0))
      progress(done, mine, std::chrono::duration<double>(Clock::now() - tr).count(), tty);
  }
  return r;
}

int run(const Options& o) {
  const vobj::cli::FrameShare share;
  const auto tr = Clock::now();
  Rendered r;
  std::exception_ptr failed;
  try {
    r = renderShare(o, share);
  } catch (...) {
    failed = std::current_exception();
  }
  // Every process reaches this point, failed or not, so none waits for another forever.
  if (!share.allOk(!failed)) {
    if (failed) std::rethrow_exception(failed);
    throw vobj::Error("another process of this mpirun failed: its message says why; nothing was encoded");
  }
  const std::string lines = share.gather(r.frameLines);
  if (!share.leader()) return 0;
  const double renderS = std::chrono::duration<double>(Clock::now() - tr).count() - r.loadS;
  nlohmann::json frames = nlohmann::json::array();
  std::uint64_t samples = 0;
  for (std::size_t a = 0, b; a < lines.size(); a = b + 1) {
    b = lines.find('\n', a);
    frames.push_back(nlohmann::json::parse(lines.substr(a, b - a)));
    samples += frames.back()["samples"].get<std::uint64_t>();
  }
  std::sort(frames.begin(), frames.end(),
            [](const nlohmann::json& x, const nlohmann::json& y) { return x["frame"] < y["frame"]; });
  const int total = r.last - r.first + 1;
  if (!o.video.empty()) {
    // Encoded to a temporary file beside the target, then renamed: a failed encode keeps the old video.
    vobj::writeFileAtomically(o.video, [&](const fs::path& tmp) {
      const int rc = runProcess({r.ffmpeg, "-y", "-loglevel", "error", "-framerate", std::to_string(r.fps),
                                 "-start_number", std::to_string(r.first), "-i",
                                 (fs::path(o.outDir) / "frame_%05d.png").string(), "-frames:v", std::to_string(total),
                                 "-vf", "pad=ceil(iw/2)*2:ceil(ih/2)*2", "-c:v", "libx264", "-pix_fmt", "yuv420p",
                                 "-f", "mp4", tmp.string()});
      if (rc != 0) throw vobj::IoError("ffmpeg failed (exit " + std::to_string(rc) + ")", {o.video, "", ""});
    });
  }
  if (!o.statsOutput.empty()) {
    nlohmann::json j;
    j["renderer"] = o.renderer;
    j["fps"] = r.fps;
    j["processes"] = share.size();
    j["frames"] = frames;
    j["load_s"] = r.loadS;
    j["render_s"] = renderS;
    vobj::writeFileAtomically(o.statsOutput, j.dump(2) + "\n");
  }
  std::printf("%s: %d frames (%d to %d) of %dx%d at %g fps%s%s, %.2f s per frame, %llu samples%s%s\n",
              o.outDir.c_str(), total, r.first, r.last, r.width, r.height, r.fps,
              r.tourSteps >= 0 ? (", a presentation of " + std::to_string(r.tourSteps) + " steps").c_str() : "",
              share.size() > 1 ? (", " + std::to_string(share.size()) + " processes").c_str() : "", renderS / total,
              static_cast<unsigned long long>(samples), o.video.empty() ? "" : ", video ", o.video.c_str());
  return 0;
}

vobj::cli::Registrar reg{
    "animate", "Render a scene file's key-frame animation to PNG frames (and a video)", [](CLI::App& sub) {
      auto o = std::make_shared<Options>();
      sub.add_option("scene", o->scene, "Scene file with an \"animation\" (docs/scene-format.md)")->required();
      sub.add_option("-o,--output", o->outDir, "Folder for the frames (frame_00000.png, ...)")->required();
      sub.add_option("--fps", o->fps, "Frames per second (default: the animation's, else 25)")
          ->check(CLI::Range(1e-3, 1000.0));
      sub.add_option("--size", o->size, "Image size WxH (overrides the scene)");
      sub.add_option("--frames", o->frames, "Frames A:B to render, inclusive, from 0 (default: all)");
      sub.add_option("--video", o->video, "Also encode the frames as H.264 MP4 with ffmpeg");
      sub.add_option("--stats", o->statsOutput,
                     "Per-frame counters as JSON (render time, samples, derived_builds, visibility_builds, bricks_filled)");
      sub.add_option("--step", o->stepMm, "Sample step in mm (overrides the scene; 0.001 to 1000)");
      std::string names;
      for (const auto& n : vobj::render::rendererNames()) names += (names.empty() ? "" : "|") + n;
      sub.add_option("--renderer", o->renderer, "Renderer: " + names + " (default: segmented)");
      sub.add_flag("-q,--quiet", o->quiet, "No progress line");
      sub.add_flag(
          "--presentation", o->presentation,
          "Play the scene's presentation (its bookmarks with animated transitions) instead of its animation");
      return [o] { return run(*o); };
    }};

}  // namespace
#endif
