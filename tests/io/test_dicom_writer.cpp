// DICOM series writer: written files are read back with DCMTK and every tag and voxel checked
// against the Volume they came from; then, when the DICOM loader exists, through vobj::io::load.
#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcitem.h>
#include <dcmtk/dcmdata/dcmetinf.h>
#include <dcmtk/dcmdata/dcuid.h>
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "vobj/core/error.h"
#include "vobj/io/dicom_writer.h"
#if __has_include("vobj/io/load.h")
#include "vobj/io/dicom.h"
#include "vobj/io/load.h"
#define VOBJ_TEST_HAVE_LOAD 1
#endif

namespace fs = std::filesystem;
using namespace vobj;
using vobj::io::DicomSeriesParams;
using vobj::io::writeDicomSeries;

namespace {

fs::path tempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("vobj_test_dicom_writer_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

struct Dcm {
  DcmFileFormat file;
  explicit Dcm(const fs::path& p) { EXPECT_TRUE(file.loadFile(p.c_str()).good()) << p; }
  DcmDataset& ds() { return *file.getDataset(); }
  std::string str(const DcmTagKey& key, int index = -1) {
    OFString s;
    const OFCondition c =
        index < 0 ? ds().findAndGetOFStringArray(key, s) : ds().findAndGetOFString(key, s, unsigned(index));
    EXPECT_TRUE(c.good()) << "missing " << DcmTag(key).getTagName();
    return s.c_str();
  }
  double num(const DcmTagKey& key, int index = 0) {
    Float64 v = 0;
    EXPECT_TRUE(ds().findAndGetFloat64(key, v, unsigned(index)).good())
        << "missing " << DcmTag(key).getTagName();
    return v;
  }
  long integer(const DcmTagKey& key) {
    Uint16 v = 0;
    EXPECT_TRUE(ds().findAndGetUint16(key, v).good()) << "missing " << DcmTag(key).getTagName();
    return v;
  }
  bool has(const DcmTagKey& key) { return ds().tagExists(key); }
  // Pixel Data is OW: read the words and reinterpret as signed where PixelRepresentation says so.
  const Sint16* signedPixels() {
    const Uint16* w = nullptr;
    EXPECT_TRUE(ds().findAndGetUint16Array(DCM_PixelData, w).good());
    return reinterpret_cast<const Sint16*>(w);
  }
};

bool validUid(const std::string& uid) {
  static const std::regex re("^(0|[1-9][0-9]*)(\\.(0|[1-9][0-9]*))*$");
  return !uid.empty() && uid.size() <= 64 && std::regex_match(uid, re);
}

dmat4 obliqueCtAffine() {
  // Slightly rotated about the z axis and y axis, 0.8 x 0.8 x 2.5 mm, far from the origin.
  return translation({-200.5, -180.25, -600.0}) * rotation({0, 0, 1}, 10) * rotation({0, 1, 0}, 5) *
         scaling({0.8, 0.8, 2.5});
}

std::vector<char> bytesOf(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}

}  // namespace

TEST(DicomWriter, CtSeriesTagsGeometryAndPixels) {
  const fs::path dir = tempDir("ct");
  const dmat4 m = obliqueCtAffine();
  Volume v({24, 16, 5}, VoxelType::Int16, m);
  for (int k = 0; k < 5; ++k)
    for (int j = 0; j < 16; ++j)
      for (int i = 0; i < 24; ++i) v.setStoredValue(v.index(i, j, k), -1000 + 37 * i + 11 * j + 300 * k);
  v.metadata.seriesDescription = "ramp CT";
  DicomSeriesParams p;
  p.modality = "CT";
  p.uidSeed = "test-ct";
  p.windowCenter = 40;
  p.windowWidth = 400;
  p.seriesNumber = 3;
  const auto files = writeDicomSeries(v, dir, p);
  ASSERT_EQ(files.size(), 5u);

  std::set<std::string> sops;
  const dvec3 row = glm::normalize(dvec3(m[0])), col = glm::normalize(dvec3(m[1]));
  for (int k = 0; k < 5; ++k) {
    SCOPED_TRACE(k);
    Dcm f(files[k]);
    EXPECT_EQ(f.str(DCM_SOPClassUID), UID_CTImageStorage);
    OFString mediaSop;
    f.file.getMetaInfo()->findAndGetOFString(DCM_MediaStorageSOPInstanceUID, mediaSop);
    EXPECT_EQ(std::string(mediaSop.c_str()), f.str(DCM_SOPInstanceUID));
    EXPECT_EQ(f.str(DCM_Modality), "CT");
    EXPECT_EQ(f.str(DCM_SeriesDescription), "ramp CT");
    EXPECT_EQ(f.str(DCM_SeriesNumber), "3");
    EXPECT_EQ(f.str(DCM_InstanceNumber), std::to_string(k + 1));
    for (auto key :
         {DCM_StudyInstanceUID, DCM_SeriesInstanceUID, DCM_FrameOfReferenceUID, DCM_SOPInstanceUID})
      EXPECT_TRUE(validUid(f.str(key))) << f.str(key);
    sops.insert(f.str(DCM_SOPInstanceUID));
    for (auto key :
         {DCM_PatientName, DCM_PatientID, DCM_StudyDate, DCM_StudyTime, DCM_SeriesTime, DCM_AcquisitionTime})
      EXPECT_FALSE(f.str(key).empty());
    EXPECT_EQ(f.integer(DCM_Rows), 16);
    EXPECT_EQ(f.integer(DCM_Columns), 24);
    EXPECT_EQ(f.integer(DCM_BitsAllocated), 16);
    EXPECT_EQ(f.integer(DCM_BitsStored), 16);
    EXPECT_EQ(f.integer(DCM_HighBit), 15);
    EXPECT_EQ(f.integer(DCM_PixelRepresentation), 1);
    EXPECT_EQ(f.integer(DCM_SamplesPerPixel), 1);
    EXPECT_EQ(f.str(DCM_PhotometricInterpretation), "MONOCHROME2");
    EXPECT_DOUBLE_EQ(f.num(DCM_RescaleSlope), 1.0);
    EXPECT_DOUBLE_EQ(f.num(DCM_RescaleIntercept), 0.0);
    EXPECT_EQ(f.str(DCM_RescaleType), "HU");
    EXPECT_DOUBLE_EQ(f.num(DCM_WindowCenter), 40);
    EXPECT_DOUBLE_EQ(f.num(DCM_WindowWidth), 400);
    // Geometry: IPP = worldFromVoxel * (0, 0, k); IOP = first two columns; DS keeps ~1e-10 mm.
    const dvec3 ipp = v.worldPosition(dvec3(0, 0, k));
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(f.num(DCM_ImagePositionPatient, a), ipp[a], 1e-9);
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(f.num(DCM_ImageOrientationPatient, a), row[a], 1e-12);
    for (int a = 0; a < 3; ++a) EXPECT_NEAR(f.num(DCM_ImageOrientationPatient, a + 3), col[a], 1e-12);
    EXPECT_NEAR(f.num(DCM_PixelSpacing, 0), 0.8, 1e-12);
    EXPECT_NEAR(f.num(DCM_PixelSpacing, 1), 0.8, 1e-12);
    EXPECT_NEAR(f.num(DCM_SliceThickness), 2.5, 1e-12);
    EXPECT_NEAR(f.num(DCM_SpacingBetweenSlices), 2.5, 1e-12);
    // Pixels: row-major, row j, column i.
    const Sint16* px = f.signedPixels();
    ASSERT_NE(px, nullptr);
    for (int j = 0; j < 16; ++j)
      for (int i = 0; i < 24; ++i)
        ASSERT_EQ(px[i + 24 * j], -1000 + 37 * i + 11 * j + 300 * k) << i << "," << j;
  }
  EXPECT_EQ(sops.size(), 5u);
}

TEST(DicomWriter, UnsignedStorageKeepsRescale) {
  const fs::path dir = tempDir("u16");
  Volume v({4, 3, 2}, VoxelType::UInt16, dmat4(1.0));
  for (std::size_t i = 0; i < 24; ++i) v.setStoredValue(i, 1000.0 + double(i));
  v.rescaleIntercept = -1024;
  const auto files = writeDicomSeries(v, dir, {});
  Dcm f(files[1]);
  EXPECT_EQ(f.integer(DCM_PixelRepresentation), 0);
  EXPECT_DOUBLE_EQ(f.num(DCM_RescaleIntercept), -1024);
  const Uint16* px = nullptr;
  ASSERT_TRUE(f.ds().findAndGetUint16Array(DCM_PixelData, px).good());
  EXPECT_EQ(px[5], 1000 + 12 + 5);
}

TEST(DicomWriter, PetSeriesQuantisedPerSliceWithRadiopharmaceutical) {
  const fs::path dir = tempDir("pet");
  Volume v({8, 8, 4}, VoxelType::Float32, scaling({4, 4, 4}));
  auto vals = v.voxels<float>();
  // Slice k spans 0 .. 1000 * 10^k Bq/ml: each slice needs its own slope.
  for (int k = 0; k < 4; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i)
        vals[v.index(i, j, k)] = float(std::pow(10.0, k) * 1000.0 * (i + 8 * j) / 63.0 + 0.3);
  DicomSeriesParams p;
  p.modality = "PT";
  p.uidSeed = "test-pet";
  p.patientWeightKg = 72.5;
  p.seriesTime = "081500";
  p.pet = vobj::io::DicomPetParams{};
  p.pet->injectedDoseBq = 350e6;
  p.pet->injectionTime = "071500";
  const auto files = writeDicomSeries(v, dir, p);
  ASSERT_EQ(files.size(), 4u);
  std::set<double> slopes;
  for (int k = 0; k < 4; ++k) {
    Dcm f(files[k]);
    EXPECT_EQ(f.str(DCM_SOPClassUID), UID_PositronEmissionTomographyImageStorage);
    EXPECT_EQ(f.str(DCM_Modality), "PT");
    EXPECT_EQ(f.str(DCM_Units), "BQML");
    EXPECT_EQ(f.str(DCM_DecayCorrection), "START");
    EXPECT_EQ(f.str(DCM_CorrectedImage), "DECY\\ATTN\\SCAT\\DTIM\\RAN\\NORM");
    EXPECT_DOUBLE_EQ(f.num(DCM_PatientWeight), 72.5);
    EXPECT_EQ(f.str(DCM_SeriesTime), "081500");
    EXPECT_EQ(f.integer(DCM_ImageIndex), k + 1);
    EXPECT_EQ(f.integer(DCM_NumberOfSlices), 4);
    DcmItem* radio = nullptr;
    ASSERT_TRUE(f.ds().findAndGetSequenceItem(DCM_RadiopharmaceuticalInformationSequence, radio, 0).good());
    OFString s;
    radio->findAndGetOFString(DCM_RadiopharmaceuticalStartTime, s);
    EXPECT_EQ(std::string(s.c_str()), "071500");
    Float64 dose = 0, half = 0;
    radio->findAndGetFloat64(DCM_RadionuclideTotalDose, dose);
    radio->findAndGetFloat64(DCM_RadionuclideHalfLife, half);
    EXPECT_DOUBLE_EQ(dose, 350e6);
    EXPECT_DOUBLE_EQ(half, 6586.2);
    const double slope = f.num(DCM_RescaleSlope);
    slopes.insert(slope);
    EXPECT_DOUBLE_EQ(f.num(DCM_RescaleIntercept), 0.0);
    const Sint16* px = f.signedPixels();
    ASSERT_NE(px, nullptr);
    int maxStored = 0;
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i) {
        const double want = vals[v.index(i, j, k)];
        EXPECT_NEAR(px[i + 8 * j] * slope, want, 0.5 * slope + 1e-6 * want);
        maxStored = std::max(maxStored, int(px[i + 8 * j]));
      }
    // The slope uses the int16 range: the hottest voxel is stored near 32767.
    EXPECT_GT(maxStored, 32000);
  }
  EXPECT_EQ(slopes.size(), 4u);
}

