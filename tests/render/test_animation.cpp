// Key-frame animation (animation.h, "animation" in scene files): every track type at and between
// its keys, step / linear / smooth interpolation, rotations on the short arc, and what a renderer
// rebuilds between frames.
#include <gtest/gtest.h>

#include <cmath>

#include <nlohmann/json.hpp>

#include "vobj/core/error.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/renderers/segmented_renderer.h"
#include "vobj/render/scene/animation.h"
#include "vobj/render/scene/scene_file.h"
#include "brute_force.h"

using namespace vobj;
using namespace vobj::render;
using nlohmann::json;

namespace {

json baseScene() {
  return json::parse(R"({
    "version": 1,
    "sources": [{"id": "ball", "phantom": {"generator": "ball", "dims": [24, 24, 24], "spacing": [1, 1, 1]}},
                {"id": "heart", "phantom": {"generator": "cardiac", "dims": [16, 16, 16], "spacing": [3, 3, 3],
                                            "params": {"phase_count": 8}}}],
    "objects": [{"id": "a", "source": "ball", "transfer": [[0, 1, 0, 0, 0], [200, 1, 0, 0, 0.6]],
                 "clip_planes": [{"normal": [0, 0, 1], "offset": 10}]},
                {"id": "b", "source": "ball", "transfer": [[0, 0, 0, 1, 0], [200, 0, 0, 1, 0.4]],
                 "transform": {"translate": [30, 0, 0]}},
                {"id": "h", "source": "heart", "transfer": [[0, 1, 1, 1, 0], [300, 1, 1, 1, 0.3]]}],
    "camera": {"position": [0, -200, 0], "target": [0, 0, 0], "up": [0, 0, 1], "fov_degrees": 30},
    "lights": [{"type": "directional", "direction": [0, 1, 0]}],
    "render": {"width": 24, "height": 24, "step_mm": 1}
  })");
}

LoadedScene withTracks(const json& tracks, json scene = baseScene()) {
  scene["animation"] = {{"tracks", tracks}};
  return parseScene(scene.dump(), "/scenes/anim.json");
}

std::string expectError(const json& tracks, const std::string& pointer) {
  try {
    withTracks(tracks);
  } catch (const SceneError& e) {
    EXPECT_EQ(e.context().jsonPointer, pointer) << e.what();
    return e.what();
  }
  ADD_FAILURE() << "no SceneError at " << pointer;
  return {};
}

double angleAboutZ(const dmat4& m) {
  const dvec3 x = dvec3(m * glm::dvec4(1, 0, 0, 0));
  return glm::degrees(std::atan2(x.y, x.x));
}

}  // namespace

TEST(Animation, TransformTranslatesAndRotatesBetweenKeys) {
  const LoadedScene l = withTracks(json::parse(R"([{"object": "a", "property": "transform", "keys": [
      {"time": 0, "value": {"translate": [0, 0, 0]}},
      {"time": 2, "value": {"translate": [10, 20, 0], "rotate": {"axis": [0, 0, 1], "degrees": 90}, "scale": 2}}]}])"));
  const auto at = [&](double t) { return sceneAt(l.scene, l.animation, t).objects[0].worldFromObject; };
  EXPECT_EQ(at(0.0), dmat4(1.0));
  const dmat4 end = translation(dvec3(10, 20, 0)) * rotation(dvec3(0, 0, 1), 90.0) * scaling(dvec3(2.0));
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) EXPECT_NEAR(at(2.0)[c][r], end[c][r], 1e-12);
  const dmat4 mid = at(1.0);
  EXPECT_NEAR(mid[3][0], 5.0, 1e-12);
  EXPECT_NEAR(mid[3][1], 10.0, 1e-12);
  EXPECT_NEAR(angleAboutZ(mid), 45.0, 1e-9);
  EXPECT_NEAR(glm::length(dvec3(mid[0])), 1.5, 1e-12);  // scale 1 -> 2
  // Before the first and after the last key the ends hold; other objects are untouched.
  EXPECT_EQ(at(-1.0), at(0.0));
  EXPECT_EQ(at(5.0), at(2.0));
  EXPECT_EQ(sceneAt(l.scene, l.animation, 1.0).objects[1].worldFromObject, l.scene.objects[1].worldFromObject);
}

