// Scene files: schema, strict validation with JSON pointers, resolver, writer round trip.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "vobj/core/error.h"
#include "vobj/render/renderers/reference_renderer.h"
#include "vobj/render/scene/scene_file.h"

using namespace vobj;
using namespace vobj::render;
using nlohmann::json;

namespace {

json fullScene() {
  return json::parse(R"({
    "version": 1,
    "description": "every key of the format",
    "sources": [
      {"id": "ct", "phantom": {"generator": "torso_ct", "dims": [24, 16, 20], "spacing": [16, 16, 16], "type": "int16",
                               "params": {"seed": 3}},
       "label_phantom": {"generator": "torso_labels", "dims": [24, 16, 20], "spacing": [16, 16, 16]}},
      {"id": "ball", "phantom": {"generator": "ball", "dims": [16, 16, 16], "spacing": [2, 2, 2], "type": "uint8",
                                 "params": {"radius_mm": 10}}}
    ],
    "objects": [
      {"id": "torso", "source": "ct",
       "transfer": [[-200, 0.8, 0.5, 0.4, 0], [40, 0.8, 0.5, 0.4, 0.01]],
       "regions": [{"label": 3, "transfer": [[200, 1, 1, 0.9, 0], [600, 1, 1, 0.9, 0.6]],
                    "material": {"specular": 0.6, "shininess": 20}}],
       "material": {"ambient": 0.2, "diffuse": 0.8, "specular": 0.1, "shininess": 40, "emissive": [0, 0.1, 0]},
       "shading": true,
       "clip_planes": [{"normal": [0, 1, 0], "offset": 10}],
       "visible": true},
      {"id": "a", "source": "ball", "transfer": [[50, 1, 0, 0, 0], [150, 1, 0, 0, 0.2], [200, 1, 1, 0, 0.5]],
       "shading": false,
       "transform": {"translate": [10, 0, 0], "rotate": {"axis": [0, 0, 1], "degrees": 90}, "scale": [2, 1, 1]}},
      {"id": "b", "source": "ball", "transfer": [[50, 0, 0, 1, 0], [150, 0, 0, 1, 0.2]], "visible": false,
       "transform": {"matrix": [1, 0, 0, 5,  0, 1, 0, 6,  0, 0, 1, 7,  0, 0, 0, 1]}}
    ],
    "camera": {"projection": "perspective", "position": [0, -900, 0], "target": [0, 0, 0], "up": [0, 0, 1],
               "fov_degrees": 35, "height_mm": 250},
    "lights": [{"type": "headlight", "intensity": 0.8},
               {"type": "directional", "direction": [1, 1, -1], "color": [1, 0.9, 0.8], "intensity": 0.5}],
    "background": [0.1, 0.2, 0.3, 1],
    "render": {"width": 32, "height": 24, "step_mm": 2, "opacity_unit_mm": 1.5, "early_termination": 0.98,
               "exact_boundaries": true}
  })");
}

LoadedScene parse(const json& j, const SourceResolver& resolver = {}) {
  return parseScene(j.dump(), "/scenes/test.json", resolver);
}

// Expects a SceneError at `pointer`; returns its message.
std::string expectError(const json& j, const std::string& pointer, const SourceResolver& resolver = {}) {
  try {
    parse(j, resolver);
  } catch (const SceneError& e) {
    EXPECT_EQ(e.context().jsonPointer, pointer) << e.what();
    EXPECT_EQ(e.context().path, "/scenes/test.json");
    const std::string w = e.what();
    EXPECT_EQ(w.find('\n'), std::string::npos) << w;  // one line
    EXPECT_NE(w.find(pointer), std::string::npos) << w;
    return w;
  }
  ADD_FAILURE() << "no SceneError for " << pointer;
  return {};
}

}  // namespace