TEST(DicomWriter, CardiacPhasesCarryTemporalTags) {
  const fs::path dir = tempDir("cardiac");
  std::vector<Volume> phases;
  const int n = 10;
  for (int t = 0; t < n; ++t) {
    Volume v({6, 5, 3}, VoxelType::Int16, scaling({1, 1, 2}));
    for (std::size_t i = 0; i < 90; ++i) v.setStoredValue(i, 10 * t + double(i % 7));
    v.metadata.timeValueMs = 100.0 * t;
    phases.push_back(std::move(v));
  }
  DicomSeriesParams p;
  p.uidSeed = "test-cardiac";
  p.cardiac = vobj::io::DicomCardiacParams{60};
  const auto files = writeDicomSeries(phases, dir, p);
  ASSERT_EQ(files.size(), std::size_t(3 * n));
  std::set<std::string> series, instances;
  for (std::size_t f = 0; f < files.size(); ++f) {
    Dcm d(files[f]);
    const int t = int(f) / 3, k = int(f) % 3;
    EXPECT_EQ(d.str(DCM_InstanceNumber), std::to_string(f + 1));
    EXPECT_DOUBLE_EQ(d.num(DCM_TriggerTime), 100.0 * t);
    Float32 percent = -1;
    EXPECT_TRUE(d.ds().findAndGetFloat32(DCM_NominalPercentageOfCardiacPhase, percent).good());
    EXPECT_FLOAT_EQ(percent, 10.0f * t);
    EXPECT_EQ(d.str(DCM_CardiacNumberOfImages), std::to_string(n));
    EXPECT_EQ(d.str(DCM_TemporalPositionIdentifier), std::to_string(t + 1));
    EXPECT_EQ(d.str(DCM_NumberOfTemporalPositions), std::to_string(n));
    EXPECT_EQ(d.str(DCM_HeartRate), "60");
    EXPECT_NEAR(d.num(DCM_ImagePositionPatient, 2), 2.0 * k, 1e-12);
    series.insert(d.str(DCM_SeriesInstanceUID));
    instances.insert(d.str(DCM_SOPInstanceUID));
    const Sint16* px = d.signedPixels();
    ASSERT_NE(px, nullptr);
    EXPECT_EQ(px[0], 10 * t + (30 * k) % 7);
  }
  EXPECT_EQ(series.size(), 1u);
  EXPECT_EQ(instances.size(), files.size());
}

