// `vobj bench vtk`: VTK's CPU ray caster (vtkFixedPointVolumeRayCastMapper, set up by
// ../shared/tools/vtk-peer) against vobj on the same phantom, transfer function, camera and step, in
// one run: each renders a first frame and five later frames, each after a 2-degree turn of the
// camera about its up vector (wall and CPU time), and the images at the first camera are compared,
// shaded and with shading off (VTK leaves voxels of zero gradient unlit). VTK runs in a
// child process (scripts/vtk-peer-image, /usr/bin/python3 with python3-vtk9) under the X display
// of DISPLAY or a virtual one from xvfb-run; without the peer, VTK or a display the bench says so
// and skips. docs/performance.md, "Against VTK", has the numbers.
#if defined(VOBJ_HAVE_RENDER) && defined(VOBJ_HAVE_SCENE_IO)
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <regex>
#include <string>
#include <vector>

#include "bench.h"
#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/render/image/image_io.h"
#include "vobj/render/renderers/segmented_renderer.h"
#include "vobj/scene_io/file_resolver.h"

#ifndef VOBJ_VTK_PEER_SCRIPT
#define VOBJ_VTK_PEER_SCRIPT "scripts/vtk-peer-image"
#endif

namespace vobj::bench {
namespace {

using namespace vobj::render;

struct Opts {
  std::string peer = "../shared/tools/vtk-peer";
  std::string python = "/usr/bin/python3";
  std::string out;  // "": a folder under the temporary folder
  std::string json;
  int n = 256, width = 512;
  int laterFrames = 5;  // as the peer renders them
  double turnDegrees = 2.0;
};

int skip(const std::string& why) {
  std::printf("vtk benchmark skipped: %s\n", why.c_str());
  return 0;
}

std::string readText(const fs::path& p) {
  std::ifstream in(p);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

Camera turned(const Camera& c, double degrees) {
  Camera o = c;
  o.position = c.target + transformVector(rotation(glm::normalize(c.up), degrees), c.position - c.target);
  return o;
}

int run(const Opts& o) {
  if (!fs::exists(o.peer)) return skip("the VTK peer " + o.peer + " is not there (--peer)");
  if (!fs::exists(VOBJ_VTK_PEER_SCRIPT)) return skip(std::string("the driver ") + VOBJ_VTK_PEER_SCRIPT + " is not there");
  if (access(o.python.c_str(), X_OK) != 0) return skip(o.python + " is not there (--python)");
  const fs::path dir = o.out.empty() ? fs::temp_directory_path() / ("vobj_bench_vtk_" + std::to_string(getpid()))
                                     : fs::path(o.out);
  fs::create_directories(dir);
  if (runProgram({o.python, "-c", "import vtk"}, dir / "import.txt") != 0)
    return skip("VTK's Python module does not load in " + o.python + " (Debian package python3-vtk9): " +
                readText(dir / "import.txt").substr(0, 200));
  std::vector<std::string> args;
  if (!std::getenv("DISPLAY")) {
    const std::string xvfb = findOnPath("xvfb-run");
    if (xvfb.empty()) return skip("no X display (DISPLAY unset) and no xvfb-run (Debian package xvfb)");
    args = {xvfb, "-a"};
  }
  args.insert(args.end(), {o.python, VOBJ_VTK_PEER_SCRIPT, o.peer, std::to_string(o.n), std::to_string(o.width),
                           dir.string()});
  std::printf("vtk benchmark: phantom %d^3 int16, %dx%d, step 1 voxel, shaded; VTK's vtkFixedPointVolumeRayCastMapper "
              "(%s) against vobj's segmented renderer, %d threads\n",
              o.n, o.width, o.width, o.peer.c_str(), defaultThreadCount());
  std::fflush(stdout);
  const int rc = runProgram(args, dir / "vtk.txt");
  const std::string log = readText(dir / "vtk.txt");
  std::smatch m;
  const std::regex timing(R"(first ([0-9.]+) s, later median ([0-9.]+) s, min ([0-9.]+) s)");
  if (rc != 0 || !std::regex_search(log, m, timing) || !fs::exists(dir / "scene.json") || !fs::exists(dir / "vtk.png"))
    return skip("the VTK peer failed (exit " + std::to_string(rc) + ", log " + (dir / "vtk.txt").string() +
                "): " + log.substr(0, 300));
  const double vtkFirst = std::stod(m[1]) * 1e3, vtkLater = std::stod(m[2]) * 1e3, vtkMin = std::stod(m[3]) * 1e3;
  const std::regex cpuTiming(R"(cpu first ([0-9.]+) s, later median ([0-9.]+) s)");
  std::smatch mc;
  if (!std::regex_search(log, mc, cpuTiming) || !fs::exists(dir / "vtk_unshaded.png"))
    return skip("the driver's output is incomplete (log " + (dir / "vtk.txt").string() + ")");
  const double vtkFirstCpu = std::stod(mc[1]) * 1e3, vtkLaterCpu = std::stod(mc[2]) * 1e3;

  // vobj on the scene the peer exported: loaded (NIfTI), then its first frame (octrees, bricks,
  // visibility built on the way, as VTK builds its gradient tables) and the later frames with
  // the renderer vobj render and the viewer use.
  const auto tl = std::chrono::steady_clock::now();
  LoadedScene loaded = scene_io::loadScene(dir / "scene.json");
  const double loadMs = msSince(tl);
  const Scene& scene = loaded.scene;
  SegmentedRenderer seg;
  Timings first;
  Image firstImage;
  first.run([&] { firstImage = seg.render(scene); });
  Timings later;
  Scene moving = scene;
  RenderStats st;
  for (int i = 1; i <= o.laterFrames; ++i) {
    moving.camera = turned(scene.camera, o.turnDegrees * i);
    later.run([&] { seg.render(moving, &st); });
  }
  // The same turns once every gradient record is in (a session a few dozen frames on): the
  // frames above fill 64 bricks' records each (SegmentedOptions::recordBricksPerFrame).
  int warm = 0;
  for (int i = o.laterFrames + 1; counter(st, "record_bricks_filled") > 0 && warm < 200; ++i, ++warm) {
    moving.camera = turned(scene.camera, o.turnDegrees * i);
    seg.render(moving, &st);
  }
  Timings steady;
  for (int i = 1; i <= o.laterFrames; ++i) {
    moving.camera = turned(scene.camera, o.turnDegrees * i);
    steady.run([&] { seg.render(moving); });
  }
  const double vobjFirst = first.wallMedian(), vobjLater = later.wallMedian();
  const double vobjMin = *std::min_element(later.wall.begin(), later.wall.end());

  // The same first camera with shading off in both: VTK leaves voxels of zero gradient unlit (the
  // phantom's uniform body) where vobj shades them with the transfer function's colour, so the
  // shaded images differ there by design; unshaded, both composite the same classification.
  Scene flat = scene;
  for (VObject& obj : flat.objects) obj.shading = false;
  const Image flatImage = seg.render(flat);

  json out = {{"benchmark", "vtk"},
              {"phantom_n", o.n},
              {"width", o.width},
              {"height", o.width},
              {"threads", defaultThreadCount()},
              {"vtk_first_ms", vtkFirst},
              {"vtk_first_cpu_ms", vtkFirstCpu},
              {"vtk_later_median_ms", vtkLater},
              {"vtk_later_cpu_median_ms", vtkLaterCpu},
              {"vtk_later_min_ms", vtkMin},
              {"vobj_load_ms", loadMs},
              {"vobj_first_ms", vobjFirst},
              {"vobj_first_cpu_ms", first.cpuMedian()},
              {"vobj_later_median_ms", vobjLater},
              {"vobj_later_cpu_median_ms", later.cpuMedian()},
              {"vobj_later_min_ms", vobjMin},
              {"vobj_later_runs_ms", later.wall},
              {"first_speedup", vtkFirst / vobjFirst},
              {"first_cpu_speedup", vtkFirstCpu / first.cpuMedian()},
              {"later_speedup", vtkLater / vobjLater},
              {"later_cpu_speedup", vtkLaterCpu / later.cpuMedian()}};
  std::printf("%-6s %10s %14s %10s %14s %12s\n", "", "first ms", "first cpu ms", "later ms", "later cpu ms",
              "later min");
  std::printf("%-6s %10.0f %14.0f %10.1f %14.1f %12.1f\n", "VTK", vtkFirst, vtkFirstCpu, vtkLater, vtkLaterCpu, vtkMin);
  std::printf("%-6s %10.0f %14.0f %10.1f %14.1f %12.1f   (loading the NIfTI before: %.0f ms)\n", "vobj", vobjFirst,
              first.cpuMedian(), vobjLater, later.cpuMedian(), vobjMin, loadMs);
  std::printf("%-6s %9.2fx %13.2fx %9.2fx %13.2fx %11.2fx   (VTK's time over vobj's; later: median of %d frames)\n",
              "ratio", vtkFirst / vobjFirst, vtkFirstCpu / first.cpuMedian(), vtkLater / vobjLater,
              vtkLaterCpu / later.cpuMedian(), vtkMin / vobjMin, o.laterFrames);
  const double steadyMin = *std::min_element(steady.wall.begin(), steady.wall.end());
  std::printf("%-6s %10s %14s %10.1f %14.1f %12.1f   (vobj once its gradient records are in, %d frames on)\n",
              "vobj", "", "", steady.wallMedian(), steady.cpuMedian(), steadyMin, warm);
  std::printf("%-6s %10s %14s %9.2fx %13.2fx %11.2fx\n", "ratio", "", "", vtkLater / steady.wallMedian(),
              vtkLaterCpu / steady.cpuMedian(), vtkMin / steadyMin);
  out["vobj_steady_median_ms"] = steady.wallMedian();
  out["vobj_steady_cpu_median_ms"] = steady.cpuMedian();
  out["vobj_steady_after_frames"] = warm;
  out["steady_cpu_speedup"] = vtkLaterCpu / steady.cpuMedian();
  std::printf("a vobj frame with every record in: %.1f M samples, phases (ms, per thread) prepare %.1f, segmentation %.1f, mono %.1f, "
              "multi %.1f, march (wall) %.1f; %.0f gradient-record bricks filled\n",
              double(st.samples) * 1e-6, phase(st, "prepare"), phase(st, "segmentation"), phase(st, "mono"),
              phase(st, "multi"), phase(st, "march"), counter(st, "record_bricks_filled"));
  for (const auto& [name, image] : {std::pair<std::string, const Image*>{"shaded", &firstImage}, std::pair<std::string, const Image*>{"unshaded", &flatImage}}) {
    const std::string suffix = name == "shaded" ? "" : "_unshaded";
    const Rgba8Image ours = toRgba8(*image, scene.background);
    const Rgba8Image theirs = readPng(dir / ("vtk" + suffix + ".png"));
    writePng(dir / ("vobj" + suffix + ".png"), ours);
    if (theirs.width != ours.width || theirs.height != ours.height) {
      std::printf("VTK's image is %dx%d, vobj's %dx%d: not compared\n", theirs.width, theirs.height, ours.width,
                  ours.height);
      continue;
    }
    // RGB only: VTK's window has no meaningful alpha.
    double sum = 0.0;
    int maxAbs = 0;
    std::size_t differing = 0;
    const std::size_t pixels = ours.rgba.size() / 4;
    for (std::size_t p = 0; p < pixels; ++p) {
      int worst = 0;
      for (std::size_t c = 0; c < 3; ++c) {
        const int d = std::abs(int(ours.rgba[4 * p + c]) - int(theirs.rgba[4 * p + c]));
        sum += double(d) * d;
        worst = std::max(worst, d);
      }
      maxAbs = std::max(maxAbs, worst);
      if (worst > 8) ++differing;
    }
    const double rmse = std::sqrt(sum / std::max(1.0, 3.0 * double(pixels)));
    const double share = double(differing) / double(std::max<std::size_t>(1, pixels));
    const fs::path diff = dir / ("difference" + suffix + ".png");
    writePng(diff, differenceImage(ours, theirs));
    std::printf("image difference, %s, first camera (8-bit RGB over black): RMSE %.2f, max %d, %.1f %% of pixels "
                "differ by more than 8 (%s)\n",
                name.c_str(), rmse, maxAbs, 100.0 * share, diff.c_str());
    out["image_" + name] = {{"rmse_8bit", rmse}, {"max_8bit", maxAbs}, {"share_differing_over_8", share}};
  }
  std::printf("images in %s (vtk*.png, vobj*.png, difference*.png)\n", dir.c_str());
  if (o.out.empty()) fs::remove(dir / "phantom.nii.gz");  // the images stay for a look, not the voxels
  out["folder"] = dir.string();
  writeJson(o.json, out);
  return 0;
}

const Registrar reg{"vtk", "against VTK's CPU ray caster on its phantom: first and later frames, image difference",
                    [](CLI::App& sub) {
                      auto o = std::make_shared<Opts>();
                      sub.add_option("--peer", o->peer, "the VTK peer script (../shared/tools/vtk-peer)");
                      sub.add_option("--python", o->python, "Python with VTK (python3-vtk9)");
                      sub.add_option("--n", o->n, "phantom edge in voxels")->check(CLI::Range(16, 1024));
                      sub.add_option("--width", o->width, "image edge in pixels")->check(CLI::Range(16, 4096));
                      sub.add_option("--out", o->out, "folder for the exported scene and the images");
                      sub.add_option("--json", o->json, "write results as JSON");
                      return [o] { return run(*o); };
                    }};

}  // namespace
}  // namespace vobj::bench
#endif
