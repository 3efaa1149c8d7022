// vobj-viewer --screenshot shows what `vobj render` writes: both programs are run on the same
// scene file at the same size and their PNGs compared pixel by pixel.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "test_data.h"
#include "vobj/render/image/image_io.h"

using namespace vobj;
namespace fs = std::filesystem;

namespace {
struct Difference {
  double rmse = 0.0;  // over the four 8-bit channels of every pixel, in 8-bit units
  int maxAbs = 0;
};
Difference compare(const render::Rgba8Image& a, const render::Rgba8Image& b) {
  Difference d;
  double sum = 0.0;
  for (int y = 0; y < a.height; ++y)
    for (int x = 0; x < a.width; ++x)
      for (int c = 0; c < 4; ++c) {
        const int e = int(a.at(x, y)[c]) - int(b.at(x, y)[c]);
        sum += double(e) * e;
        d.maxAbs = std::max(d.maxAbs, std::abs(e));
      }
  d.rmse = std::sqrt(sum / (4.0 * a.width * a.height));
  return d;
}
int run(const std::string& cmd) { return std::system((cmd + " > /dev/null 2>&1").c_str()); }

fs::path outDir() {
  const fs::path d = fs::temp_directory_path() / "vobj_viewer_screenshot";
  fs::create_directories(d);
  return d;
}

// Threshold: both programs run the segmented renderer on the same scene; rendering is
// deterministic for any thread count (DESIGN.md invariant 5) and both convert to 8-bit with
// render::toRgba8 and write lossless PNG, so every pixel must be equal: any difference is a bug
// (another camera, size, step or colour conversion in the viewer), hence RMSE 0 and max 0.
void expectSameAsVobjRender(const fs::path& scene, int w, int h, const std::string& name) {
  const fs::path bin = test::binaryDir("bin");
  const fs::path cli = outDir() / (name + ".vobj.png"), viewer = outDir() / (name + ".viewer.png");
  fs::remove(cli);
  fs::remove(viewer);
  const std::string size = std::to_string(w) + "x" + std::to_string(h);
  ASSERT_EQ(run((bin / "vobj").string() + " render " + scene.string() + " --width " + std::to_string(w) +
                " --height " + std::to_string(h) + " -o " + cli.string()),
            0);
  ASSERT_EQ(run("QT_QPA_PLATFORM=offscreen " + (bin / "vobj-viewer").string() + " --size " + size +
                " --screenshot " + viewer.string() + " " + scene.string()),
            0);
  const auto a = render::readPng(cli), b = render::readPng(viewer);
  ASSERT_EQ(a.width, w);
  ASSERT_EQ(a.height, h);
  ASSERT_EQ(b.width, w) << "the viewer's 3D view is not the size asked for";
  ASSERT_EQ(b.height, h);
  const Difference d = compare(a, b);
  EXPECT_EQ(d.maxAbs, 0) << "RMSE " << d.rmse << "; images in " << outDir();
}
}  // namespace

TEST(ViewerScreenshot, EqualsVobjRenderOfTheSameScene) {
  const fs::path scenes = fs::path(VOBJ_TEST_SOURCE_DIR) / "tests/regression/scenes";
  expectSameAsVobjRender(scenes / "torso_regions.json", 160, 120, "torso_regions");
  expectSameAsVobjRender(scenes / "clip_scale_ortho.json", 97, 61, "clip_scale_ortho");  // odd size, orthographic
}

TEST(ViewerScreenshot, EqualsVobjRenderOfADicomFusionScene) {
  VOBJ_REQUIRE_DIR(test::sampleData("phantoms/ct"));
  expectSameAsVobjRender(fs::path(VOBJ_TEST_SOURCE_DIR) / "sample_data/scenes/ct_pet_fusion.json", 128, 96,
                         "ct_pet_fusion");
}

TEST(ViewerScreenshot, WindowScreenshotHoldsTheWholeWindow) {
  const fs::path bin = test::binaryDir("bin");
  const fs::path out = outDir() / "window.png";
  fs::remove(out);
  const fs::path scene = fs::path(VOBJ_TEST_SOURCE_DIR) / "tests/regression/scenes/ball_shaded.json";
  ASSERT_EQ(run("QT_QPA_PLATFORM=offscreen " + (bin / "vobj-viewer").string() + " --size 120x100 --window-screenshot " +
                out.string() + " " + scene.string()),
            0);
  const auto img = render::readPng(out);
  // The window holds the 3D view and the panels beside it.
  EXPECT_GT(img.width, 120);
  EXPECT_GE(img.height, 100);
}

TEST(ViewerScreenshot, BadSizeAndBadSceneExitNonZero) {
  const fs::path bin = test::binaryDir("bin");
  const std::string viewer = "QT_QPA_PLATFORM=offscreen " + (bin / "vobj-viewer").string();
  EXPECT_NE(run(viewer + " --size 0x10 --screenshot " + (outDir() / "x.png").string()), 0);
  EXPECT_NE(run(viewer + " --screenshot " + (outDir() / "x.png").string() + " /nonexistent/scene.json"), 0);
  EXPECT_FALSE(fs::exists(outDir() / "x.png"));
}