TEST(SceneFile, ReadsEveryKey) {
  const LoadedScene l = parse(fullScene());
  const Scene& s = l.scene;
  ASSERT_EQ(s.sources.size(), 2u);
  ASSERT_EQ(l.sources.size(), 2u);
  EXPECT_EQ(l.sources[0].phantom->generator, "torso_ct");
  EXPECT_EQ(s.sources[0]->volume().type(), VoxelType::Int16);
  EXPECT_EQ(s.sources[0]->volume().dims(), glm::ivec3(24, 16, 20));
  ASSERT_NE(s.sources[0]->labels(), nullptr);
  EXPECT_EQ(s.sources[1]->volume().type(), VoxelType::UInt8);
  ASSERT_EQ(s.objects.size(), 3u);
  const VObject& t = s.objects[0];
  EXPECT_EQ(t.source, s.sources[0]);
  EXPECT_EQ(t.transfer.points().size(), 2u);
  EXPECT_FLOAT_EQ(t.transfer.points()[1].alpha, 0.01f);
  ASSERT_EQ(t.regions.size(), 1u);
  EXPECT_EQ(t.regions[0].label, 3);
  EXPECT_FLOAT_EQ(t.regions[0].material.specular, 0.6f);
  EXPECT_FLOAT_EQ(t.regions[0].material.ambient, 0.2f);  // inherited from the object's material
  EXPECT_FLOAT_EQ(t.material.emissive.g, 0.1f);
  ASSERT_EQ(t.clipPlanes.size(), 1u);
  EXPECT_EQ(t.clipPlanes[0].normal, dvec3(0, 1, 0));
  EXPECT_EQ(t.clipPlanes[0].offset, 10.0);
  // scale, then rotate, then translate: object point (1, 0, 0) -> (2, 0, 0) -> (0, 2, 0) -> (10, 2, 0).
  const dvec3 p = transformPoint(s.objects[1].worldFromObject, {1, 0, 0});
  EXPECT_NEAR(glm::length(p - dvec3(10, 2, 0)), 0.0, 1e-12);
  EXPECT_FALSE(s.objects[1].shading);
  EXPECT_EQ(s.objects[1].source, s.objects[2].source);
  EXPECT_FALSE(s.objects[2].visible);
  EXPECT_EQ(transformPoint(s.objects[2].worldFromObject, dvec3(0.0)), dvec3(5, 6, 7));  // row-major
  EXPECT_EQ(s.camera.fovDegrees, 35.0);
  EXPECT_EQ(s.camera.heightMm, 250.0);
  ASSERT_EQ(s.lights.size(), 2u);
  EXPECT_EQ(s.lights[0].type, Light::Type::Headlight);
  EXPECT_FLOAT_EQ(s.lights[0].intensity, 0.8f);
  EXPECT_EQ(s.lights[1].direction, dvec3(1, 1, -1));
  EXPECT_FLOAT_EQ(s.background.b, 0.3f);
  EXPECT_EQ(s.render.width, 32);
  EXPECT_EQ(s.render.height, 24);
  EXPECT_EQ(s.render.stepMm, 2.0);
  EXPECT_EQ(s.render.opacityUnitMm, 1.5);
  EXPECT_FLOAT_EQ(s.render.earlyTermination, 0.98f);
  EXPECT_TRUE(s.render.exactBoundaries);
  json off = fullScene();
  off["render"].erase("exact_boundaries");
  EXPECT_FALSE(parse(off).scene.render.exactBoundaries) << "off by default: images stay what they were";
  EXPECT_FALSE(s.render.preIntegration) << "off by default";
  json pre = fullScene();
  pre["render"]["pre_integration"] = true;
  pre["render"]["pre_integration_size"] = 512;
  const Scene withPre = parse(pre).scene;
  EXPECT_TRUE(withPre.render.preIntegration);
  EXPECT_EQ(withPre.render.preIntegrationSize, 512);
}

TEST(SceneFile, TwoObjectsOnOneSourceShareOneCopyOfTheVoxels) {
  const LoadedScene l = parse(fullScene());
  const Scene& s = l.scene;
  ASSERT_EQ(s.objects[1].source.get(), s.objects[2].source.get());
  // Owners of the voxels: the DataSource only (one copy, 16^3 bytes of uint8).
  EXPECT_EQ(s.sources[1]->volumePtr().use_count(), 1);
  EXPECT_EQ(s.sources[1]->volume().byteSize(), 16u * 16u * 16u);
  EXPECT_EQ(&s.objects[1].source->volume(), &s.objects[2].source->volume());
}

