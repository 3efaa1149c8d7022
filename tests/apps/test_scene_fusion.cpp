// vobj scene fusion, end to end: the command writes a scene file, which is loaded as the viewer and
// vobj render load it. The PET object's values are SUV (the loader's SUVbw factor, and for the
// phantom the factor its generator wrote), every source keeps its DICOM geometry, the PET sits
// where the placement says (the shared patient frame, a registration file's matrix, or a
// registration run by the command), and bad inputs are one-line typed errors naming the file and
// the JSON pointer, leaving no scene behind.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "test_data.h"
#include "vobj/core/affine.h"
#include "vobj/io/load.h"
#include "vobj/render/scene/presets.h"
#include "vobj/render/scene/scene_file.h"
#include "vobj/scene_io/file_resolver.h"

using namespace vobj;
namespace fs = std::filesystem;

namespace {

struct CliRun {
  int code = -1;
  std::string output;  // stdout and stderr
};

CliRun vobjCli(const std::string& args) {
  CliRun r;
  const std::string cmd = std::string("'") + VOBJ_CLI + "' " + args + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  const int status = ::pclose(p);
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

fs::path workDir(const std::string& name) {
  const fs::path d = test::binaryDir("tests/apps/scene_fusion") / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string q(const fs::path& p) {
  return "'" + p.string() + "'";
}

const render::VObject& objectNamed(const render::Scene& s, const std::string& id) {
  for (const auto& o : s.objects)
    if (o.id == id) return o;
  throw std::runtime_error("no object " + id);
}

// The scene's PET values are the DICOM values times the loader's SUV factor, voxel for voxel
// (sampled), on the DICOM grid; the largest SUV is returned.
double expectSuvOnDicomGrid(const render::Scene& scene, const Volume& raw) {
  const Volume& suv = objectNamed(scene, "pet").source->volume();
  EXPECT_EQ(suv.dims(), raw.dims());
  EXPECT_EQ(suv.worldFromVoxel(), raw.worldFromVoxel());
  const double factor = raw.metadata.suvFactor.value_or(std::nan(""));
  double most = 0.0;
  const glm::ivec3 n = raw.dims();
  for (int k = 0; k < n.z; k += 3)
    for (int j = 0; j < n.y; j += 3)
      for (int i = 0; i < n.x; i += 2) {
        const double want = raw.value(i, j, k) * factor;
        EXPECT_NEAR(suv.value(i, j, k), want, 1e-5 * (1.0 + std::abs(want))) << i << "," << j << "," << k;
        most = std::max(most, suv.value(i, j, k));
      }
  return most;
}

// Presets are what the scene's transfer functions are: CT fusion context in HU, hot iron in SUV.
void expectPreset(const render::TransferFunction& got, const std::string& preset) {
  const auto want = render::makePreset(preset, render::Histogram{}).points();
  ASSERT_EQ(got.points().size(), want.size()) << preset;
  for (std::size_t i = 0; i < want.size(); ++i) {
    const render::TransferPoint& g = got.points()[i];
    EXPECT_EQ(g.value, want[i].value) << preset << " point " << i;
    EXPECT_EQ(g.rgb, want[i].rgb) << preset << " point " << i;
    EXPECT_EQ(g.alpha, want[i].alpha) << preset << " point " << i;
  }
}
void expectPresets(const render::Scene& scene) {
  expectPreset(objectNamed(scene, "ct").transfer, "CT fusion");
  expectPreset(objectNamed(scene, "pet").transfer, "PET hot iron");
}

fs::path phantoms() {
  return test::sampleData("phantoms");
}

}  // namespace

TEST(SceneFusion, PhantomPetIsSuvInTheSharedPatientFrame) {
  VOBJ_REQUIRE_DIR(phantoms() / ".complete");
  const fs::path d = workDir("phantom");
  const CliRun r = vobjCli("scene fusion " + q(phantoms() / "ct") + " " + q(phantoms() / "pet") + " -o " +
                           q(d / "f.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("one Frame of Reference"), std::string::npos) << r.output;
  const render::LoadedScene l = scene_io::loadScene(d / "f.json");
  ASSERT_EQ(l.scene.objects.size(), 2u);
  EXPECT_EQ(l.scene.objects[0].id, "ct");  // the CT first: at a shared sample it composites first
  EXPECT_EQ(l.scene.objects[1].id, "pet");
  for (const auto& o : l.scene.objects) EXPECT_EQ(o.worldFromObject, dmat4(1.0)) << o.id;
  EXPECT_EQ(objectNamed(l.scene, "pet").compositing, render::Compositing::Dvr);
  const Volume ct = io::loadOne(phantoms() / "ct"), pet = io::loadOne(phantoms() / "pet");
  EXPECT_EQ(objectNamed(l.scene, "ct").source->volume().worldFromVoxel(), ct.worldFromVoxel());
  // sample_data/README.md: SUV 1 = 370e6 * 2^(-3600/6586.2) / 75000 = 3377.5 Bq/ml.
  const double written = 75000.0 / (370e6 * std::pow(2.0, -3600.0 / 6586.2));
  ASSERT_TRUE(pet.metadata.suvFactor.has_value());
  EXPECT_NEAR(*pet.metadata.suvFactor, written, 1e-6 * written);
  // The bladder (SUV 30, 10 % noise) is the hottest: SUVs, not Bq/ml (tens of thousands).
  const double most = expectSuvOnDicomGrid(l.scene, pet);
  EXPECT_GT(most, 25.0);
  EXPECT_LT(most, 45.0);
  expectPresets(l.scene);
  for (const auto& s : l.sources)
    if (s.id == "pet") {
      EXPECT_EQ(s.units, render::SourceSpec::Units::Suv);
    }
}

TEST(SceneFusion, MipModeShowsThePetAsAProjection) {
  VOBJ_REQUIRE_DIR(phantoms() / ".complete");
  const fs::path d = workDir("mip");
  const CliRun r = vobjCli("scene fusion " + q(phantoms() / "ct") + " " + q(phantoms() / "pet") +
                           " --mode mip -o " + q(d / "f.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  const render::LoadedScene l = scene_io::loadScene(d / "f.json");
  EXPECT_EQ(objectNamed(l.scene, "pet").compositing, render::Compositing::Mip);
  EXPECT_EQ(objectNamed(l.scene, "ct").compositing, render::Compositing::Dvr);
}

TEST(SceneFusion, RegistrationFilePlacesThePet) {
  VOBJ_REQUIRE_DIR(phantoms() / ".complete");
  const fs::path d = workDir("registration");
  // A known rigid motion: 10 degrees about z through (20, 0, -100), then (5, -3, 2) mm.
  const dmat4 m = translation({5.0, -3.0, 2.0}) * translation({20.0, 0.0, -100.0}) *
                  rotation({0.0, 0.0, 1.0}, 10.0) * translation({-20.0, 0.0, 100.0});
  std::ofstream(d / "t.json") << "{\"fixed\": \"ct\", \"moving\": \"pet\", \"fixedFromMoving\": [[" << m[0][0]
                              << "," << m[1][0] << "," << m[2][0] << "," << m[3][0] << "],[" << m[0][1] << ","
                              << m[1][1] << "," << m[2][1] << "," << m[3][1] << "],[" << m[0][2] << ","
                              << m[1][2] << "," << m[2][2] << "," << m[3][2] << "],[0,0,0,1]]}";
  const CliRun r = vobjCli("scene fusion " + q(phantoms() / "ct") + " " + q(phantoms() / "pet") +
                           " --registration " + q(d / "t.json") + " -o " + q(d / "f.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  const render::LoadedScene l = scene_io::loadScene(d / "f.json");
  const dmat4 got = objectNamed(l.scene, "pet").worldFromObject;
  for (int c = 0; c < 4; ++c)
    for (int row = 0; row < 4; ++row)
      EXPECT_NEAR(got[c][row], m[c][row], 1e-5) << "column " << c << " row " << row;
  EXPECT_EQ(objectNamed(l.scene, "ct").worldFromObject, dmat4(1.0));
}

TEST(SceneFusion, BadInputsAreTypedErrorsAndWriteNothing) {
  VOBJ_REQUIRE_DIR(phantoms() / ".complete");
  const fs::path d = workDir("errors");
  const std::string pair = q(phantoms() / "ct") + " " + q(phantoms() / "pet");
  const auto fails = [&](const std::string& registration, const std::string& expect) {
    std::ofstream(d / "t.json") << registration;
    const CliRun r =
        vobjCli("scene fusion " + pair + " --registration " + q(d / "t.json") + " -o " + q(d / "f.json"));
    EXPECT_EQ(r.code, 2) << r.output;
    EXPECT_NE(r.output.find((d / "t.json").string() + ": " + expect), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(d / "f.json"));
  };
  fails("{\"fixedFromMoving\": [[1,0,0,0],[0,1,0,0],[0,0,1,0]]}",
        "/fixedFromMoving: expected 4 rows of 4 numbers");
  fails("{\"fixedFromMoving\": [[1,0,0,0],[0,1,0,0],[0,0,1,\"x\"],[0,0,0,1]]}",
        "/fixedFromMoving/2/3: expected a finite number");
  fails("{\"fixedFromMoving\": [[1,0,0,0],[0,1,0,0],[0,0,0,0],[0,0,0,1]]}", "/fixedFromMoving: ");
  fails("{\"fixedFromMoving\": [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,1,1]]}",
        "/fixedFromMoving/3: the last row is not 0 0 0 1");
  fails("{\"transform\": []}", "/fixedFromMoving: no \"fixedFromMoving\"");
  fails("not json", "not JSON");
  // A PET without an SUV factor (here the CT given as the PET) names the PET's path.
  const CliRun r =
      vobjCli("scene fusion " + q(phantoms() / "ct") + " " + q(phantoms() / "ct") + " -o " + q(d / "f.json"));
  EXPECT_EQ(r.code, 2) << r.output;
  EXPECT_NE(r.output.find((phantoms() / "ct").string() + ": the PET has no SUV factor"), std::string::npos)
      << r.output;
  const CliRun m = vobjCli("scene fusion " + pair + " --mode blend -o " + q(d / "f.json"));
  EXPECT_EQ(m.code, 2);
  EXPECT_NE(m.output.find("--mode: 'blend' is not one of intermixed|mip"), std::string::npos) << m.output;
  EXPECT_FALSE(fs::exists(d / "f.json"));
}

TEST(SceneFusion, UnknownFrameOfReferenceIsRegistered) {
  // A NIfTI CT keeps no Frame of Reference: the command registers the PET onto it. The NIfTI has
  // the DICOM CT's geometry, so the right answer is the identity (within a fraction of the PET's
  // 4 mm voxel); the centres of mass of the CT and PET bodies lie about 38 mm apart in z, so
  // starting from them alone would not be good enough.
  VOBJ_REQUIRE_DIR(phantoms() / ".complete");
  const fs::path d = workDir("register");
  const CliRun c = vobjCli("convert " + q(phantoms() / "ct") + " -o " + q(d / "ct.nii.gz"));
  ASSERT_EQ(c.code, 0) << c.output;
  const CliRun r = vobjCli("scene fusion " + q(d / "ct.nii.gz") + " " + q(phantoms() / "pet") +
                           " --levels 2 --samples 3000 --iterations 50 -o " + q(d / "f.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  EXPECT_NE(r.output.find("registering the PET onto the CT"), std::string::npos) << r.output;
  const render::LoadedScene l = scene_io::loadScene(d / "f.json");
  const dmat4 got = objectNamed(l.scene, "pet").worldFromObject;
  EXPECT_LT(glm::length(dvec3(got[3])), 2.0) << r.output;
  for (int c2 = 0; c2 < 3; ++c2)
    for (int row = 0; row < 3; ++row) EXPECT_NEAR(got[c2][row], c2 == row ? 1.0 : 0.0, 0.02);
}

TEST(SceneFusion, AcrinPetCtIsSuvInTheSharedFrame) {
  const fs::path a = test::sharedData("acrin-nsclc-fdg-pet");
  VOBJ_REQUIRE_DIR(a / "PET_AC");
  const fs::path d = workDir("acrin");
  const CliRun r = vobjCli("scene fusion " + q(a / "CT") + " " + q(a / "PET_AC") + " -o " + q(d / "f.json"));
  ASSERT_EQ(r.code, 0) << r.output;
  const render::LoadedScene l = scene_io::loadScene(d / "f.json");
  const Volume ct = io::loadOne(a / "CT"), pet = io::loadOne(a / "PET_AC");
  ASSERT_EQ(ct.metadata.frameOfReferenceUid, pet.metadata.frameOfReferenceUid);  // data/README.md
  for (const auto& o : l.scene.objects) EXPECT_EQ(o.worldFromObject, dmat4(1.0)) << o.id;
  EXPECT_EQ(objectNamed(l.scene, "ct").source->volume().worldFromVoxel(), ct.worldFromVoxel());
  // 588.8 MBq, 91 kg: SUV 1 is about 6.5 kBq/ml before decay; the factor is the loader's.
  ASSERT_TRUE(pet.metadata.suvFactor.has_value()) << pet.metadata.suvReason;
  EXPECT_GT(*pet.metadata.suvFactor, 91000.0 / 588.8e6);  // the dose decays before the scan
  const double most = expectSuvOnDicomGrid(l.scene, pet);
  // An FDG study's hottest voxels (bladder, brain or a tumour): SUV in the tens, not Bq/ml.
  EXPECT_GT(most, 5.0);
  EXPECT_LT(most, 100.0);
  expectPresets(l.scene);
  // The NAC PET is in PROPCNTS: no SUV, a typed error naming it.
  const CliRun nac =
      vobjCli("scene fusion " + q(a / "CT") + " " + q(a / "PET_NAC") + " -o " + q(d / "nac.json"));
  EXPECT_EQ(nac.code, 2);
  EXPECT_NE(nac.output.find("PET_NAC: the PET has no SUV factor (unit 'PROPCNTS'"), std::string::npos)
      << nac.output;
}
