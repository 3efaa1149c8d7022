// Presentations: a teaching tour through a scene file's bookmarks (named scene states) with
// animated transitions. Each bookmark's state is shown exactly while its step holds; transitions
// ease from the state before (linearly or smoothstep); what a bookmark leaves out is the scene's;
// clip planes that appear sweep in from the object's edge; visibility switches at the start of a
// transition that shows an object and at the end of one that hides it. Read strictly and written
// back exactly.
#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>

#include "vobj/core/error.h"
#include "vobj/render/scene/presentation.h"
#include "vobj/render/scene/scene_file.h"

using namespace vobj;
using namespace vobj::render;
using nlohmann::json;

namespace {

// A 16^3 ball of 2 mm voxels (box -16 .. 16 mm on each axis) and a second object that the tour
// fades and hides.
json tourScene() {
  return json::parse(R"({
    "version": 1,
    "sources": [{"id": "ball", "phantom": {"generator": "ball", "dims": [16, 16, 16], "spacing": [2, 2, 2]}}],
    "objects": [
      {"id": "a", "source": "ball", "transfer": [[50, 1, 0, 0, 0], [150, 1, 0, 0, 0.2]]},
      {"id": "b", "source": "ball", "transfer": [[0, 0, 1, 0, 0], [100, 0, 1, 0, 0.1]], "visible": false}
    ],
    "camera": {"position": [0, -400, 0], "target": [0, 0, 0], "fov_degrees": 30},
    "bookmarks": [
      {"name": "front", "camera": {"position": [0, -300, 0], "target": [0, 0, 0], "fov_degrees": 30}},
      {"name": "side", "camera": {"position": [300, 0, 0], "target": [0, 0, 10], "fov_degrees": 20},
       "objects": {"a": {"transfer": [[0, 0, 0, 1, 0], [100, 0, 0, 1, 0.5], [200, 0, 0, 1, 0.5]], "opacity": 0.5,
                         "clip_planes": [{"normal": [2, 0, 0], "offset": 0}]},
                   "b": {"visible": true}}}
    ],
    "presentation": {"fps": 10, "easing": "linear",
                     "steps": [{"bookmark": "front", "hold": 2}, {"bookmark": "side", "transition": 1, "hold": 1},
                               {"bookmark": "front", "transition": 2, "hold": 0.5}]}
  })");
}

LoadedScene load(const json& j) {
  return parseScene(j.dump(), "/tour.json");
}

std::string pointerOf(const json& j) {
  try {
    load(j);
  } catch (const SceneError& e) {
    return e.context().jsonPointer;
  }
  return "(no error)";
}

}  // namespace

TEST(Presentation, TimelineHoldsAndEasesEachStep) {
  const LoadedScene l = load(tourScene());
  const Presentation& p = l.presentation;
  ASSERT_EQ(p.steps.size(), 3u);
  EXPECT_EQ(p.steps[0].transitionS, 0.0);  // the first step starts at its bookmark
  EXPECT_DOUBLE_EQ(p.length(), 0 + 2 + 1 + 1 + 2 + 0.5);
  EXPECT_EQ(p.frameCount(p.fps), 66);  // t = 0, 0.1, ... 6.5
  EXPECT_EQ(p.keyTime(0.0), 1.0);
  EXPECT_EQ(p.keyTime(1.99), 1.0);
  EXPECT_DOUBLE_EQ(p.keyTime(2.25), 1.25);  // linear: a quarter of the way to "side"
  EXPECT_EQ(p.keyTime(3.0), 2.0);
  EXPECT_EQ(p.keyTime(3.5), 2.0);
  EXPECT_DOUBLE_EQ(p.keyTime(5.0), 2.5);
  EXPECT_EQ(p.keyTime(100.0), 3.0);
  EXPECT_EQ(p.stepAt(0.0), 0);
  EXPECT_EQ(p.stepAt(2.5), 1);
  EXPECT_EQ(p.stepAt(6.4), 2);
  Presentation smooth = p;
  smooth.smooth = true;
  EXPECT_DOUBLE_EQ(smooth.keyTime(2.25), 1.0 + 0.25 * 0.25 * (3.0 - 2.0 * 0.25));  // smoothstep
  EXPECT_DOUBLE_EQ(smooth.keyTime(2.5), 1.5);
}

