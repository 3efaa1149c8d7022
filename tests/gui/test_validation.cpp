// One validation (vobj/render/scene/validate.h) behind every front end: the scene parser, both
// renderers, the command line and the viewer's view-model refuse the same bad values with the
// same message. Expected messages come from the rule itself, so each assertion fails as soon as
// one front end applies a rule or words of its own.
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <string>

#include <nlohmann/json.hpp>

#include "vobj/core/error.h"
#include "vobj/gui/view_model.h"
#include "vobj/render/kernels/ray.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/renderers/reference_renderer.h"
#include "vobj/render/renderers/segmented_renderer.h"
#include "vobj/render/scene/scene_file.h"
#include "vobj/render/scene/validate.h"

using namespace vobj;
using namespace vobj::render;
using nlohmann::json;

namespace {

const double kNan = std::numeric_limits<double>::quiet_NaN(), kInf = std::numeric_limits<double>::infinity();

json phantomScene() {
  return json::parse(R"({
    "version": 1,
    "sources": [{"id": "ball", "phantom": {"generator": "ball", "dims": [8, 8, 8], "spacing": [2, 2, 2]}}],
    "objects": [{"id": "a", "source": "ball", "transfer": [[50, 1, 0, 0, 0], [150, 1, 0, 0, 0.2]]}],
    "camera": {"position": [0, -100, 0], "target": [0, 0, 0], "up": [0, 0, 1]},
    "render": {"width": 8, "height": 8, "step_mm": 1}
  })");
}

// The message of the SceneError the parser throws, which must name `pointer`.
std::string parserMessage(const json& doc, const std::string& pointer) {
  try {
    parseScene(doc.dump(), "/scenes/bad.json");
  } catch (const SceneError& e) {
    EXPECT_EQ(e.context().jsonPointer, pointer) << e.what();
    return e.message();
  }
  ADD_FAILURE() << "the parser accepted " << doc.dump();
  return {};
}

// Both renderers refuse the scene; returns the messages of the reference and segmented renderer.
std::pair<std::string, std::string> rendererMessages(const Scene& s) {
  std::pair<std::string, std::string> m;
  try {
    ReferenceRenderer().render(s);
    ADD_FAILURE() << "the reference renderer accepted the scene";
  } catch (const Error& e) {
    m.first = e.message();
  }
  try {
    SegmentedRenderer().render(s);
    ADD_FAILURE() << "the segmented renderer accepted the scene";
  } catch (const Error& e) {
    m.second = e.message();
  }
  return m;
}

// Runs the vobj command; returns its exit code and what it printed (stdout and stderr).
std::pair<int, std::string> runCli(const std::string& args) {
  const std::string cmd = std::string(VOBJ_TEST_BINARY_DIR) + "/bin/vobj " + args + " 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  std::string out;
  char buf[4096];
  while (p && std::fgets(buf, sizeof buf, p)) out += buf;
  const int status = p ? pclose(p) : -1;
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

bool haveCli() {
  return std::filesystem::exists(std::string(VOBJ_TEST_BINARY_DIR) + "/bin/vobj");
}

Scene baseScene() {
  return synth::singleObjectScene(VoxelType::Int16, 8, 8, 8);
}

}  // namespace