TEST(Animation, PivotKeepsItsPointInPlace) {
  const LoadedScene l = withTracks(json::parse(R"([{"object": "a", "property": "transform", "pivot": [5, 0, 0],
      "keys": [{"time": 0, "value": {}}, {"time": 1, "value": {"rotate": {"axis": [0, 0, 1], "degrees": 120}}}]}])"));
  for (const double t : {0.3, 0.7, 1.0}) {
    const dvec3 p = transformPoint(sceneAt(l.scene, l.animation, t).objects[0].worldFromObject, dvec3(5, 0, 0));
    EXPECT_NEAR(glm::length(p - dvec3(5, 0, 0)), 0.0, 1e-12);
  }
}

TEST(Animation, RotationStaysUnitAndTakesTheShortArc) {
  // 0 to 270 degrees about z: the short arc is -90 degrees, through -45 at the middle.
  for (const char* interp : {"linear", "smooth"}) {
    SCOPED_TRACE(interp);
    const LoadedScene l = withTracks(json::parse(std::string(R"([{"object": "a", "property": "transform",
        "interpolation": ")") + interp + R"(", "keys": [
        {"time": 0, "value": {"rotate": {"axis": [0, 0, 1], "degrees": 0}}},
        {"time": 1, "value": {"rotate": {"axis": [0, 0, 1], "degrees": 270}}},
        {"time": 2, "value": {"rotate": {"axis": [1, 1, 0], "degrees": 200}}},
        {"time": 3, "value": {"rotate": {"axis": [0, 1, 0], "degrees": -170}}}]}])"));
    const Track& track = l.animation.tracks[0];
    if (std::string(interp) == "linear") {  // smooth leans towards the neighbouring keys
      EXPECT_NEAR(angleAboutZ(sceneAt(l.scene, l.animation, 0.5).objects[0].worldFromObject), -45.0, 1e-9);
    }
    for (const TrackKey& k : track.keys) {  // both pass through their keys
      const dmat4 m = sceneAt(l.scene, l.animation, k.time).objects[0].worldFromObject;
      const dmat4 e = transformFromCoordinates(k.value, dvec3(0.0));
      for (int c = 0; c < 3; ++c)
        for (int r = 0; r < 3; ++r) EXPECT_NEAR(m[c][r], e[c][r], 1e-12);
    }
    for (int i = 0; i <= 300; ++i) {
      const double t = i / 100.0;
      const glm::dquat q = glm::dquat(track.valueAt(t)[6], track.valueAt(t)[7], track.valueAt(t)[8], track.valueAt(t)[9]);
      EXPECT_NEAR(glm::length(q), 1.0, 1e-12) << t;
      if (t <= 1.0) {  // x axis swept within the quarter turn from 0 to -90 degrees, never the long way
        const double a = angleAboutZ(sceneAt(l.scene, l.animation, t).objects[0].worldFromObject);
        EXPECT_LE(a, 1e-9) << t;
        EXPECT_GE(a, -90.0 - 1e-9) << t;
      }
    }
    // Between any two keys the path's angle to its start never exceeds the keys' short-arc angle
    // (up to the small overshoot a cubic through neighbours may have).
    for (std::size_t k = 0; k + 1 < track.keys.size(); ++k) {
      const glm::dquat a = rotationOf(track.keys[k].value), b = rotationOf(track.keys[k + 1].value);
      const double arc = 2.0 * std::acos(std::min(1.0, std::abs(glm::dot(a, b))));
      EXPECT_LE(arc, glm::pi<double>() + 1e-12);
      for (int i = 0; i <= 20; ++i) {
        const double t = track.keys[k].time + (track.keys[k + 1].time - track.keys[k].time) * i / 20.0;
        const glm::dquat q = rotationOf(track.valueAt(t));
        const double fromA = 2.0 * std::acos(std::min(1.0, std::abs(glm::dot(a, q))));
        EXPECT_LE(fromA, arc * 1.25 + 1e-9) << "key " << k << " t " << t;
      }
    }
  }
}