TEST(SceneFile, WriterRoundTripsExactly) {
  const LoadedScene a = parse(fullScene());
  const std::string text = sceneToJson(a.scene, a.sources);
  const LoadedScene b = parseScene(text, "/scenes/test.json");
  EXPECT_EQ(sceneToJson(b.scene, b.sources), text);
  ASSERT_EQ(b.scene.objects.size(), a.scene.objects.size());
  for (std::size_t i = 0; i < a.scene.objects.size(); ++i) {
    EXPECT_EQ(b.scene.objects[i].worldFromObject, a.scene.objects[i].worldFromObject);
    EXPECT_EQ(b.scene.objects[i].transfer.points().size(), a.scene.objects[i].transfer.points().size());
  }
  Scene sa = a.scene, sb = b.scene;
  sa.objects[2].visible = sb.objects[2].visible = true;
  const Image ia = ReferenceRenderer().render(sa), ib = ReferenceRenderer().render(sb);
  EXPECT_EQ(0, std::memcmp(ia.pixels.data(), ib.pixels.data(), ia.pixels.size() * sizeof(glm::vec4)));
}

TEST(SceneFile, WriterNeedsADescriptionOfEverySource) {
  const LoadedScene a = parse(fullScene());
  std::vector<SourceSpec> specs = a.sources;
  specs.pop_back();
  EXPECT_THROW(sceneToJson(a.scene, specs), ArgumentError);
}

TEST(SceneFile, SaveAndLoadFromDisk) {
  const auto dir = std::filesystem::temp_directory_path() / "vobj_scene_file_test";
  std::filesystem::create_directories(dir);
  const LoadedScene a = parse(fullScene());
  saveScene(dir / "s.json", a.scene, a.sources);
  const LoadedScene b = loadScene(dir / "s.json");
  EXPECT_EQ(sceneToJson(b.scene, b.sources), sceneToJson(a.scene, a.sources));
  EXPECT_THROW(loadScene(dir / "missing.json"), IoError);
  std::filesystem::remove_all(dir);
}

TEST(SceneFile, FileSourcesGoToTheResolverWithPathsRelativeToTheSceneFile) {
  json j = fullScene();
  j["sources"][1] = {{"id", "ball"},
                     {"path", "../data/ball.nii.gz"},
                     {"series_uid", "1.2.3"},
                     {"time_index", 4},
                     {"label_path", "labels.nii"}};
  std::vector<SourceSpec> calls;
  const SourceResolver resolver = [&](const SourceSpec& s) {
    calls.push_back(s);
    return std::make_shared<const Volume>(
        synth::makeBall({8, 8, 8}, dvec3(1.0), 3.0, 200, 0, 1, VoxelType::UInt8));
  };
  const LoadedScene l = parse(j, resolver);
  ASSERT_EQ(calls.size(), 2u);
  EXPECT_EQ(calls[0].resolved, std::filesystem::path("/scenes/../data/ball.nii.gz"));
  EXPECT_EQ(calls[0].seriesUid, "1.2.3");
  EXPECT_EQ(calls[0].timeIndex, 4);
  EXPECT_EQ(calls[0].role, SourceSpec::Role::Volume);
  EXPECT_EQ(calls[1].role, SourceSpec::Role::Labels);
  EXPECT_EQ(calls[1].resolved, std::filesystem::path("/scenes/labels.nii"));
  EXPECT_EQ(l.sources[1].path, "../data/ball.nii.gz");
  EXPECT_NE(l.scene.sources[1]->labels(), nullptr);
  // The writer keeps paths as written.
  const json back = json::parse(sceneToJson(l.scene, l.sources));
  EXPECT_EQ(back["sources"][1]["path"], "../data/ball.nii.gz");
  EXPECT_EQ(back["sources"][1]["time_index"], 4);

  // No resolver, or a failing one: errors at the source's path.
  expectError(j, "/sources/1/path");
  const SourceResolver failing = [](const SourceSpec& s) -> std::shared_ptr<const Volume> {
    throw IoError("no such file", ErrorContext{s.resolved.string(), "", ""});
  };
  const std::string msg = expectError(j, "/sources/1/path", failing);
  EXPECT_NE(msg.find("no such file"), std::string::npos);
}