TEST(DicomWriter, DeterministicUidsAndBytes) {
  const fs::path a = tempDir("det_a"), b = tempDir("det_b");
  Volume v({5, 4, 3}, VoxelType::Int16, obliqueCtAffine());
  DicomSeriesParams p;
  p.uidSeed = "same-seed";
  const auto fa = writeDicomSeries(v, a, p);
  const auto fb = writeDicomSeries(v, b, p);
  for (std::size_t i = 0; i < fa.size(); ++i) EXPECT_EQ(bytesOf(fa[i]), bytesOf(fb[i])) << fa[i];
  // Same seed, another series number: same study and frame of reference, new series.
  DicomSeriesParams q = p;
  q.seriesNumber = 2;
  q.modality = "MR";
  const fs::path c = tempDir("det_c");
  const auto fc = writeDicomSeries(v, c, q);
  Dcm x(fa[0]), y(fc[0]);
  EXPECT_EQ(x.str(DCM_StudyInstanceUID), y.str(DCM_StudyInstanceUID));
  EXPECT_EQ(x.str(DCM_FrameOfReferenceUID), y.str(DCM_FrameOfReferenceUID));
  EXPECT_NE(x.str(DCM_SeriesInstanceUID), y.str(DCM_SeriesInstanceUID));
  EXPECT_NE(x.str(DCM_SOPInstanceUID), y.str(DCM_SOPInstanceUID));
  EXPECT_EQ(y.str(DCM_SOPClassUID), UID_MRImageStorage);
  EXPECT_EQ(y.str(DCM_ScanningSequence), "GR");
  // deterministicUid: valid, stable, and different keys give different UIDs.
  EXPECT_EQ(vobj::io::deterministicUid("k"), vobj::io::deterministicUid("k"));
  EXPECT_NE(vobj::io::deterministicUid("k"), vobj::io::deterministicUid("l"));
  EXPECT_TRUE(validUid(vobj::io::deterministicUid("k")));
}