TEST(Animation, StepSwitchesExactlyAtTheKeyTime) {
  const LoadedScene l = withTracks(json::parse(R"([
      {"object": "b", "property": "visible", "keys": [{"time": 0, "value": true}, {"time": 1.5, "value": false}]},
      {"property": "fov_degrees", "interpolation": "step", "keys": [{"time": 0, "value": 30}, {"time": 1.5, "value": 50}]}])"));
  const double before = std::nextafter(1.5, 0.0);
  EXPECT_TRUE(sceneAt(l.scene, l.animation, before).objects[1].visible);
  EXPECT_FALSE(sceneAt(l.scene, l.animation, 1.5).objects[1].visible);
  EXPECT_EQ(sceneAt(l.scene, l.animation, before).camera.fovDegrees, 30.0);
  EXPECT_EQ(sceneAt(l.scene, l.animation, 1.5).camera.fovDegrees, 50.0);
  EXPECT_EQ(sceneAt(l.scene, l.animation, 0.0).camera.fovDegrees, 30.0);
}

TEST(Animation, SmoothIsCubicThroughTheKeysAndEasesAtTheEnds) {
  const LoadedScene l = withTracks(json::parse(R"([{"property": "fov_degrees", "interpolation": "smooth",
      "keys": [{"time": 0, "value": 20}, {"time": 1, "value": 40}, {"time": 3, "value": 30}]}])"));
  const auto fov = [&](double t) { return sceneAt(l.scene, l.animation, t).camera.fovDegrees; };
  EXPECT_DOUBLE_EQ(fov(0.0), 20.0);
  EXPECT_DOUBLE_EQ(fov(1.0), 40.0);
  EXPECT_DOUBLE_EQ(fov(3.0), 30.0);
  // First segment: Hermite with tangent 0 at key 0 and (30 - 20) / 3 per second at key 1.
  const double u = 0.25, m1 = 10.0 / 3.0;
  const double h00 = 2 * u * u * u - 3 * u * u + 1, h01 = -2 * u * u * u + 3 * u * u, h11 = u * u * u - u * u;
  EXPECT_NEAR(fov(0.25), h00 * 20 + h01 * 40 + h11 * 1.0 * m1, 1e-12);
  // Zero velocity at the first and last key: the eased start.
  EXPECT_NEAR((fov(1e-4) - fov(0.0)) / 1e-4, 0.0, 0.01);
  EXPECT_NEAR((fov(3.0) - fov(3.0 - 1e-4)) / 1e-4, 0.0, 0.01);
}

TEST(Animation, TransferFadesPointByPointOrAsACrossFade) {
  const LoadedScene l = withTracks(json::parse(R"([
      {"object": "a", "property": "transfer", "keys": [
        {"time": 0, "value": [[0, 1, 0, 0, 0], [200, 1, 0, 0, 0.6]]},
        {"time": 1, "value": [[100, 0, 1, 0, 0], [200, 0, 1, 0, 0.2]]}]},
      {"object": "b", "property": "transfer", "keys": [
        {"time": 0, "value": [[0, 0, 0, 1, 0], [200, 0, 0, 1, 0.4]]},
        {"time": 1, "value": [[50, 0, 0, 1, 0], [100, 0, 0, 1, 1], [150, 0, 0, 1, 0]]}]}])"));
  const Scene mid = sceneAt(l.scene, l.animation, 0.5);
  // Same number of points: points move (value 0 -> 100, alpha 0.6 -> 0.2).
  ASSERT_EQ(mid.objects[0].transfer.points().size(), 2u);
  EXPECT_NEAR(mid.objects[0].transfer.points()[0].value, 50.0f, 1e-5f);
  EXPECT_NEAR(mid.objects[0].transfer.points()[1].alpha, 0.4f, 1e-6f);
  EXPECT_NEAR(mid.objects[0].transfer.points()[1].rgb.g, 0.5f, 1e-6f);
  // Different points: the average of the two functions at every value.
  const TransferFunction a({{0, {0, 0, 1}, 0}, {200, {0, 0, 1}, 0.4f}});
  const TransferFunction b({{50, {0, 0, 1}, 0}, {100, {0, 0, 1}, 1}, {150, {0, 0, 1}, 0}});
  for (float v = -20; v <= 220; v += 7.5f)
    EXPECT_NEAR(mid.objects[1].transfer.evaluate(v).a, 0.5f * (a.evaluate(v).a + b.evaluate(v).a), 1e-5f) << v;
}