// The JSON is checked whole before any source is read: an error anywhere in the text comes
// before (and without) a call of the resolver, and the spec alone holds what the file says.
TEST(SceneFile, TheTextIsCheckedBeforeAnySourceIsRead) {
  json j = fullScene();
  j["sources"][1] = {{"id", "ball"}, {"path", "ball.nii.gz"}};
  int calls = 0;
  const SourceResolver counting = [&](const SourceSpec&) {
    ++calls;
    return std::make_shared<const Volume>(synth::makeBall({8, 8, 8}, dvec3(1.0), 3.0, 200, 0, 1, VoxelType::UInt8));
  };
  json late = j;
  late["render"]["width"] = "wide";  // the last key of the document
  expectError(late, "/render/width", counting);
  json bad = j;
  bad["objects"][2]["transform"]["matrix"][0] = 0;  // singular
  expectError(bad, "/objects/2/transform/matrix", counting);
  EXPECT_EQ(calls, 0);

  const SceneSpec spec = parseSceneSpec(j.dump(), "/scenes/test.json");
  ASSERT_EQ(spec.sources.size(), 2u);
  EXPECT_EQ(spec.sources[1].resolved, std::filesystem::path("/scenes/ball.nii.gz"));
  ASSERT_EQ(spec.objects.size(), 3u);
  EXPECT_EQ(spec.objects[1].source, "ball");
  EXPECT_EQ(spec.objects[1].jsonPointer, "/objects/1");
  EXPECT_EQ(spec.objects[1].object.source, nullptr);
  EXPECT_EQ(spec.render.width, 32);
  // Building resolves each file source once and shares it between the objects that name it.
  const LoadedScene l = buildScene(spec, "/scenes/test.json", counting);
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(l.scene.objects[1].source, l.scene.objects[2].source);
  EXPECT_EQ(l.scene.objects[1].source, l.scene.sources[1]);
  // A spec built by a program is checked as a file is: an unknown source id names the object.
  SceneSpec dangling = spec;
  dangling.objects[0].source = "nope";
  try {
    buildScene(dangling, "/scenes/test.json", counting);
    ADD_FAILURE() << "a dangling source id was accepted";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.context().jsonPointer, "/objects/0/source");
  }
}