TEST(DicomWriter, BadArguments) {
  const fs::path dir = tempDir("bad");
  Volume v({2, 2, 2}, VoxelType::Int16, dmat4(1.0));
  DicomSeriesParams p;
  p.modality = "US";
  EXPECT_THROW(writeDicomSeries(v, dir, p), ArgumentError);
  EXPECT_THROW(writeDicomSeries(std::span<const Volume>(), dir, {}), ArgumentError);
  std::ofstream(dir / "file") << "x";
  EXPECT_THROW(writeDicomSeries(v, dir / "file" / "sub", {}), IoError);
}

#ifdef VOBJ_TEST_HAVE_LOAD
// Read back through the project's own DICOM loader once it handles folders.
TEST(DicomWriter, ReadBackThroughLoad) {
  const fs::path dir = tempDir("load");
  const dmat4 m = obliqueCtAffine();
  Volume v({12, 10, 6}, VoxelType::Int16, m);
  for (std::size_t i = 0; i < std::size_t(v.voxelCount()); ++i)
    v.setStoredValue(i, double(i % 97) * 13 - 500);
  DicomSeriesParams p;
  p.uidSeed = "test-load";
  writeDicomSeries(v, dir, p);
  std::vector<Volume> loaded;
  try {
    loaded = vobj::io::load(dir);
  } catch (const IoError& e) {
    if (std::string(e.what()).find("not implemented") != std::string::npos)
      GTEST_SKIP() << "DICOM loader not there yet";
    throw;
  }
  ASSERT_EQ(loaded.size(), 1u);
  const Volume& r = loaded[0];
  ASSERT_EQ(r.dims(), v.dims());
  for (int c = 0; c < 4; ++c)
    for (int row = 0; row < 3; ++row) EXPECT_NEAR(r.worldFromVoxel()[c][row], m[c][row], 1e-6);
  for (int k = 0; k < 6; ++k)
    for (int j = 0; j < 10; ++j)
      for (int i = 0; i < 12; ++i) ASSERT_EQ(r.value(i, j, k), v.value(i, j, k));
  EXPECT_EQ(r.metadata.modality, "CT");
}

