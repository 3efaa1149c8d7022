// Scene files over real files: the demo fusion scene's PET, read from the vobj-phantoms DICOM
// series, is classified in body-weight SUV (the loader's factor), and a PET without a factor is
// a typed error naming the source's pointer.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>
#include <sstream>

#include "test_data.h"
#include "vobj/core/error.h"
#include "vobj/io/dicom_seg.h"
#include "vobj/io/dicom_writer.h"
#include "vobj/io/load.h"
#include "vobj/io/nifti.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/scene/scene_file.h"
#include "vobj/scene_io/file_resolver.h"

using namespace vobj;

namespace {

std::filesystem::path fusionScene() {
  return std::filesystem::path(VOBJ_TEST_SOURCE_DIR) / "sample_data/scenes/ct_pet_fusion.json";
}

// The fusion scene with its PET source and object alone (the CT is not needed here).
render::SceneSpec petOnly(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::stringstream ss;
  ss << in.rdbuf();
  render::SceneSpec spec = render::parseSceneSpec(ss.str(), file);
  std::erase_if(spec.sources, [](const render::SourceSpec& s) { return s.id != "pet"; });
  std::erase_if(spec.objects, [](const render::ObjectSpec& o) { return o.source != "pet"; });
  return spec;
}

}  // namespace

TEST(SceneIo, FusionScenePetIsInSuv) {
  const auto file = fusionScene();
  render::SceneSpec spec = petOnly(file);
  ASSERT_EQ(spec.sources.size(), 1u);
  ASSERT_EQ(spec.sources[0].units, render::SourceSpec::Units::Suv) << "the demo asks for SUV";
  VOBJ_REQUIRE_DIR(spec.sources[0].resolved);
  const render::LoadedScene l = render::buildScene(spec, file, scene_io::fileResolver());
  const Volume& suv = l.scene.sources[0]->volume();
  const Volume raw = io::loadOne(spec.sources[0].resolved);
  ASSERT_EQ(raw.metadata.valueUnit, "BQML");
  ASSERT_TRUE(raw.metadata.suvFactor.has_value()) << raw.metadata.suvReason;
  const double factor = *raw.metadata.suvFactor;
  ASSERT_EQ(suv.dims(), raw.dims());
  double maxSuv = 0.0;
  const glm::ivec3 n = raw.dims();
  for (int k = 0; k < n.z; k += 7)
    for (int j = 0; j < n.y; j += 5)
      for (int i = 0; i < n.x; i += 3) {
        EXPECT_NEAR(suv.value(i, j, k), raw.value(i, j, k) * factor, 1e-6 * (1.0 + raw.value(i, j, k) * factor));
        maxSuv = std::max(maxSuv, suv.value(i, j, k));
      }
  // The phantom's FDG uptake lies in the range a reader expects of SUV (liver 2.2, lesions 8,
  // bladder 30, plus 10 % noise), not in Bq/ml (thousands): the transfer function's SUV 3-9 ramp
  // applies.
  EXPECT_GT(maxSuv, 5.0);
  EXPECT_LT(maxSuv, 50.0);
  EXPECT_EQ(suv.metadata.valueUnit, "SUVbw");
}

TEST(SceneIo, CtAskedForSuvIsAnErrorAtItsUnits) {
  const auto file = fusionScene();
  render::SceneSpec spec = render::parseSceneSpec(R"({"version": 1,
      "sources": [{"id": "ct", "path": "../out/phantoms/ct", "units": "suv"}],
      "objects": [{"id": "ct", "source": "ct", "transfer": [[0, 1, 1, 1, 0], [400, 1, 1, 1, 0.5]]}]})",
                                                  file);
  VOBJ_REQUIRE_DIR(spec.sources[0].resolved);
  try {
    render::buildScene(spec, file, scene_io::fileResolver());
    FAIL() << "no error";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.context().jsonPointer, "/sources/0/units");
    EXPECT_EQ(e.context().path, file.string());
    EXPECT_NE(std::string(e.what()).find("no SUV factor (unit 'HU'"), std::string::npos) << e.what();
  }
}

