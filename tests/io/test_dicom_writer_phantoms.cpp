// The generated phantoms (sample_data/out/phantoms, written by vobj-phantoms through the DICOM
// writer) hold what sample_data/README.md promises: HU of the regions, SUV of the PET organs and
// lesions, the shared Frame of Reference, and a beating left ventricle with EF about 60 %.
// Skips when the phantoms have not been generated (run sample_data/prepare BUILD/bin).
#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcitem.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <map>
#include <string>
#include <vector>

#include "test_data.h"
#include "vobj/io/load.h"
#include "vobj/io/nifti.h"

namespace fs = std::filesystem;
using namespace vobj;

namespace {

// Data folders: tests/support/test_data.h (environment, else the folders CMake configured).
inline fs::path sampleDir(const std::string& sub) { return vobj::test::sampleData(sub); }
inline fs::path sharedDir(const std::string& sub) { return vobj::test::sharedData(sub); }

struct Slice {
  std::vector<double> values;  // physical values, row-major
  int rows = 0, cols = 0;
  dvec3 ipp{0.0};
  double spacing[2] = {0, 0};
  std::map<std::string, std::string> tags;
};

std::string getStr(DcmItem& ds, const DcmTagKey& key) {
  OFString s;
  ds.findAndGetOFStringArray(key, s);
  return s.c_str();
}

std::vector<Slice> readSeries(const fs::path& dir) {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".dcm") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::vector<Slice> out;
  for (const auto& f : files) {
    DcmFileFormat ff;
    EXPECT_TRUE(ff.loadFile(f.c_str()).good()) << f;
    DcmDataset& ds = *ff.getDataset();
    Slice s;
    Uint16 r = 0, c = 0, rep = 0;
    ds.findAndGetUint16(DCM_Rows, r);
    ds.findAndGetUint16(DCM_Columns, c);
    ds.findAndGetUint16(DCM_PixelRepresentation, rep);
    s.rows = r;
    s.cols = c;
    Float64 slope = 1, inter = 0;
    ds.findAndGetFloat64(DCM_RescaleSlope, slope);
    ds.findAndGetFloat64(DCM_RescaleIntercept, inter);
    for (int a = 0; a < 3; ++a) ds.findAndGetFloat64(DCM_ImagePositionPatient, s.ipp[a], a);
    ds.findAndGetFloat64(DCM_PixelSpacing, s.spacing[0], 0);
    ds.findAndGetFloat64(DCM_PixelSpacing, s.spacing[1], 1);
    const Uint16* w = nullptr;
    EXPECT_TRUE(ds.findAndGetUint16Array(DCM_PixelData, w).good());
    s.values.resize(std::size_t(r) * c);
    for (std::size_t i = 0; i < s.values.size(); ++i)
      s.values[i] = (rep ? double(Sint16(w[i])) : double(w[i])) * slope + inter;
    for (auto [name, key] :
         std::initializer_list<std::pair<const char*, DcmTagKey>>{{"Study", DCM_StudyInstanceUID},
                                                                  {"FoR", DCM_FrameOfReferenceUID},
                                                                  {"Series", DCM_SeriesInstanceUID},
                                                                  {"Description", DCM_SeriesDescription},
                                                                  {"Trigger", DCM_TriggerTime},
                                                                  {"Units", DCM_Units},
                                                                  {"Weight", DCM_PatientWeight}})
      s.tags[name] = getStr(ds, key);
    DcmItem* radio = nullptr;
    if (ds.findAndGetSequenceItem(DCM_RadiopharmaceuticalInformationSequence, radio, 0).good()) {
      s.tags["Dose"] = getStr(*radio, DCM_RadionuclideTotalDose);
      s.tags["HalfLife"] = getStr(*radio, DCM_RadionuclideHalfLife);
      s.tags["Start"] = getStr(*radio, DCM_RadiopharmaceuticalStartTime);
      s.tags["SeriesTime"] = getStr(ds, DCM_SeriesTime);
    }
    out.push_back(std::move(s));
  }
  return out;
}

// Mean physical value in a sphere of radius r (mm) around world point c, from a single-frame
// axial series (identity orientation, as the phantoms are written).
double meanAround(const std::vector<Slice>& s, const dvec3& c, double r) {
  double sum = 0;
  int n = 0;
  for (const Slice& sl : s) {
    if (std::abs(sl.ipp.z - c.z) > r) continue;
    for (int j = 0; j < sl.rows; ++j)
      for (int i = 0; i < sl.cols; ++i) {
        const dvec3 p = sl.ipp + dvec3(i * sl.spacing[1], j * sl.spacing[0], 0);
        if (glm::length(p - c) <= r) {
          sum += sl.values[std::size_t(j) * sl.cols + i];
          ++n;
        }
      }
  }
  EXPECT_GT(n, 0) << "no voxel near " << c.x << "," << c.y << "," << c.z;
  return n ? sum / n : NAN;
}