TEST(Animation, OpacityClipPlanesMaterialAndLightsBetweenKeys) {
  const LoadedScene l = withTracks(json::parse(R"([
      {"object": "a", "property": "opacity", "keys": [{"time": 0, "value": 1}, {"time": 2, "value": 0}]},
      {"object": "a", "property": "clip_planes", "keys": [
        {"time": 0, "value": [{"normal": [0, 0, 1], "offset": 10}]},
        {"time": 2, "value": [{"normal": [0, 0, 1], "offset": -10}]}]},
      {"object": "b", "property": "material", "keys": [
        {"time": 0, "value": {"ambient": 0.2}}, {"time": 2, "value": {"ambient": 0.6, "emissive": [0.4, 0, 0]}}]},
      {"light": 0, "property": "intensity", "keys": [{"time": 0, "value": 1}, {"time": 2, "value": 3}]},
      {"light": 0, "property": "color", "keys": [{"time": 0, "value": [1, 1, 1]}, {"time": 2, "value": [1, 0, 0]}]},
      {"light": 0, "property": "direction", "keys": [{"time": 0, "value": [0, 1, 0]}, {"time": 2, "value": [0, 1, -2]}]}])"));
  const Scene s = sceneAt(l.scene, l.animation, 0.5);
  EXPECT_NEAR(s.objects[0].transfer.points()[1].alpha, 0.6f * 0.75f, 1e-6f);
  ASSERT_EQ(s.objects[0].clipPlanes.size(), 1u);
  EXPECT_NEAR(s.objects[0].clipPlanes[0].offset, 5.0, 1e-12);
  EXPECT_NEAR(s.objects[1].material.ambient, 0.3f, 1e-6f);
  EXPECT_NEAR(s.objects[1].material.emissive.r, 0.1f, 1e-6f);
  EXPECT_EQ(s.objects[1].material.shininess, l.scene.objects[1].material.shininess);  // keys not given hold
  EXPECT_NEAR(s.lights[0].intensity, 1.5f, 1e-6f);
  EXPECT_NEAR(s.lights[0].color.g, 0.75f, 1e-6f);
  EXPECT_NEAR(s.lights[0].direction.z, -0.5, 1e-12);
  EXPECT_EQ(sceneAt(l.scene, l.animation, 2.0).objects[0].transfer.points()[1].alpha, 0.0f);
}

TEST(Animation, CameraTracksAndOrbit) {
  const LoadedScene l = withTracks(json::parse(R"([
      {"property": "target", "keys": [{"time": 0, "value": [0, 0, 0]}, {"time": 4, "value": [0, 0, 40]}]},
      {"property": "orbit_degrees", "keys": [{"time": 0, "value": 0}, {"time": 4, "value": 360}]},
      {"property": "up", "interpolation": "step", "keys": [{"time": 0, "value": [0, 0, 1]}]},
      {"property": "height_mm", "keys": [{"time": 0, "value": 100}, {"time": 4, "value": 300}]}])"));
  const Camera c = sceneAt(l.scene, l.animation, 1.0).camera;  // a quarter turn about +z through (0, 0, 10)
  EXPECT_NEAR(c.target.z, 10.0, 1e-12);
  EXPECT_NEAR(c.position.x, 200.0, 1e-9);
  EXPECT_NEAR(c.position.y, 0.0, 1e-9);
  EXPECT_NEAR(c.position.z, 0.0, 1e-9);  // the orbit rotates the position about the up axis only
  EXPECT_NEAR(c.heightMm, 150.0, 1e-12);
  const Camera full = sceneAt(l.scene, l.animation, 4.0).camera;
  EXPECT_NEAR(full.position.y, -200.0, 1e-9);
  EXPECT_NEAR(full.position.x, 0.0, 1e-9);
}