TEST(SceneFile, MalformedFilesNameTheJsonPointer) {
  struct Case {
    const char* what;
    std::function<void(json&)> edit;
    const char* pointer;
  };
  const std::vector<Case> cases = {
      {"alpha out of range", [](json& j) { j["objects"][1]["transfer"][2][4] = 1.5; },
       "/objects/1/transfer/2/4"},
      {"value is a string", [](json& j) { j["objects"][1]["transfer"][0][0] = "fifty"; },
       "/objects/1/transfer/0/0"},
      {"short transfer point",
       [](json& j) {
         j["objects"][0]["transfer"][1] = {40, 1, 1, 1};
       },
       "/objects/0/transfer/1"},
      {"unknown root key", [](json& j) { j["camera_x"] = 1; }, "/camera_x"},
      {"unknown object key", [](json& j) { j["objects"][2]["colour"] = 1; }, "/objects/2/colour"},
      {"unknown material key", [](json& j) { j["objects"][0]["material"]["shine"] = 1; },
       "/objects/0/material/shine"},
      {"missing source", [](json& j) { j["objects"][1]["source"] = "nope"; }, "/objects/1/source"},
      {"source key missing", [](json& j) { j["objects"][1].erase("source"); }, "/objects/1"},
      {"version 2", [](json& j) { j["version"] = 2; }, "/version"},
      {"no version", [](json& j) { j.erase("version"); }, "/"},
      {"bad projection", [](json& j) { j["camera"]["projection"] = "fisheye"; }, "/camera/projection"},
      {"fov 180", [](json& j) { j["camera"]["fov_degrees"] = 180; }, "/camera/fov_degrees"},
      {"up parallel",
       [](json& j) {
         j["camera"]["up"] = {0, 1, 0};
       },
       "/camera/up"},
      {"negative step", [](json& j) { j["render"]["step_mm"] = -1; }, "/render/step_mm"},
      {"step below a micrometre", [](json& j) { j["render"]["step_mm"] = 1e-6; }, "/render/step_mm"},
      {"width not an integer", [](json& j) { j["render"]["width"] = 3.5; }, "/render/width"},
      {"width is a string", [](json& j) { j["render"]["width"] = "32"; }, "/render/width"},
      {"background of 2",
       [](json& j) {
         j["background"] = {0, 0};
       },
       "/background"},
      {"light type", [](json& j) { j["lights"][1]["type"] = "spot"; }, "/lights/1/type"},
      {"directional without direction", [](json& j) { j["lights"][1].erase("direction"); }, "/lights/1"},
      {"zero light direction",
       [](json& j) {
         j["lights"][1]["direction"] = {0, 0, 0};
       },
       "/lights/1/direction"},
      {"clip normal zero",
       [](json& j) {
         j["objects"][0]["clip_planes"][0]["normal"] = {0, 0, 0};
       },
       "/objects/0/clip_planes/0/normal"},
      {"clip offset missing", [](json& j) { j["objects"][0]["clip_planes"][0].erase("offset"); },
       "/objects/0/clip_planes/0"},
      {"matrix not affine", [](json& j) { j["objects"][2]["transform"]["matrix"][12] = 1; },
       "/objects/2/transform/matrix"},
      {"matrix singular",
       [](json& j) {
         j["objects"][2]["transform"]["matrix"] = {1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
       },
       "/objects/2/transform/matrix"},
      {"matrix and translate",
       [](json& j) {
         j["objects"][2]["transform"]["translate"] = {1, 2, 3};
       },
       "/objects/2/transform/matrix"},
      {"zero scale",
       [](json& j) {
         j["objects"][1]["transform"]["scale"] = {2, 0, 1};
       },
       "/objects/1/transform/scale"},
      {"rotate without degrees", [](json& j) { j["objects"][1]["transform"]["rotate"].erase("degrees"); },
       "/objects/1/transform/rotate"},
      // Found by fuzzing: a scale of 1e300 made "worldFromVoxel is singular" at render time without
      // the file, an axis of 1e300 a geometry error without the pointer.
      {"scale beyond 1e6",
       [](json& j) {
         j["objects"][1]["transform"]["scale"] = {1e300, 1, 1};
       },
       "/objects/1/transform/scale"},
      {"rotation axis overflowing",
       [](json& j) {
         j["objects"][1]["transform"]["rotate"]["axis"] = {1e300, 0, 0};
       },
       "/objects/1/transform/rotate/axis"},
      {"duplicate object id", [](json& j) { j["objects"][2]["id"] = "a"; }, "/objects/2/id"},
      {"duplicate source id", [](json& j) { j["sources"][1]["id"] = "ct"; }, "/sources/1/id"},
      {"source without path", [](json& j) { j["sources"][1].erase("phantom"); }, "/sources/1"},
      {"unknown generator", [](json& j) { j["sources"][1]["phantom"]["generator"] = "cube"; },
       "/sources/1/phantom/generator"},
      {"unknown phantom param", [](json& j) { j["sources"][1]["phantom"]["params"]["radius"] = 3; },
       "/sources/1/phantom/params/radius"},
      {"huge phantom",
       [](json& j) {
         j["sources"][1]["phantom"]["dims"] = {4096, 4096, 4096};
       },
       "/sources/1/phantom/dims"},
      {"bad voxel type", [](json& j) { j["sources"][1]["phantom"]["type"] = "int8"; },
       "/sources/1/phantom/type"},
      {"labels on other grid",
       [](json& j) {
         j["sources"][0]["label_phantom"]["dims"] = {8, 8, 8};
       },
       "/sources/0/label_phantom"},
      {"labels on a shifted grid",
       [](json& j) {
         j["sources"][0]["label_phantom"]["spacing"] = {16, 16, 17};
       },
       "/sources/0/label_phantom"},
      {"regions without labels",
       [](json& j) { j["objects"][1]["regions"] = json::parse(R"([{"label": 1, "transfer": []}])"); },
       "/objects/1/regions"},
      {"region label negative", [](json& j) { j["objects"][0]["regions"][0]["label"] = -1; },
       "/objects/0/regions/0/label"},
      {"objects not an array", [](json& j) { j["objects"] = json::object(); }, "/objects"},
      {"key with slash", [](json& j) { j["render"]["a/b~c"] = 1; }, "/render/a~1b~0c"},
      {"early termination 0", [](json& j) { j["render"]["early_termination"] = 0; },
       "/render/early_termination"},
      {"shading not bool", [](json& j) { j["objects"][0]["shading"] = 1; }, "/objects/0/shading"},
      {"exact boundaries not bool", [](json& j) { j["render"]["exact_boundaries"] = "yes"; },
       "/render/exact_boundaries"},
      {"pre-integration not bool", [](json& j) { j["render"]["pre_integration"] = 1; }, "/render/pre_integration"},
      {"pre-integration table too small", [](json& j) { j["render"]["pre_integration_size"] = 8; },
       "/render/pre_integration_size"},
      {"pre-integration table too large", [](json& j) { j["render"]["pre_integration_size"] = 4096; },
       "/render/pre_integration_size"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    json j = fullScene();
    c.edit(j);
    expectError(j, c.pointer);
  }
}

// Text the JSON library would accept or fail on untyped (found by fuzzing `vobj render`): a
// duplicate key (the library keeps the last value silently), a number beyond double, a key of
// 100 000 characters (echoed whole, it made a 200 kB error line).
TEST(SceneFile, DuplicateKeysOverflowingNumbersAndHugeKeysAreTypedErrors) {
  const std::string base = fullScene().dump();
  const auto errorOf = [](const std::string& text) -> SceneError {
    try {
      parseScene(text, "/scenes/odd.json");
    } catch (const SceneError& e) {
      return e;
    }
    ADD_FAILURE() << "no error";
    return SceneError("", {});
  };
  // A second "early_termination" after the first in /render.
  std::string dup = base;
  const std::size_t at = dup.find("\"early_termination\"");
  ASSERT_NE(at, std::string::npos);
  dup.insert(at, "\"early_termination\":0.5,");
  SceneError e = errorOf(dup);
  EXPECT_EQ(e.context().jsonPointer, "/render/early_termination") << e.what();
  EXPECT_NE(std::string(e.what()).find("duplicate key"), std::string::npos) << e.what();
  // A duplicate inside an array element: the pointer counts the elements.
  std::string dupLight = base;
  const std::size_t li = dupLight.find("\"type\":\"directional\"");
  ASSERT_NE(li, std::string::npos);
  dupLight.insert(li, "\"type\":\"headlight\",");
  e = errorOf(dupLight);
  EXPECT_EQ(e.context().jsonPointer, "/lights/1/type") << e.what();

  std::string big = base;
  const std::size_t w = big.find("\"width\":32");
  ASSERT_NE(w, std::string::npos);
  big.replace(w, 10, "\"width\":1e999");
  e = errorOf(big);
  EXPECT_EQ(e.context().path, "/scenes/odd.json");
  EXPECT_NE(std::string(e.what()).find("number overflow"), std::string::npos) << e.what();

  std::string huge = base;
  huge.insert(1, "\"" + std::string(100000, 'z') + "\":1,");
  e = errorOf(huge);
  EXPECT_LT(std::string(e.what()).size(), 400u);
}

TEST(SceneFile, InvalidJsonSaysWhereOnOneLine) {
  try {
    parseScene("{\n  \"version\": 1,\n  \"sources\": [,]\n}", "/scenes/broken.json");
    FAIL() << "no error";
  } catch (const SceneError& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("/scenes/broken.json"), std::string::npos) << w;
    EXPECT_NE(w.find("line 3"), std::string::npos) << w;
    EXPECT_EQ(w.find('\n'), std::string::npos) << w;
  }
}