fs::path phantoms() {
  return sampleDir("phantoms");
}

}  // namespace

// World points below are the model's organ centres (sample_data/phantoms.cpp, world z = local - 300).
TEST(Phantoms, CtRegionsHaveTheirHounsfieldUnits) {
  VOBJ_REQUIRE_DIR(phantoms() / "ct");
  const auto ct = readSeries(phantoms() / "ct");
  ASSERT_EQ(ct.size(), 110u);
  EXPECT_EQ(ct[0].rows, 512);
  EXPECT_EQ(ct[0].tags.at("Description"), "Phantom CT torso, contrast");
  EXPECT_NEAR(meanAround(ct, {0, -180, -100}, 6), -1000, 10);  // air in front of the body
  EXPECT_NEAR(meanAround(ct, {-78, 8, -32}, 10), -850, 25);    // right lung
  EXPECT_NEAR(meanAround(ct, {-62, 2, -128}, 10), 105, 10);    // liver
  EXPECT_NEAR(meanAround(ct, {86, 60, -165}, 3), 170, 10);     // left kidney cortex
  EXPECT_NEAR(meanAround(ct, {66, 60, -165}, 3), 15, 10);      // left renal pelvis
  EXPECT_NEAR(meanAround(ct, {18, 45, -100}, 5), 320, 10);     // descending aorta
  EXPECT_NEAR(meanAround(ct, {0, 72, -288}, 6), 260, 15);      // vertebral body, cancellous
  EXPECT_NEAR(meanAround(ct, {0, -25, -272}, 10), 8, 10);      // bladder
  EXPECT_NEAR(meanAround(ct, {-85, -5, -18}, 4), 35, 15);      // lung nodule
}

TEST(Phantoms, LabelsMatchTheCtGrid) {
  const fs::path path = phantoms() / "ct_labels.nii.gz";
  VOBJ_REQUIRE_DIR(path);
  const auto labels = io::readNifti(path);
  ASSERT_EQ(labels.size(), 1u);
  const Volume& l = labels[0];
  EXPECT_EQ(l.dims(), glm::ivec3(512, 512, 110));
  EXPECT_EQ(l.type(), VoxelType::UInt8);
  auto at = [&](const dvec3& w) {
    const dvec3 ijk = transformPoint(l.voxelFromWorld(), w);
    return int(l.value(int(std::lround(ijk.x)), int(std::lround(ijk.y)), int(std::lround(ijk.z))));
  };
  EXPECT_EQ(at({0, -180, -100}), 0);
  EXPECT_EQ(at({-78, 8, -32}), 2);
  EXPECT_EQ(at({-62, 2, -128}), 4);
  EXPECT_EQ(at({66, 60, -165}), 5);
  EXPECT_EQ(at({18, 45, -100}), 6);
  EXPECT_EQ(at({0, 72, -288}), 7);
  EXPECT_EQ(at({35, -30, -82}), 3);  // left ventricle centre
  int maxLabel = 0;
  for (auto v : l.voxels<std::uint8_t>()) maxLabel = std::max<int>(maxLabel, v);
  EXPECT_EQ(maxLabel, 7);
}

TEST(Phantoms, PetSuvAndRadiopharmaceutical) {
  VOBJ_REQUIRE_DIR(phantoms() / "pet");
  const auto pet = readSeries(phantoms() / "pet");
  const auto ct = readSeries(phantoms() / "ct");
  ASSERT_FALSE(pet.empty());
  EXPECT_EQ(pet[0].rows, 128);
  EXPECT_EQ(pet[0].tags.at("Units"), "BQML");
  EXPECT_EQ(pet[0].tags.at("FoR"), ct[0].tags.at("FoR"));
  EXPECT_EQ(pet[0].tags.at("Study"), ct[0].tags.at("Study"));
  EXPECT_NE(pet[0].tags.at("Series"), ct[0].tags.at("Series"));
  // Body-weight SUV by hand: 370 MBq at 07:00:00, series 08:00:00, F-18 6586.2 s, 75 kg.
  ASSERT_EQ(pet[0].tags.at("Start"), "070000");
  ASSERT_EQ(pet[0].tags.at("SeriesTime"), "080000");
  const double dose = std::stod(pet[0].tags.at("Dose")), half = std::stod(pet[0].tags.at("HalfLife"));
  const double weightG = std::stod(pet[0].tags.at("Weight")) * 1000;
  const double bqmlPerSuv = dose * std::exp2(-3600.0 / half) / weightG;
  EXPECT_NEAR(bqmlPerSuv, 3377.5, 0.5);
  auto suv = [&](const dvec3& c, double r) { return meanAround(pet, c, r) / bqmlPerSuv; };
  EXPECT_NEAR(suv({30, -20, -215}, 8), 1.0, 0.2);  // abdominal soft tissue background
  EXPECT_NEAR(suv({-62, 2, -128}, 16), 2.2, 0.3);  // liver
  EXPECT_GT(suv({0, -25, -272}, 10), 20);          // bladder
  EXPECT_GT(suv({66, 60, -165}, 8), 4);            // kidney
  EXPECT_LT(suv({-78, 8, -32}, 12), 0.6);          // lung
  // Hot lung lesion: peak SUV in the 8 - 15 band (partial volume lowers the 4 mm voxel mean).
  double peak = 0;
  for (const Slice& s : pet) {
    if (std::abs(s.ipp.z + 18) > 8) continue;
    for (int j = 0; j < s.rows; ++j)
      for (int i = 0; i < s.cols; ++i) {
        const dvec3 p = s.ipp + dvec3(i * s.spacing[1], j * s.spacing[0], 0);
        if (glm::length(p - dvec3(-85, -5, -18)) < 8)
          peak = std::max(peak, s.values[std::size_t(j) * s.cols + i]);
      }
  }
  EXPECT_GT(peak / bqmlPerSuv, 8);
  EXPECT_LT(peak / bqmlPerSuv, 16);
}