TEST(Presentation, EachBookmarkIsShownExactlyWhileItsStepHolds) {
  const LoadedScene l = load(tourScene());
  const CameraBookmark& front = l.bookmarks[0];
  const CameraBookmark& side = l.bookmarks[1];
  const Scene s0 = presentationAt(l.scene, l.presentation, 1.0);
  EXPECT_EQ(s0.camera.position, front.camera.position);
  EXPECT_EQ(s0.camera.target, front.camera.target);
  // "front" sets no object: they are as the scene has them (the same function, sampled at every
  // key's points: equal to float round-off between them).
  for (const float v : {0.0f, 50.0f, 100.0f, 120.0f, 150.0f, 200.0f})
    for (int c = 0; c < 4; ++c)
      EXPECT_NEAR(s0.objects[0].transfer.evaluate(v)[c], l.scene.objects[0].transfer.evaluate(v)[c], 1e-6)
          << v;
  EXPECT_FALSE(s0.objects[1].visible);

  const Scene s1 = presentationAt(l.scene, l.presentation, 3.5);
  EXPECT_EQ(s1.camera.position, side.camera.position);
  EXPECT_EQ(s1.camera.target, side.camera.target);
  EXPECT_EQ(s1.camera.fovDegrees, 20.0);
  // side's transfer function, every alpha halved by its opacity.
  for (const float v : {0.0f, 50.0f, 100.0f, 150.0f, 200.0f}) {
    const glm::vec4 want = side.objects[0].transfer->evaluate(v);
    const glm::vec4 got = s1.objects[0].transfer.evaluate(v);
    EXPECT_FLOAT_EQ(got.b, want.b) << v;
    EXPECT_FLOAT_EQ(got.a, 0.5f * want.a) << v;
  }
  ASSERT_EQ(s1.objects[0].clipPlanes.size(), 1u);
  EXPECT_EQ(s1.objects[0].clipPlanes[0].normal, dvec3(2, 0, 0));
  EXPECT_EQ(s1.objects[0].clipPlanes[0].offset, 0.0);
  EXPECT_TRUE(s1.objects[1].visible);

  // Back to "front": the scene's own states again.
  const Scene s2 = presentationAt(l.scene, l.presentation, 6.4);
  EXPECT_EQ(s2.camera.position, front.camera.position);
  EXPECT_EQ(s2.objects[0].transfer.evaluate(150.0f), l.scene.objects[0].transfer.evaluate(150.0f));
  EXPECT_FALSE(s2.objects[1].visible);
}

TEST(Presentation, TransitionsInterpolateFromTheStateBefore) {
  const LoadedScene l = load(tourScene());
  // Linear easing, a quarter into the 1 s transition from "front" to "side".
  const Scene s = presentationAt(l.scene, l.presentation, 2.25);
  const dvec3 want = 0.75 * l.bookmarks[0].camera.position + 0.25 * l.bookmarks[1].camera.position;
  EXPECT_NEAR(glm::length(s.camera.position - want), 0.0, 1e-9);
  EXPECT_NEAR(s.camera.fovDegrees, 0.75 * 30 + 0.25 * 20, 1e-9);
  // The clip plane that "front" lacks starts just outside the ball's box (x = 16 mm, normal
  // length 2: offset 32) and moves linearly to 0; a quarter of the way it keeps x <= 12.
  ASSERT_EQ(s.objects[0].clipPlanes.size(), 1u);
  EXPECT_NEAR(s.objects[0].clipPlanes[0].offset, 0.75 * (32.0 + 2e-3), 1e-9);
  const Scene atFront = presentationAt(l.scene, l.presentation, 0.5);
  ASSERT_EQ(atFront.objects[0].clipPlanes.size(), 1u);
  EXPECT_NEAR(atFront.objects[0].clipPlanes[0].offset, 32.0 + 2e-3, 1e-9);  // keeps every voxel
  // Halfway: the transfer functions cross-fade (alpha 0.2 and 0.5 at 150), opacity from 1 to 0.5.
  const Scene mid = presentationAt(l.scene, l.presentation, 2.5);
  EXPECT_NEAR(mid.objects[0].transfer.evaluate(150.0f).a, 0.75 * (0.5 * 0.2 + 0.5 * 0.5), 1e-6);
}