TEST(Animation, TimeIndexSwitchesTheSourceToThatTimePoint) {
  const LoadedScene l = withTracks(json::parse(R"([{"object": "h", "property": "time_index", "interpolation": "linear",
      "keys": [{"time": 0, "value": 0}, {"time": 1, "value": 4}]}])"));
  const Track& t = l.animation.tracks[0];
  ASSERT_EQ(t.sources.size(), 5u);                 // a linear track plays every time point 0 .. 4
  EXPECT_EQ(t.sources.at(0), l.scene.sources[1]);  // the source's own time point is shared
  for (const auto& [phase, at] : {std::pair{4, 1.0}, std::pair{2, 0.5}, std::pair{1, 0.2}}) {
    const Volume expect = synth::makeCardiacPhase(phase, 8, {16, 16, 16}, {3, 3, 3});
    const Volume& got = sceneAt(l.scene, l.animation, at).objects[2].source->volume();
    ASSERT_EQ(got.dims(), expect.dims());
    for (int i = 0; i < 16; ++i) EXPECT_EQ(got.value(i, 8, 8), expect.value(i, 8, 8)) << phase;
  }
  EXPECT_NE(synth::makeCardiacPhase(4, 8, {16, 16, 16}, {3, 3, 3}).value(8, 8, 4),
            synth::makeCardiacPhase(0, 8, {16, 16, 16}, {3, 3, 3}).value(8, 8, 4))
      << "phases must differ for the comparison to mean anything";
  EXPECT_EQ(sceneAt(l.scene, l.animation, 0.12).objects[2].source, l.scene.sources[1]);  // 0.48 rounds to 0
  // A step track loads the keys' time points only.
  const LoadedScene step = withTracks(json::parse(R"([{"object": "h", "property": "time_index",
      "keys": [{"time": 0, "value": 0}, {"time": 1, "value": 4}]}])"));
  EXPECT_EQ(step.animation.tracks[0].sources.size(), 2u);
  EXPECT_EQ(sceneAt(step.scene, step.animation, 0.99).objects[2].source, step.scene.sources[1]);
  json bad = json::parse(R"([{"object": "a", "property": "time_index", "keys": [{"time": 0, "value": 1}]}])");
  try {
    withTracks(bad);
    FAIL() << "no error";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.context().jsonPointer, "/animation/tracks/0/keys/0/value") << e.what();
  }
}

TEST(Animation, FramesAtFpsIncludeTheLastKey) {
  const LoadedScene l = withTracks(json::parse(R"([{"property": "fov_degrees", "keys": [{"time": 0, "value": 20}, {"time": 2, "value": 40}]}])"));
  EXPECT_EQ(l.animation.frameCount(25.0), 51);
  EXPECT_EQ(l.animation.frameCount(0.5), 2);
  Animation none;
  EXPECT_EQ(none.frameCount(25.0), 1);
}