TEST(Phantoms, CardiacLeftVentricleBeatsWithEjectionFraction60) {
  VOBJ_REQUIRE_DIR(phantoms() / "cardiac");
  const auto all = readSeries(phantoms() / "cardiac");
  ASSERT_EQ(all.size(), 480u);  // 10 phases x 48 slices, phase-major
  std::vector<double> volumesMl(10, 0);
  for (int t = 0; t < 10; ++t) {
    EXPECT_DOUBLE_EQ(std::stod(all[std::size_t(t) * 48].tags.at("Trigger")), 100.0 * t);
    for (int k = 0; k < 48; ++k) {
      const Slice& s = all[std::size_t(t) * 48 + k];
      EXPECT_EQ(s.tags.at("Series"), all[0].tags.at("Series"));
      // Cavity voxels: LV blood (360 HU) above 310 HU inside the end-diastolic outer LV surface
      // (centre (35, -30, -82), axis (0.55, -0.45, -0.70), semi-axes 34 / 60 mm; README), the
      // other chambers hold 250 HU, and the ascending aorta (320 HU, x = 18, y = -20) is cut out.
      const dvec3 c(35, -30, -82), u = glm::normalize(dvec3(0.55, -0.45, -0.70));
      for (int j = 0; j < s.rows; ++j)
        for (int i = 0; i < s.cols; ++i) {
          const dvec3 p = s.ipp + dvec3(i * s.spacing[1], j * s.spacing[0], 0);
          const dvec3 d = p - c;
          const double a = glm::dot(d, u), r2 = glm::dot(d, d) - a * a;
          if (r2 / (34.0 * 34.0) + a * a / (60.0 * 60.0) > 1.05) continue;
          if (glm::length(glm::dvec2(p.x - 18, p.y + 20)) < 15 && p.z > -60) continue;
          if (s.values[std::size_t(j) * s.cols + i] > 310)
            volumesMl[t] += s.spacing[0] * s.spacing[1] * 2.0 / 1000.0;
        }
    }
  }
  const double edv = *std::max_element(volumesMl.begin(), volumesMl.end());
  const double esv = *std::min_element(volumesMl.begin(), volumesMl.end());
  EXPECT_EQ(std::max_element(volumesMl.begin(), volumesMl.end()) - volumesMl.begin(), 0);  // ED at trigger 0
  EXPECT_EQ(std::min_element(volumesMl.begin(), volumesMl.end()) - volumesMl.begin(), 5);  // ES mid-cycle
  EXPECT_NEAR((edv - esv) / edv, 0.60, 0.05);
  EXPECT_NEAR(edv, 139, 20);
  // Sinusoidal: phases t and 10 - t hold the same volume.
  for (int t = 1; t < 5; ++t) EXPECT_NEAR(volumesMl[t], volumesMl[10 - t], 0.03 * edv);
}

TEST(Phantoms, CardiacLoadsAsTenTimePointsWithTriggerTimes) {
  VOBJ_REQUIRE_DIR(phantoms() / "cardiac");
  // The writer orders phases by TemporalPositionIdentifier; the time value is still the trigger time.
  const auto v = vobj::io::load(phantoms() / "cardiac");
  ASSERT_EQ(v.size(), 10u);
  for (int t = 0; t < 10; ++t) {
    const auto& m = v[std::size_t(t)].metadata;
    EXPECT_EQ(m.timeIndex, t);
    EXPECT_EQ(m.timeCount, 10);
    ASSERT_TRUE(m.timeValueMs.has_value()) << "phase " << t;
    EXPECT_DOUBLE_EQ(*m.timeValueMs, 100.0 * t);
    EXPECT_EQ(v[std::size_t(t)].dims(), glm::ivec3(256, 256, 48));
  }
}