// loadPlan tells its caller after each decoded file and stops when told: the viewer's Cancel
// within a series. With one thread the files are decoded in order, so a stop after the third
// decodes no fourth.
TEST(DicomLoadPlan, ReportsEachFileAndStopsWhenTold) {
  const fs::path dir = tempDir("progress");
  Volume v({6, 5, 8}, VoxelType::Int16, scaling({1, 1, 2}));
  for (std::size_t i = 0; i < std::size_t(v.voxelCount()); ++i) v.setStoredValue(i, double(i % 31) - 10);
  DicomSeriesParams p;
  p.uidSeed = "test-progress";
  writeDicomSeries(v, dir, p);
  io::DicomScan scan = io::scanDicom({dir});
  const auto series = io::groupDicom(scan);
  ASSERT_EQ(series.size(), 1u);
  const io::DicomVolumePlan& plan = series[0].volumes.front();
  std::vector<int> told;
  const Volume all = io::loadPlan(scan, plan, 2, [&](int done, int total) {
    EXPECT_EQ(total, 8);
    told.push_back(done);  // one call at a time: no lock needed here
    return true;
  });
  EXPECT_EQ(told, (std::vector<int>{1, 2, 3, 4, 5, 6, 7, 8}));
  for (int k = 0; k < 8; ++k)
    for (int j = 0; j < 5; ++j)
      for (int i = 0; i < 6; ++i) ASSERT_EQ(all.value(i, j, k), v.value(i, j, k));
  int calls = 0;
  try {
    (void)io::loadPlan(scan, plan, 1, [&](int done, int) {
      ++calls;
      return done < 3;
    });
    ADD_FAILURE() << "not cancelled";
  } catch (const io::LoadCancelled& e) {
    EXPECT_STREQ(e.kind(), "cancelled");
  }
  EXPECT_EQ(calls, 3);
}
#endif