TEST(Animation, BadTracksNameTheirPointer) {
  expectError(json::parse(R"([{"object": "zz", "property": "transform", "keys": [{"time": 0, "value": {}}]}])"),
              "/animation/tracks/0/object");
  expectError(json::parse(R"([{"object": "a", "property": "colour", "keys": [{"time": 0, "value": 1}]}])"),
              "/animation/tracks/0/property");
  expectError(json::parse(R"([{"object": "a", "property": "opacity", "keys": [{"time": 1, "value": 1}, {"time": 1, "value": 0}]}])"),
              "/animation/tracks/0/keys/1/time");
  expectError(json::parse(R"([{"object": "a", "property": "visible", "interpolation": "linear", "keys": [{"time": 0, "value": true}]}])"),
              "/animation/tracks/0/interpolation");
  expectError(json::parse(R"([{"object": "a", "property": "clip_planes", "keys": [{"time": 0, "value": []},
      {"time": 1, "value": [{"normal": [0, 0, 1], "offset": 1}]}]}])"),
              "/animation/tracks/0/keys/1/value");
  expectError(json::parse(R"([{"light": 3, "property": "intensity", "keys": [{"time": 0, "value": 1}]}])"),
              "/animation/tracks/0/light");
  expectError(json::parse(R"([{"property": "fov_degrees", "keys": []}])"), "/animation/tracks/0/keys");
  expectError(json::parse(R"([{"property": "fov_degrees", "keys": [{"time": 0, "value": 200}]}])"),
              "/animation/tracks/0/keys/0/value");
}

TEST(Animation, TransformOnlyAnimationRebuildsNothing) {
  const LoadedScene l = withTracks(json::parse(R"([{"object": "b", "property": "transform", "interpolation": "smooth",
      "keys": [{"time": 0, "value": {"translate": [30, 0, 0]}},
               {"time": 1, "value": {"translate": [-10, 0, 5], "rotate": {"axis": [1, 0, 0], "degrees": 60}}}]}])"));
  SegmentedRenderer renderer;
  const auto builds = [&] {
    std::uint64_t n = 0;
    for (const auto& s : l.scene.sources) n += s->derivedBuildCount();
    return n;
  };
  RenderStats st;
  const Image first = renderer.render(sceneAt(l.scene, l.animation, 0.0), &st);
  const std::uint64_t after = builds();
  EXPECT_GT(after, 0u);  // bricks, octrees, ... of the first frame
  Image last;
  for (int f = 1; f <= 4; ++f) {
    last = renderer.render(sceneAt(l.scene, l.animation, f / 4.0), &st);
    EXPECT_EQ(builds(), after) << "frame " << f << " rebuilt derived data";
    double vis = -1;
    for (const auto& [k, v] : st.counters)
      if (k == "visibility_builds") vis = v;
    EXPECT_EQ(vis, 0.0) << "frame " << f;
    for (const auto& [k, v] : st.counters)
      if (k == "bricks_filled") {
        EXPECT_EQ(v, 0.0) << "frame " << f;
      }
  }
  EXPECT_GT(test::maxDiff(first, last), 0.05f);  // the object did move
}

TEST(Animation, TransferKeyRecomputesThatObjectsVisibilityAlone) {
  const LoadedScene l = withTracks(json::parse(R"([{"object": "a", "property": "transfer", "keys": [
      {"time": 0, "value": [[0, 1, 0, 0, 0], [200, 1, 0, 0, 0.6]]},
      {"time": 1, "value": [[100, 1, 0, 0, 0], [200, 1, 0, 0, 0.9]]}]}])"));
  SegmentedRenderer renderer;
  RenderStats st;
  renderer.render(sceneAt(l.scene, l.animation, 0.0), &st);
  std::uint64_t derived = 0;
  for (const auto& s : l.scene.sources) derived += s->derivedBuildCount();
  for (int f = 1; f <= 3; ++f) {
    renderer.render(sceneAt(l.scene, l.animation, f / 3.0), &st);
    double vis = -1;
    for (const auto& [k, v] : st.counters)
      if (k == "visibility_builds") vis = v;
    EXPECT_EQ(vis, 1.0) << "frame " << f;  // object a's; b and h keep theirs
    std::uint64_t now = 0;
    for (const auto& s : l.scene.sources) now += s->derivedBuildCount();
    EXPECT_EQ(now, derived);
  }
}