TEST(Validation, StepIsRefusedAlikeByEveryFrontEnd) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "vobj_validation_step";
  std::filesystem::create_directories(dir);
  const std::filesystem::path sceneFile = dir / "scene.json";
  std::ofstream(sceneFile) << phantomScene().dump();
  for (const double step : {0.0, -1.0, 1e-6, 2000.0, kNan, kInf}) {
    const auto p = checkStepMm(step);
    ASSERT_TRUE(p) << step;
    SCOPED_TRACE(p->message);
    EXPECT_EQ(p->key, "step_mm");
    if (std::isfinite(step)) {  // JSON has no NaN or infinity
      json doc = phantomScene();
      doc["render"]["step_mm"] = step;
      EXPECT_EQ(parserMessage(doc, "/render/step_mm"), p->message);
    }
    Scene s = baseScene();
    s.render.stepMm = step;
    const auto [ref, seg] = rendererMessages(s);
    EXPECT_EQ(ref, "render " + p->message);
    EXPECT_EQ(seg, "render " + p->message);
    gui::ViewModel vm(baseScene());
    try {
      vm.setStep(step);
      ADD_FAILURE() << "the view-model accepted the step";
    } catch (const ArgumentError& e) {
      EXPECT_EQ(e.message(), p->message);
    }
    EXPECT_EQ(vm.scene().render.stepMm, baseScene().render.stepMm);  // nothing stored
    if (haveCli()) {
      char text[64];
      std::snprintf(text, sizeof text, "%g", step);
      const auto [code, out] =
          runCli("render " + sceneFile.string() + " -o " + (dir / "x.png").string() + " --step=" + text);
      EXPECT_EQ(code, 2) << out;
      EXPECT_NE(out.find(p->message), std::string::npos) << out;
    }
  }
  // Valid steps at both ends of the range pass every front end's rule.
  for (const double step : {kMinStepMm, kMaxStepMm}) {
    EXPECT_FALSE(checkStepMm(step));
    gui::ViewModel vm(baseScene());
    vm.setStep(step);
    EXPECT_EQ(vm.scene().render.stepMm, step);
  }
  std::filesystem::remove_all(dir);
}

TEST(Validation, ImageSizeIsRefusedAlikeByParserRenderersAndCli) {
  const std::filesystem::path dir = std::filesystem::temp_directory_path() / "vobj_validation_size";
  std::filesystem::create_directories(dir);
  const std::filesystem::path sceneFile = dir / "scene.json";
  std::ofstream(sceneFile) << phantomScene().dump();
  for (const long long w : {0LL, -3LL, 16385LL}) {
    const auto p = checkImageEdge("width", w);
    ASSERT_TRUE(p) << w;
    SCOPED_TRACE(p->message);
    json doc = phantomScene();
    doc["render"]["width"] = w;
    EXPECT_EQ(parserMessage(doc, "/render/width"), p->message);
    Scene s = baseScene();
    s.render.width = int(w);
    const auto [ref, seg] = rendererMessages(s);
    EXPECT_EQ(ref, "render " + p->message);
    EXPECT_EQ(seg, "render " + p->message);
    if (haveCli()) {
      const auto [code, out] = runCli("render " + sceneFile.string() + " -o " + (dir / "x.png").string() +
                                      " --width=" + std::to_string(w));
      EXPECT_EQ(code, 2) << out;
      EXPECT_NE(out.find(p->message), std::string::npos) << out;
    }
  }
  EXPECT_FALSE(checkImageEdge("width", 1));
  EXPECT_FALSE(checkImageEdge("width", kMaxImageEdge));
  std::filesystem::remove_all(dir);
}

TEST(Validation, OtherSettingsAreRefusedAlikeByParserAndRenderers) {
  struct Case {
    const char* key;
    double value;
    std::function<void(RenderSettings&, double)> set;
  };
  const Case cases[] = {
      {"opacity_unit_mm", 0.0, [](RenderSettings& r, double v) { r.opacityUnitMm = v; }},
      {"opacity_unit_mm", -2.0, [](RenderSettings& r, double v) { r.opacityUnitMm = v; }},
      {"early_termination", 0.0, [](RenderSettings& r, double v) { r.earlyTermination = float(v); }},
      {"early_termination", -0.5, [](RenderSettings& r, double v) { r.earlyTermination = float(v); }},
  };
  for (const Case& c : cases) {
    RenderSettings bad;
    c.set(bad, c.value);
    const auto p = check(bad);
    ASSERT_TRUE(p) << c.key << " " << c.value;
    SCOPED_TRACE(p->message);
    EXPECT_EQ(p->key, c.key);
    json doc = phantomScene();
    doc["render"][c.key] = c.value;
    EXPECT_EQ(parserMessage(doc, std::string("/render/") + c.key), p->message);
    Scene s = baseScene();
    c.set(s.render, c.value);
    const auto [ref, seg] = rendererMessages(s);
    EXPECT_EQ(ref, "render " + p->message);
    EXPECT_EQ(seg, "render " + p->message);
  }
  // No early termination at all is a valid request (1 or more), in a scene file too.
  json doc = phantomScene();
  doc["render"]["early_termination"] = 2;
  EXPECT_FLOAT_EQ(parseScene(doc.dump(), "/scenes/ok.json").scene.render.earlyTermination, 2.0f);
}