TEST(Presentation, VisibilitySwitchesAtTheStartOfShowingAndTheEndOfHiding) {
  const LoadedScene l = load(tourScene());
  EXPECT_FALSE(presentationAt(l.scene, l.presentation, 1.999).objects[1].visible);
  EXPECT_TRUE(
      presentationAt(l.scene, l.presentation, 2.001).objects[1].visible);  // transition to "side" began
  EXPECT_TRUE(
      presentationAt(l.scene, l.presentation, 5.99).objects[1].visible);  // still fading back to "front"
  EXPECT_FALSE(presentationAt(l.scene, l.presentation, 6.0).objects[1].visible);
}

TEST(Presentation, WrittenBackExactly) {
  const LoadedScene a = load(tourScene());
  const std::string text = sceneToJson(a.scene, a.sources, a.bookmarks, a.animation, a.presentation);
  const LoadedScene b = parseScene(text, "/tour.json");
  ASSERT_EQ(b.presentation.steps.size(), 3u);
  EXPECT_EQ(b.presentation.steps[1].bookmark, "side");
  EXPECT_EQ(b.presentation.steps[2].transitionS, 2.0);
  EXPECT_FALSE(b.presentation.smooth);
  ASSERT_EQ(b.bookmarks[1].objects.size(), 2u);
  EXPECT_EQ(b.bookmarks[1].objects[0].opacity.value_or(-1.0), 0.5);
  EXPECT_EQ(b.bookmarks[1].objects[1].visible.value_or(false), true);
  EXPECT_EQ(sceneToJson(b.scene, b.sources, b.bookmarks, b.animation, b.presentation), text);
  for (const double t : {0.0, 2.3, 3.5, 5.2})
    EXPECT_EQ(presentationAt(b.scene, b.presentation, t).camera.position,
              presentationAt(a.scene, a.presentation, t).camera.position)
        << t;
}

TEST(Presentation, BadInputIsATypedErrorAtItsPointer) {
  json j = tourScene();
  j["presentation"]["steps"][1]["bookmark"] = "top";
  EXPECT_EQ(pointerOf(j), "/presentation/steps/1/bookmark");
  j = tourScene();
  j["presentation"]["steps"] = json::array();
  EXPECT_EQ(pointerOf(j), "/presentation/steps");
  j = tourScene();
  j["presentation"]["easing"] = "bouncy";
  EXPECT_EQ(pointerOf(j), "/presentation/easing");
  j = tourScene();
  j["presentation"]["steps"][2]["hold"] = -1;
  EXPECT_EQ(pointerOf(j), "/presentation/steps/2/hold");
  j = tourScene();
  j["bookmarks"][1]["objects"]["nobody"] = json::object();
  EXPECT_EQ(pointerOf(j), "/bookmarks/1/objects/nobody");
  j = tourScene();
  j["bookmarks"][1]["objects"]["a"]["material"] = json::object();
  EXPECT_EQ(pointerOf(j), "/bookmarks/1/objects/a/material");
  j = tourScene();
  j["bookmarks"][1]["objects"]["a"]["opacity"] = -0.5;
  EXPECT_EQ(pointerOf(j), "/bookmarks/1/objects/a/opacity");
  j = tourScene();
  j["bookmarks"][1]["name"] = "front";  // two bookmarks called "front", and a step shows it
  EXPECT_EQ(pointerOf(j), "/presentation/steps/0/bookmark");
  j = tourScene();
  j.erase("presentation");
  j["bookmarks"][1]["name"] =
      "front";  // without a presentation, equal names are allowed (the viewer makes them)
  EXPECT_EQ(pointerOf(j), "(no error)");
}
