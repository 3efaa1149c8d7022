// The "bookmarks" of a scene file: named cameras, read strictly and written back exactly.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "vobj/core/error.h"
#include "vobj/render/scene/scene_file.h"

using namespace vobj;
using namespace vobj::render;
using nlohmann::json;

namespace {
json sceneWith(const json& bookmarks) {
  json j = json::parse(R"({
    "version": 1,
    "sources": [{"id": "ball", "phantom": {"generator": "ball", "dims": [8, 8, 8]}}],
    "objects": [{"id": "a", "source": "ball", "transfer": [[50, 1, 0, 0, 0], [150, 1, 0, 0, 0.2]]}]
  })");
  j["bookmarks"] = bookmarks;
  return j;
}
std::string pointerOf(const json& j) {
  try {
    parseScene(j.dump(), "/s.json");
  } catch (const SceneError& e) {
    return e.context().jsonPointer;
  }
  return "(no error)";
}
}  // namespace

TEST(SceneBookmarks, ReadAndWrittenBack) {
  const json marks = json::parse(R"([
    {"name": "front", "camera": {"position": [0, -400, 0], "target": [0, 0, 0]}},
    {"name": "top", "camera": {"projection": "orthographic", "position": [0, 0, 300], "target": [0, 0, 0],
                               "up": [0, -1, 0], "height_mm": 120}}
  ])");
  const LoadedScene a = parseScene(sceneWith(marks).dump(), "/s.json");
  ASSERT_EQ(a.bookmarks.size(), 2u);
  EXPECT_EQ(a.bookmarks[0].name, "front");
  EXPECT_EQ(a.bookmarks[0].camera.position, dvec3(0, -400, 0));
  EXPECT_EQ(a.bookmarks[1].camera.projection, Camera::Projection::Orthographic);
  EXPECT_EQ(a.bookmarks[1].camera.up, dvec3(0, -1, 0));
  EXPECT_EQ(a.bookmarks[1].camera.heightMm, 120.0);
  const std::string text = sceneToJson(a.scene, a.sources, a.bookmarks);
  const LoadedScene b = parseScene(text, "/s.json");
  ASSERT_EQ(b.bookmarks.size(), 2u);
  EXPECT_EQ(b.bookmarks[1].name, "top");
  EXPECT_EQ(b.bookmarks[1].camera.position, a.bookmarks[1].camera.position);
  EXPECT_EQ(b.bookmarks[1].camera.heightMm, 120.0);
  EXPECT_EQ(sceneToJson(b.scene, b.sources, b.bookmarks), text);
  // No bookmarks, no key: files written before bookmarks existed stay as they were.
  EXPECT_EQ(json::parse(sceneToJson(a.scene, a.sources)).count("bookmarks"), 0u);
}

TEST(SceneBookmarks, BadBookmarksNameTheirPointer) {
  EXPECT_EQ(pointerOf(sceneWith(json::object())), "/bookmarks");
  EXPECT_EQ(pointerOf(sceneWith(json::parse(R"([{"camera": {}}])"))), "/bookmarks/0");
  EXPECT_EQ(pointerOf(sceneWith(json::parse(R"([{"name": ""}])"))), "/bookmarks/0/name");
  EXPECT_EQ(pointerOf(sceneWith(json::parse(R"([{"name": "a"}])"))), "/bookmarks/0");  // a missing key: the object that lacks it
  EXPECT_EQ(pointerOf(sceneWith(json::parse(R"([{"name": "a", "camera": {}, "zoom": 2}])"))), "/bookmarks/0/zoom");
  EXPECT_EQ(pointerOf(sceneWith(json::parse(
                R"([{"name": "a", "camera": {}}, {"name": "b", "camera": {"position": [0, 0, 0], "target": [0, 0, 0]}}])"))),
            "/bookmarks/1/camera/target");
}