// The viewer's level of detail while the camera moves (render.interaction): the parser names the
// key under /render/interaction, the renderers say "render interaction ...", the level-of-detail
// functions "level of detail ...", all with the rule's words; a valid level reads back and is
// written with the scene.
TEST(Validation, InteractionLevelIsRefusedAlikeByParserAndRenderers) {
  struct Case {
    const char* key;
    double value;
  };
  for (const Case c : {Case{"pixel_size", 0}, Case{"pixel_size", -2}, Case{"pixel_size", 65},
                       Case{"step_scale", 0.5}, Case{"step_scale", 0}, Case{"step_scale", 65}}) {
    LevelOfDetail lod;
    if (std::string(c.key) == "pixel_size")
      lod.pixelSize = int(c.value);
    else
      lod.stepScale = c.value;
    const auto p = check(lod);
    ASSERT_TRUE(p) << c.key << " " << c.value;
    SCOPED_TRACE(p->message);
    EXPECT_EQ(p->key, c.key);
    json doc = phantomScene();
    doc["render"]["interaction"][c.key] = c.value;
    EXPECT_EQ(parserMessage(doc, std::string("/render/interaction/") + c.key), p->message);
    Scene s = baseScene();
    s.render.interaction = lod;
    const auto [ref, seg] = rendererMessages(s);
    EXPECT_EQ(ref, "render interaction " + p->message);
    EXPECT_EQ(seg, "render interaction " + p->message);
  }
  json doc = phantomScene();
  doc["render"]["interaction"] = {{"pixel_size", 2.5}};
  EXPECT_NE(parserMessage(doc, "/render/interaction/pixel_size").find("integer"), std::string::npos);
  doc["render"]["interaction"] = {{"pixels", 2}};
  EXPECT_NE(parserMessage(doc, "/render/interaction/pixels").find("unknown key"), std::string::npos);
  doc["render"]["interaction"] = {{"pixel_size", 5}, {"step_scale", 1.5}};
  const LoadedScene loaded = parseScene(doc.dump(), "/scenes/ok.json");
  EXPECT_EQ(loaded.scene.render.interaction, (LevelOfDetail{5, 1.5}));
  const LoadedScene again = parseScene(sceneToJson(loaded.scene, loaded.sources), "/scenes/again.json");
  EXPECT_EQ(again.scene.render.interaction, (LevelOfDetail{5, 1.5}));
  // A file without the key keeps the default.
  EXPECT_EQ(parseScene(phantomScene().dump(), "/scenes/ok.json").scene.render.interaction, RenderSettings{}.interaction);
}

TEST(Validation, ClipPlanesAreRefusedAlikeByParserAndRenderers) {
  for (const ClipPlane bad : {ClipPlane{dvec3(0.0), 1.0}, ClipPlane{dvec3(0.0, 0.0, 1.0), kInf},
                              ClipPlane{dvec3(kNan, 0.0, 1.0), 0.0}}) {
    const auto p = check(bad);
    ASSERT_TRUE(p);
    SCOPED_TRACE(p->message);
    if (std::isfinite(bad.offset) && std::isfinite(bad.normal.x)) {
      json doc = phantomScene();
      doc["objects"][0]["clip_planes"] = {
          {{"normal", {bad.normal.x, bad.normal.y, bad.normal.z}}, {"offset", bad.offset}}};
      EXPECT_EQ(parserMessage(doc, "/objects/0/clip_planes/0/" + p->key), p->message);
    }
    Scene s = baseScene();
    s.objects[0].clipPlanes = {ClipPlane{}, bad};
    const std::string expected = "object '" + s.objects[0].id + "': clip plane 1: " + p->message;
    const auto [ref, seg] = rendererMessages(s);
    EXPECT_EQ(ref, expected);
    EXPECT_EQ(seg, expected);
  }
}