// A scene showing 2 of the 20 time points of a 4D NIfTI file reads those 2 (by the reader's
// counter of time points read), each the voxels of its phase.
TEST(SceneIo, FourDimensionalFileLoadsOnlyTheShownTimePoints) {
  const auto dir = std::filesystem::temp_directory_path() / "vobj_scene_io_4d";
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::vector<Volume> phases;
  for (int t = 0; t < 20; ++t) phases.push_back(render::synth::makeCardiacPhase(t, 20, {24, 24, 16}, dvec3(1.0)));
  io::writeNifti(phases, dir / "cine.nii.gz");

  render::Scene s;
  std::vector<render::SourceSpec> specs;
  for (const int t : {4, 12}) {
    render::SourceSpec spec;
    spec.id = "phase" + std::to_string(t);
    spec.path = (dir / "cine.nii.gz").string();
    spec.timeIndex = t;
    specs.push_back(spec);
    auto src = render::synth::makeSource(spec.id, Volume({1, 1, 1}, VoxelType::Int16, dmat4(1.0)));
    s.sources.push_back(src);
    render::VObject o;
    o.id = spec.id;
    o.source = src;
    o.transfer = render::synth::rampTransfer(150.0f, 300.0f, glm::vec3(0.9f, 0.3f, 0.3f), 0.4f);
    s.objects.push_back(o);
  }
  render::saveScene(dir / "two_phases.json", s, specs);
  const std::uint64_t before = io::niftiTimePointsRead();
  const render::LoadedScene l = scene_io::loadScene(dir / "two_phases.json");
  EXPECT_EQ(io::niftiTimePointsRead(), before + 2) << "a scene showing 2 of 20 time points read more";
  ASSERT_EQ(l.scene.sources.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const Volume& v = l.scene.sources[i]->volume();
    const Volume& want = phases[i == 0 ? 4 : 12];
    EXPECT_EQ(v.metadata.timeIndex, want.metadata.timeIndex);
    ASSERT_EQ(v.dims(), want.dims());
    for (std::size_t n = 0; n < std::size_t(v.voxelCount()); n += 7)
      ASSERT_EQ(v.storedValue(n), want.storedValue(n)) << "phase " << want.metadata.timeIndex << " voxel " << n;
  }
  std::filesystem::remove_all(dir);
}

// A scene source's label_path naming a DICOM SEG: the labels are the SEG's frames placed on the
// source's voxels (a small CT written here, a SEG of two voxels on one slice and a box), and a
// SEG of another series is an error at the source's label_path.
TEST(SceneIo, DicomSegLabelPathIsMappedOntoTheSourcesGrid) {
  const auto dir = std::filesystem::temp_directory_path() / "vobj_test_scene_seg";
  std::filesystem::remove_all(dir);
  dmat4 m = scaling({0.7, 0.7, 2.0});
  m[3] = dvec4(-10, 5, -40, 1);
  Volume ct({8, 6, 5}, VoxelType::Int16, m);
  ct.metadata.modality = "CT";
  Volume labels({8, 6, 5}, VoxelType::UInt8, m);
  labels.voxels<std::uint8_t>()[labels.index(7, 5, 4)] = 9;
  labels.voxels<std::uint8_t>()[labels.index(6, 5, 4)] = 9;
  for (int k = 1; k <= 2; ++k)
    for (int i = 2; i <= 4; ++i) labels.voxels<std::uint8_t>()[labels.index(i, 1, k)] = 4;
  io::DicomSeriesParams p;
  p.uidSeed = "scene-seg-test";
  const auto files = io::writeDicomSeries(ct, dir / "ct", p);
  std::vector<io::DicomSegment> segments(2);
  segments[0].label = "Box";
  segments[1].label = "Pair";
  io::writeDicomSegFromLabels(labels, {4, 9}, segments, files, dir / "seg.dcm", "scene-seg-test/seg");
  const auto scene = dir / "scene.json";
  std::ofstream(scene) << R"({"version": 1, "sources": [{"id": "ct", "path": "ct", "label_path": "seg.dcm"}],
      "objects": [{"id": "ct", "source": "ct", "transfer": [[0, 1, 1, 1, 0], [1, 1, 1, 1, 0.5]],
                   "regions": [{"label": 2, "transfer": [[0, 1, 0, 0, 0], [1, 1, 0, 0, 1]]}]}]})";
  const render::LoadedScene l = scene_io::loadScene(scene);
  const Volume* got = l.scene.sources[0]->labels();
  ASSERT_NE(got, nullptr);
  ASSERT_EQ(got->dims(), ct.dims());
  for (std::int64_t i = 0; i < got->voxelCount(); ++i) {
    const int want = int(labels.storedValue(std::size_t(i)));
    EXPECT_EQ(int(got->storedValue(std::size_t(i))), want == 4 ? 1 : want == 9 ? 2 : 0) << "voxel " << i;
  }
  ASSERT_EQ(got->metadata.labelNames.size(), 2u);
  EXPECT_EQ(got->metadata.labelNames[1].name, "Pair");

  // The same SEG as the labels of another series (same grid, another SeriesInstanceUID).
  io::DicomSeriesParams q = p;
  q.seriesNumber = 7;
  io::writeDicomSeries(ct, dir / "other", q);
  std::ofstream(dir / "other.json")
      << R"({"version": 1, "sources": [{"id": "ct", "path": "other", "label_path": "seg.dcm"}],
      "objects": [{"id": "ct", "source": "ct", "transfer": [[0, 1, 1, 1, 0], [1, 1, 1, 1, 0.5]]}]})";
  try {
    scene_io::loadScene(dir / "other.json");
    FAIL() << "no error";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.context().jsonPointer, "/sources/0/label_path") << e.what();
    EXPECT_NE(std::string(e.what()).find("(0008,1115) ReferencedSeriesSequence"), std::string::npos)
        << e.what();
  }
}
