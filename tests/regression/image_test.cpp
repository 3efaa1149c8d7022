// Image regression runner (one CTest case per vobj_image_test line in CMakeLists.txt).
//
//   vobj-image-test --scene S.json --baseline B.png --out-dir D --width W --height H
//                   --threshold T [--renderer NAME] [--name CASE]
//
// Renders the scene through the library (the code `vobj render` runs), composites it over the
// scene background to 8-bit RGBA (image_io.h) and compares with the baseline PNG.
// Metric: RMSE over all four 8-bit channels of all pixels, in 8-bit units (0..255); the case
// passes when RMSE <= threshold. Also fails on any non-finite float pixel.
// A missing baseline: the output is written next to where the baseline should be, as
// <baseline>.new.png, and the case fails (review it, rename it to the baseline, commit).
// A failure writes <name>.reference.png, <name>.output.png and <name>.diff.png into --out-dir.
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "vobj/core/error.h"
#include "vobj/render/image/image_io.h"
#include "vobj/render/renderers/renderer.h"
#include "vobj/render/scene/scene_file.h"

namespace fs = std::filesystem;
using namespace vobj::render;

int main(int argc, char** argv) {
  std::string scenePath, baselinePath, outDir = ".", renderer = "reference", caseName;
  int width = 0, height = 0;
  double threshold = -1.0;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--scene")
      scenePath = v;
    else if (k == "--baseline")
      baselinePath = v;
    else if (k == "--out-dir")
      outDir = v;
    else if (k == "--renderer")
      renderer = v;
    else if (k == "--name")
      caseName = v;
    else if (k == "--width")
      width = std::atoi(v.c_str());
    else if (k == "--height")
      height = std::atoi(v.c_str());
    else if (k == "--threshold")
      threshold = std::atof(v.c_str());
    else {
      std::fprintf(stderr, "vobj-image-test: unknown option %s\n", k.c_str());
      return 2;
    }
  }
  if (scenePath.empty() || baselinePath.empty() || width <= 0 || height <= 0 || threshold < 0.0) {
    std::fprintf(
        stderr,
        "usage: vobj-image-test --scene S --baseline B --out-dir D --width W --height H --threshold T\n");
    return 2;
  }
  try {
    LoadedScene loaded = loadScene(scenePath);
    loaded.scene.render.width = width;
    loaded.scene.render.height = height;
    const Image img = makeRenderer(renderer)->render(loaded.scene);
    for (const auto& p : img.pixels)
      for (int c = 0; c < 4; ++c)
        if (!std::isfinite(p[c])) {
          std::fprintf(stderr, "FAIL: non-finite pixel value\n");
          return 1;
        }
    const Rgba8Image out = toRgba8(img, loaded.scene.background);
    const std::string name = caseName.empty() ? fs::path(baselinePath).stem().string() : caseName;
    fs::create_directories(outDir);
    if (!fs::exists(baselinePath)) {
      const fs::path fresh = fs::path(baselinePath).replace_extension(".new.png");
      writePng(fresh, out);
      std::fprintf(stderr, "FAIL: no baseline %s; wrote the output to %s (review, rename, commit)\n",
                   baselinePath.c_str(), fresh.string().c_str());
      return 1;
    }
    const Rgba8Image ref = readPng(baselinePath);
    if (ref.width != out.width || ref.height != out.height) {
      writePng(fs::path(outDir) / (name + ".output.png"), out);
      std::fprintf(stderr, "FAIL: baseline is %dx%d, output %dx%d\n", ref.width, ref.height, out.width,
                   out.height);
      return 1;
    }
    const ImageDifference d = compareImages(ref, out);
    std::printf("%s: RMSE %.4f (threshold %.4f), max abs %d, %zu pixels differ\n", name.c_str(), d.rmse,
                threshold, d.maxAbs, d.pixelsDiffering);
    if (d.rmse > threshold) {
      writePng(fs::path(outDir) / (name + ".reference.png"), ref);
      writePng(fs::path(outDir) / (name + ".output.png"), out);
      writePng(fs::path(outDir) / (name + ".diff.png"), differenceImage(ref, out));
      std::fprintf(stderr, "FAIL: RMSE %.4f above %.4f; wrote reference, output and diff to %s\n", d.rmse,
                   threshold, outDir.c_str());
      return 1;
    }
    return 0;
  } catch (const vobj::Error& e) {
    std::fprintf(stderr, "FAIL: %s: %s\n", e.kind(), e.what());
    return 1;
  }
}