TEST(Validation, TransformsAreRefusedAlikeByParserRenderersAndViewModel) {
  dmat4 singular(1.0);
  singular[1][1] = 0.0;
  dmat4 notAffine(1.0);
  notAffine[0][3] = 1.0;  // last row 1 0 0 1
  dmat4 nonFinite(1.0);
  nonFinite[3][0] = kNan;
  for (const dmat4& bad : {singular, notAffine, nonFinite}) {
    const auto p = checkWorldFromObject(bad);
    ASSERT_TRUE(p);
    SCOPED_TRACE(p->message);
    if (std::isfinite(bad[3][0])) {
      json m = json::array();
      for (int row = 0; row < 4; ++row)
        for (int col = 0; col < 4; ++col) m.push_back(bad[col][row]);
      json doc = phantomScene();
      doc["objects"][0]["transform"] = {{"matrix", m}};
      EXPECT_EQ(parserMessage(doc, "/objects/0/transform/matrix"), p->message);
    }
    Scene s = baseScene();
    s.objects[0].worldFromObject = bad;
    const std::string expected = "object '" + s.objects[0].id + "': " + p->message;
    const auto [ref, seg] = rendererMessages(s);
    EXPECT_EQ(ref, expected);
    EXPECT_EQ(seg, expected);
    gui::ViewModel vm(baseScene());
    try {
      vm.setWorldFromObject(0, bad);
      ADD_FAILURE() << "the view-model accepted the transform";
    } catch (const GeometryError& e) {
      EXPECT_EQ(e.message(), expected);  // the renderers' words, object named
    }
    EXPECT_FALSE(vm.canUndo());  // nothing stored
  }
}

TEST(Validation, CamerasAreRefusedAlikeByParserAndRenderers) {
  struct Case {
    const char* what;
    std::function<void(Camera&)> edit;
    bool inJson;  // expressible in a scene file (finite numbers)
  };
  const Case cases[] = {
      {"target at the position", [](Camera& c) { c.target = c.position; }, true},
      {"up along the view", [](Camera& c) { c.up = c.target - c.position; }, true},
      {"zero up", [](Camera& c) { c.up = dvec3(0.0); }, true},
      {"field of view 180", [](Camera& c) { c.fovDegrees = 180.0; }, true},
      {"zero height", [](Camera& c) { c.heightMm = 0.0; }, true},
      {"NaN position", [](Camera& c) { c.position.x = kNan; }, false},
  };
  for (const Case& k : cases) {
    SCOPED_TRACE(k.what);
    Scene s = baseScene();
    k.edit(s.camera);
    const auto p = check(s.camera);
    ASSERT_TRUE(p);
    if (k.inJson) {
      json doc = phantomScene();
      const Camera& c = s.camera;
      doc["camera"] = {{"position", {c.position.x, c.position.y, c.position.z}},
                       {"target", {c.target.x, c.target.y, c.target.z}},
                       {"up", {c.up.x, c.up.y, c.up.z}},
                       {"fov_degrees", c.fovDegrees},
                       {"height_mm", c.heightMm}};
      EXPECT_EQ(parserMessage(doc, "/camera/" + p->key), p->message);
    }
    EXPECT_THROW(ReferenceRenderer().render(s), GeometryError);
    const auto [ref, seg] = rendererMessages(s);
    EXPECT_EQ(ref, "camera " + p->message);
    EXPECT_EQ(seg, "camera " + p->message);
    try {  // the renderers' ray generator, used directly, applies the same rule
      RayGenerator(s.camera, 8, 8);
      ADD_FAILURE() << "the ray generator accepted the camera";
    } catch (const GeometryError& e) {
      EXPECT_EQ(e.message(), "camera " + p->message);
    }
  }
  EXPECT_FALSE(check(baseScene().camera));
}
