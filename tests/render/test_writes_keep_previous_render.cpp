// PNG, npy and scene files under a write that cannot finish (a file size limit, as a full disk):
// a typed error naming the file, the previous file intact, nothing else left beside it.
#include <gtest/gtest.h>

#include <filesystem>

#include "vobj/core/error.h"
#include "vobj/render/image/image_io.h"
#include "vobj/render/scene/scene_file.h"
#include "write_checks.h"

namespace fs = std::filesystem;
using namespace vobj;
using namespace vobj::render;

namespace {

Image noise(int w, int h) {
  Image img(w, h);
  std::uint32_t s = 17;
  for (auto& p : img.pixels) {
    s = s * 1664525u + 1013904223u;  // incompressible enough that the PNG is far above the limit
    p = {float(s >> 8 & 255) / 255.0f, float(s >> 16 & 255) / 255.0f, float(s >> 24) / 255.0f, 1.0f};
  }
  return img;
}

const char* kScene = R"({"version": 1,
  "sources": [{"id": "b", "phantom": {"generator": "ball", "dims": [8, 8, 8]}}],
  "objects": [{"id": "o", "source": "b", "transfer": [[0, 1, 1, 1, 0], [1, 1, 1, 1, 1]]}]})";

}  // namespace

TEST(WritesKeepPrevious, PngAndNpy) {
  const fs::path d = test::freshTempDir("writes_render_images");
  const Image small = noise(4, 4), big = noise(256, 256);
  writePng(d / "a.png", toRgba8(small, {0, 0, 0, 1}));
  writeNpy(d / "a.npy", small);
  const std::string png = test::fileBytes(d / "a.png"), npy = test::fileBytes(d / "a.npy");
  const std::string listing = test::folderListing(d);
  EXPECT_EQ(test::writeWithFileSizeLimit(d / "a.png", 4096, [&] { writePng(d / "a.png", toRgba8(big, {0, 0, 0, 1})); }), 2);
  EXPECT_EQ(test::writeWithFileSizeLimit(d / "a.npy", 4096, [&] { writeNpy(d / "a.npy", big); }), 2);
  EXPECT_EQ(test::fileBytes(d / "a.png"), png);
  EXPECT_EQ(test::fileBytes(d / "a.npy"), npy);
  EXPECT_EQ(test::folderListing(d), listing);
  EXPECT_EQ(readPng(d / "a.png").width, 4);
  // Without a limit the same writes replace the files.
  writePng(d / "a.png", toRgba8(big, {0, 0, 0, 1}));
  EXPECT_EQ(readPng(d / "a.png").width, 256);
  fs::remove_all(d);
}

TEST(WritesKeepPrevious, SceneFile) {
  const fs::path d = test::freshTempDir("writes_render_scene");
  const LoadedScene s = parseScene(kScene, d / "s.json");
  saveScene(d / "s.json", s.scene, s.sources);
  const std::string before = test::fileBytes(d / "s.json");
  EXPECT_EQ(test::writeWithFileSizeLimit(d / "s.json", 64, [&] { saveScene(d / "s.json", s.scene, s.sources); }), 2);
  EXPECT_EQ(test::fileBytes(d / "s.json"), before);
  EXPECT_EQ(test::folderListing(d), "s.json ");
  EXPECT_EQ(loadScene(d / "s.json").scene.objects.size(), 1u);
  fs::remove_all(d);
}
