// "units": "suv" on a scene source: the loader's SUVbw factor applied to the values the renderer
// classifies, a typed error naming the pointer and the file when there is none.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "vobj/core/error.h"
#include "vobj/render/scene/scene_file.h"

using namespace vobj;
using namespace vobj::render;
using nlohmann::json;

namespace {

// A PET-like volume in Bq/ml: stored 0..(n-1) along x, slope 2, intercept 10.
std::shared_ptr<const Volume> petVolume(std::optional<double> factor, const std::string& reason = "") {
  auto v = std::make_shared<Volume>(glm::ivec3(8, 4, 4), VoxelType::Int16, dmat4(1.0));
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 4; ++j)
      for (int i = 0; i < 8; ++i) v->setStoredValue(v->index(i, j, k), 100.0 * i);
  v->rescaleSlope = 2.0;
  v->rescaleIntercept = 10.0;
  v->metadata.modality = "PT";
  v->metadata.valueUnit = "BQML";
  v->metadata.suvFactor = factor;
  v->metadata.suvReason = reason;
  return v;
}

json scene(const char* units) {
  json j = {{"version", 1},
            {"sources", {{{"id", "pet"}, {"path", "pet_dir"}}}},
            {"objects", {{{"id", "p"}, {"source", "pet"}, {"transfer", {{0, 1, 0, 0, 0}, {3, 1, 1, 0, 0.5}}}}}}};
  if (units) j["sources"][0]["units"] = units;
  return j;
}

}  // namespace

TEST(SceneUnits, SuvValuesAreTheLoadersValueTimesItsFactor) {
  const double factor = 0.000296;
  const auto pet = petVolume(factor);
  const LoadedScene l = parseScene(scene("suv").dump(), "/scenes/fusion.json", [&](const SourceSpec&) { return pet; });
  const Volume& v = l.scene.sources[0]->volume();
  for (int i = 0; i < 8; ++i) EXPECT_NEAR(v.value(i, 1, 2), pet->value(i, 1, 2) * factor, 1e-12) << i;
  EXPECT_EQ(v.metadata.valueUnit, "SUVbw");
  ASSERT_TRUE(v.metadata.suvFactor.has_value());
  EXPECT_EQ(*v.metadata.suvFactor, 1.0);  // the values are SUV already
  // The value range (what brick visibility is derived from) is in SUV too.
  const auto [lo, hi] = v.valueRange();
  EXPECT_NEAR(lo, 10.0 * factor, 1e-12);
  EXPECT_NEAR(hi, (2.0 * 700.0 + 10.0) * factor, 1e-12);
  // The resolver's volume is untouched (it may be shared).
  EXPECT_EQ(pet->rescaleSlope, 2.0);
  EXPECT_EQ(pet->metadata.valueUnit, "BQML");
}

TEST(SceneUnits, NativeIsTheDefaultAndKeepsBqml) {
  const auto pet = petVolume(0.5);
  for (const char* u : {static_cast<const char*>(nullptr), "native"}) {
    const LoadedScene l = parseScene(scene(u).dump(), "/scenes/fusion.json", [&](const SourceSpec&) { return pet; });
    EXPECT_EQ(l.scene.sources[0]->volume().value(3, 0, 0), pet->value(3, 0, 0));
    EXPECT_EQ(l.sources[0].units, SourceSpec::Units::Native);
  }
}

TEST(SceneUnits, NoSuvFactorIsATypedErrorNamingPointerFileAndReason) {
  const auto pet = petVolume(std::nullopt, "(0054,1001) Units is 'CNTS', not BQML");
  try {
    parseScene(scene("suv").dump(), "/scenes/fusion.json", [&](const SourceSpec&) { return pet; });
    FAIL() << "no error";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.context().jsonPointer, "/sources/0/units");
    EXPECT_EQ(e.context().path, "/scenes/fusion.json");
    const std::string w = e.what();
    EXPECT_NE(w.find("no SUV factor"), std::string::npos) << w;
    EXPECT_NE(w.find("Units is 'CNTS'"), std::string::npos) << w;
    EXPECT_NE(w.find("pet_dir"), std::string::npos) << w;
  }
}

TEST(SceneUnits, UnknownUnitsAreRefusedBeforeAnythingLoads) {
  int loads = 0;
  try {
    parseScene(scene("kBq").dump(), "/scenes/fusion.json", [&](const SourceSpec&) {
      ++loads;
      return petVolume(1.0);
    });
    FAIL() << "no error";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.context().jsonPointer, "/sources/0/units");
  }
  EXPECT_EQ(loads, 0);
}

TEST(SceneUnits, GeneratedPetIsSuvAlreadyAndOtherPhantomsHaveNoFactor) {
  json j = scene("suv");
  j["sources"][0].erase("path");
  j["sources"][0]["phantom"] = {{"generator", "torso_pet"}, {"dims", {12, 8, 10}}, {"spacing", {32, 32, 32}}};
  const LoadedScene l = parseScene(j.dump(), "/scenes/fusion.json");
  const LoadedScene plain = [&] {
    json k = j;
    k["sources"][0].erase("units");
    return parseScene(k.dump(), "/scenes/fusion.json");
  }();
  EXPECT_EQ(l.scene.sources[0]->volume().valueRange(), plain.scene.sources[0]->volume().valueRange());
  j["sources"][0]["phantom"]["generator"] = "ball";
  try {
    parseScene(j.dump(), "/scenes/fusion.json");
    FAIL() << "no error";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.context().jsonPointer, "/sources/0/units");
  }
}

TEST(SceneUnits, WriterKeepsTheUnits) {
  const auto pet = petVolume(0.25);
  const auto resolver = [&](const SourceSpec&) { return pet; };
  const LoadedScene l = parseScene(scene("suv").dump(), "/scenes/fusion.json", resolver);
  const std::string text = sceneToJson(l.scene, l.sources);
  EXPECT_EQ(json::parse(text)["sources"][0]["units"], "suv");
  const LoadedScene again = parseScene(text, "/scenes/fusion.json", resolver);
  EXPECT_EQ(again.scene.sources[0]->volume().value(5, 0, 0), l.scene.sources[0]->volume().value(5, 0, 0));
}
