// DICOM loading on the real public studies of ../shared/data (skipped when absent).
#include <gtest/gtest.h>

#include <cmath>
#include <iterator>
#include <fstream>
#include <cstring>
#include <cstdio>
#include <set>
#include <vector>
#include <sstream>

#include "test_data.h"
#include "volume_checks.h"
#include "vobj/core/error.h"
#include "vobj/io/dicom.h"
#include "vobj/io/load.h"

using namespace vobj;
using vobj::test::hasWarning;
using vobj::test::sharedData;

namespace {


// Runs a python3 + pydicom snippet and returns its stdout ("" when python or pydicom is missing).
std::string python(const std::string& code) {
  const std::string cmd = "/usr/bin/python3 -c '" + code + "' 2>/dev/null";
  FILE* p = popen(cmd.c_str(), "r");
  if (!p) return "";
  std::string out;
  char buf[4096];
  while (std::size_t n = fread(buf, 1, sizeof buf, p)) out.append(buf, n);
  pclose(p);
  return out;
}

// pydicom's view of a single-series folder: first and last ImagePositionPatient along the normal,
// the row/column directions and PixelSpacing, as 15 numbers.
std::vector<double> pydicomGeometry(const std::filesystem::path& dir) {
  const std::string code =
      "import pydicom,glob,numpy as np\n"
      "ds=[pydicom.dcmread(f,stop_before_pixels=True) for f in sorted(glob.glob(\"" +
      dir.string() +
      "/*\"))]\n"
      "o=np.array(ds[0].ImageOrientationPatient,float); n=np.cross(o[:3],o[3:])\n"
      "ds.sort(key=lambda d: float(np.dot(np.array(d.ImagePositionPatient,float),n)))\n"
      "v=list(map(float,ds[0].ImagePositionPatient))+list(map(float,ds[-1].ImagePositionPatient))+list(o)+list(map(float,ds[0].PixelSpacing))+[len(ds)]\n"
      "print(\" \".join(repr(x) for x in v))\n";
  std::istringstream in(python(code));
  std::vector<double> v;
  double x;
  while (in >> x) v.push_back(x);
  return v;
}

void expectNear(const dvec3& a, const dvec3& b, double tol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

// Geometry of a plan against pydicom: first slice at index (0,0,0), last at (0,0,nz-1), axes along
// ImageOrientationPatient scaled by PixelSpacing.
void checkAgainstPydicom(const std::filesystem::path& dir, const io::DicomVolumePlan& plan) {
  const auto g = pydicomGeometry(dir);
  if (g.size() != 15) GTEST_SKIP() << "python3 with pydicom and numpy not available";
  const dmat4& m = plan.worldFromVoxel;
  expectNear(transformPoint(m, dvec3(0, 0, 0)), dvec3(g[0], g[1], g[2]), 1e-3);
  expectNear(transformPoint(m, dvec3(0, 0, plan.dims.z - 1)), dvec3(g[3], g[4], g[5]), 1e-3);
  expectNear(transformVector(m, dvec3(1, 0, 0)), dvec3(g[6], g[7], g[8]) * g[13], 1e-6);
  expectNear(transformVector(m, dvec3(0, 1, 0)), dvec3(g[9], g[10], g[11]) * g[12], 1e-6);
}

}  // namespace

TEST(DicomTransferSyntaxes, NineFilesDecodeToIdenticalPixels) {
  const auto dir = sharedData("transfer-syntaxes");
  VOBJ_REQUIRE_DIR(dir);
  std::vector<Volume> vols;
  std::vector<std::string> syntaxes;
  for (int i = 1; i <= 9; ++i) {
    const auto file = dir / (std::to_string(i) + ".dcm");
    syntaxes.push_back(io::readDicomHeader(file).transferSyntaxUid);
    auto v = io::load(file);
    ASSERT_EQ(v.size(), 1u) << file;
    vols.push_back(std::move(v.front()));
  }
  // Seven distinct UIDs (JPEG lossless SV1 and JPEG-LS lossless twice each, encoded differently):
  // every decoder is exercised.
  EXPECT_EQ(std::set<std::string>(syntaxes.begin(), syntaxes.end()).size(), 7u);
  const Volume& ref = vols.front();
  EXPECT_EQ(ref.dims(), glm::ivec3(64, 64, 35));  // a mosaic of 35 tiles in 384x384
  for (std::size_t i = 1; i < vols.size(); ++i) {
    SCOPED_TRACE(syntaxes[i]);
    ASSERT_EQ(vols[i].dims(), ref.dims());
    std::size_t differ = 0;
    for (std::size_t p = 0; p < std::size_t(ref.voxelCount()); ++p)
      if (vols[i].storedValue(p) * vols[i].rescaleSlope + vols[i].rescaleIntercept !=
          ref.storedValue(p) * ref.rescaleSlope + ref.rescaleIntercept)
        ++differ;
    EXPECT_EQ(differ, 0u);
    EXPECT_EQ(vols[i].worldFromVoxel(), ref.worldFromVoxel());
  }
  const auto [lo, hi] = ref.valueRange();
  EXPECT_LT(lo, hi);  // not a blank image
}

namespace {
// The file's bytes with the first explicit-VR little-endian element (group, element) of VR `vr`
// given a new value of the same length (the corruptions found by fuzzing the loaders).
std::string patched(const std::string& bytes, std::uint16_t group, std::uint16_t element, const char* vr,
                    const std::string& value) {
  std::string key;
  for (const std::uint16_t v : {group, element}) key.append(reinterpret_cast<const char*>(&v), 2);
  key += vr;
  const std::size_t at = bytes.find(key, 132);
  if (at == std::string::npos) return "";
  std::uint16_t len = 0;
  std::memcpy(&len, bytes.data() + at + 6, 2);
  if (len != value.size()) return "";
  std::string out = bytes;
  out.replace(at + 8, len, value);
  return out;
}
std::string us(std::uint16_t v) { return std::string(reinterpret_cast<const char*>(&v), 2); }
}  // namespace

// Compressed streams whose own image size or component count disagrees with Rows, Columns or
// SamplesPerPixel are typed errors naming the file and the tag, for every codec (JPEG lossless,
// JPEG-LS, JPEG 2000: their stream headers; RLE: its segments' decoded length). Before, Columns 2
// made GDCM's JPEG 2000 decoder write past its buffer, an RGB photometric made it abort, a doubled
// Columns gave a JPEG lossless image whose right half was zero, and RLE with Columns one too small
// a sheared image, all without a word.
TEST(DicomTransferSyntaxes, StreamsThatDisagreeWithTheHeaderAreTypedErrors) {
  const auto dir = sharedData("transfer-syntaxes");
  VOBJ_REQUIRE_DIR(dir);
  const auto out = std::filesystem::temp_directory_path() / "vobj_test_stream_headers";
  std::filesystem::create_directories(out);
  int compressed = 0;
  for (int i = 1; i <= 9; ++i) {
    const auto file = dir / (std::to_string(i) + ".dcm");
    const io::DicomFile h = io::readDicomHeader(file);
    const std::string& ts = h.transferSyntaxUid;
    const bool compressedTs = ts.rfind("1.2.840.10008.1.2.4.", 0) == 0 || ts == "1.2.840.10008.1.2.5";
    if (!compressedTs) continue;
    ++compressed;
    std::ifstream in(file, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), {});
    struct Variant {
      std::string name, bytes, tag;  // tag: the expected one, or its first 10 characters
    };
    std::string rgb = patched(bytes, 0x0028, 0x0002, "US", us(3));
    rgb = patched(rgb, 0x0028, 0x0004, "CS", "RGB" + std::string(h.photometric.size() + (h.photometric.size() % 2) - 3, ' '));
    const Variant variants[] = {
        {"columns2", patched(bytes, 0x0028, 0x0011, "US", us(2)), "(0028,0011) Columns"},
        {"columns_doubled", patched(bytes, 0x0028, 0x0011, "US", us(std::uint16_t(2 * h.columns))), "(0028,0011) Columns"},
        {"rows_minus_one", patched(bytes, 0x0028, 0x0010, "US", us(std::uint16_t(h.rows - 1))), "(0028,001"},  // RLE: Rows or Columns
        {"rgb_three_samples", rgb, "(0028,0002) SamplesPerPixel"},
    };
    std::vector<Variant> all(std::begin(variants), std::end(variants));
    if (ts.rfind("1.2.840.10008.1.2.4.9", 0) == 0) {
      // 12-bit samples under BitsAllocated 8 cannot be the header's values (GDCM's decoder, used
      // before OpenJPEG, wrote 16-bit samples into a buffer sized for 8).
      std::string eight = patched(bytes, 0x0028, 0x0100, "US", us(8));
      eight = patched(eight, 0x0028, 0x0101, "US", us(8));
      eight = patched(eight, 0x0028, 0x0102, "US", us(7));
      all.push_back({"bits_allocated_8", eight, "(0028,0100) BitsAllocated"});
    }
    for (const Variant& v : all) {
      SCOPED_TRACE(ts + " " + v.name);
      ASSERT_FALSE(v.bytes.empty()) << "element to patch not found";
      const auto bad = out / (std::to_string(i) + "_" + v.name + ".dcm");
      std::ofstream(bad, std::ios::binary) << v.bytes;
      try {
        io::load(bad);
        ADD_FAILURE() << "loaded";
      } catch (const DicomError& e) {
        EXPECT_EQ(e.context().path, bad.string());
        EXPECT_EQ(e.context().tag.substr(0, v.tag.size()), v.tag) << e.what();
      }
    }
  }
  EXPECT_EQ(compressed, 6);  // RLE, JPEG lossless x2, JPEG-LS x2, JPEG 2000
  std::filesystem::remove_all(out);
}

// A NumberOfFrames smaller than the frames stored would drop frames silently: a typed error naming
// NumberOfFrames in every encoding of the enhanced MR (10 frames, patched to 5).
TEST(DicomEnhanced, FewerFramesThanStoredIsATypedError) {
  const auto dir = sharedData("enhanced-multiframe");
  VOBJ_REQUIRE_DIR(dir);
  const auto out = std::filesystem::temp_directory_path() / "vobj_test_frame_count";
  std::filesystem::create_directories(out);
  for (const char* name : {"emri_small.dcm", "emri_small_RLE.dcm", "emri_small_jpeg_ls_lossless.dcm",
                           "emri_small_jpeg_2k_lossless.dcm"}) {
    SCOPED_TRACE(name);
    std::ifstream in(dir / name, std::ios::binary);
    const std::string bytes((std::istreambuf_iterator<char>(in)), {});
    const std::string five = patched(bytes, 0x0028, 0x0008, "IS", "5 ");
    ASSERT_FALSE(five.empty()) << "NumberOfFrames not found";
    const auto bad = out / name;
    std::ofstream(bad, std::ios::binary) << five;
    try {
      io::load(bad);
      ADD_FAILURE() << "loaded";
    } catch (const DicomError& e) {
      EXPECT_EQ(e.context().path, bad.string());
      EXPECT_EQ(e.context().tag, "(0028,0008) NumberOfFrames") << e.what();
    }
  }
  std::filesystem::remove_all(out);
}

TEST(DicomAcrin, CtGives135SlicesOf512WithHeaderGeometry) {
  const auto dir = sharedData("acrin-nsclc-fdg-pet/CT");
  VOBJ_REQUIRE_DIR(dir);
  const auto vols = io::load(dir);
  ASSERT_EQ(vols.size(), 1u);
  const Volume& ct = vols.front();
  EXPECT_EQ(ct.dims(), glm::ivec3(512, 512, 135));
  // Headers: PixelSpacing 0.976562, IOP identity, IPP z from -360.179993 to 78.0 (dcmdump).
  const dvec3 sp = ct.spacing();
  EXPECT_NEAR(sp.x, 0.976562, 1e-9);
  EXPECT_NEAR(sp.y, 0.976562, 1e-9);
  EXPECT_NEAR(sp.z, (78.0 + 360.179993) / 134.0, 1e-9);
  expectNear(ct.worldPosition(dvec3(0, 0, 0)), dvec3(-250.0, -250.0, -360.179993), 1e-9);
  expectNear(ct.worldPosition(dvec3(0, 0, 134)), dvec3(-250.0, -250.0, 78.0), 1e-6);
  EXPECT_EQ(ct.type(), VoxelType::Int16);
  EXPECT_EQ(ct.metadata.modality, "CT");
  EXPECT_EQ(ct.metadata.valueUnit, "HU");
  // The only caveat: the padding outside the reconstruction circle (PixelPaddingValue -2000, SS).
  ASSERT_EQ(ct.metadata.warnings.size(), 1u) << ct.metadata.warnings.back();
  EXPECT_EQ(ct.metadata.warnings.front(),
            "(0028,0120) PixelPaddingValue -2000 (stored; -2000 physical): voxels outside the field of view hold it");
  // Air outside the body and bone inside: a real CT, decoded, in HU.
  const auto [lo, hi] = ct.valueRange();
  EXPECT_LE(lo, -1000.0);
  EXPECT_GE(hi, 1000.0);
  EXPECT_NEAR(ct.value(5, 256, 67), -1000.0, 200.0);  // air beside the patient, mid-stack
}

TEST(DicomAcrin, PetSuvFactorMatchesHandComputation) {
  const auto dir = sharedData("acrin-nsclc-fdg-pet/PET_AC");
  VOBJ_REQUIRE_DIR(dir);
  // From dcmdump of the headers: PatientWeight 91.0 kg; RadionuclideTotalDose 588802304.0 Bq;
  // RadionuclideHalfLife 6588.0 s; RadiopharmaceuticalStartTime 07:21:00.00;
  // SeriesTime = AcquisitionTime = 09:59:47.00 (same date); Units BQML, DecayCorrection START.
  const double decay = (9 * 3600 + 59 * 60 + 47) - (7 * 3600 + 21 * 60 + 0);  // 9527 s
  const double expected = 91.0 * 1000.0 / (588802304.0 * std::pow(2.0, -decay / 6588.0));
  const auto vols = io::load(dir);
  ASSERT_EQ(vols.size(), 1u);
  const Volume& pet = vols.front();
  EXPECT_EQ(pet.dims(), glm::ivec3(128, 128, 135));
  ASSERT_TRUE(pet.metadata.suvFactor.has_value()) << pet.metadata.suvReason;
  EXPECT_NEAR(*pet.metadata.suvFactor, expected, expected * 1e-12);
  EXPECT_EQ(pet.metadata.valueUnit, "BQML");
  // Slopes vary per slice: physical values stored as float.
  EXPECT_EQ(pet.type(), VoxelType::Float32);
  EXPECT_TRUE(hasWarning(pet.metadata, "RescaleSlope"));
  const auto [lo, hi] = pet.valueRange();
  EXPECT_GE(lo, 0.0);
  EXPECT_GT(hi * *pet.metadata.suvFactor, 1.0);  // some tissue above SUV 1
  EXPECT_LT(hi * *pet.metadata.suvFactor, 100.0);
}

TEST(DicomAcrin, CtAndPetShareFrameOfReferenceAndNacHasNoSuv) {
  const auto dir = sharedData("acrin-nsclc-fdg-pet");
  VOBJ_REQUIRE_DIR(dir);
  auto scan = io::scanDicom({dir});
  EXPECT_TRUE(scan.problems.empty());
  const auto series = io::groupDicom(scan);
  ASSERT_EQ(series.size(), 3u);
  for (const auto& s : series) EXPECT_EQ(s.frameOfReferenceUid, series.front().frameOfReferenceUid);
  int nac = 0;
  for (const auto& s : series)
    if (s.volumes.front().metadata.valueUnit == "PROPCNTS") {
      ++nac;
      EXPECT_FALSE(s.volumes.front().metadata.suvFactor);
      EXPECT_NE(s.volumes.front().metadata.suvReason.find("Units"), std::string::npos);
    }
  EXPECT_EQ(nac, 1);
  // Three series and no UID: ambiguous, and the message lists them.
  try {
    io::load(dir);
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("PET NAC"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(series.front().seriesUid), std::string::npos);
  }
}

TEST(DicomGeTilt, DetectedAsTiltedWithGapsAndMatchesPydicom) {
  const auto dir = sharedData("dcm-qa-ct-ge-tilt-gaps");
  VOBJ_REQUIRE_DIR(dir);
  auto scan = io::scanDicom({dir});
  const auto series = io::groupDicom(scan);
  ASSERT_EQ(series.size(), 1u);
  ASSERT_EQ(series.front().volumes.size(), 1u);
  const auto& plan = series.front().volumes.front();
  EXPECT_EQ(plan.slices.size(), 28u);
  EXPECT_TRUE(hasWarning(plan.metadata, "gantry tilt 18.5"));
  EXPECT_TRUE(hasWarning(plan.metadata, "missing slices"));
  EXPECT_TRUE(hasWarning(plan.metadata, "resampled"));
  // Sheared, not resampled in-plane: the slice axis leans 18.5 degrees off the slice normal.
  const dvec3 i = transformVector(plan.worldFromVoxel, {1, 0, 0}), j = transformVector(plan.worldFromVoxel, {0, 1, 0});
  const dvec3 k = transformVector(plan.worldFromVoxel, {0, 0, 1});
  const dvec3 n = glm::normalize(glm::cross(i, j));
  EXPECT_NEAR(std::acos(glm::dot(n, glm::normalize(k))) * 180.0 / M_PI, 18.5, 0.05);
  checkAgainstPydicom(dir, plan);
  const auto vols = io::load(dir);
  ASSERT_EQ(vols.size(), 1u);
  EXPECT_EQ(vols.front().dims().z, plan.dims.z);
  EXPECT_EQ(vols.front().type(), VoxelType::Float32);  // resampled by interpolation
}

TEST(DicomAcrin, CtGeometryMatchesPydicom) {
  const auto dir = sharedData("acrin-nsclc-fdg-pet/CT");
  VOBJ_REQUIRE_DIR(dir);
  auto scan = io::scanDicom({dir});
  const auto series = io::groupDicom(scan);
  ASSERT_EQ(series.size(), 1u);
  checkAgainstPydicom(dir, series.front().volumes.front());
}

TEST(DicomEnhanced, CtLoadsFrameByFrame) {
  const auto file = sharedData("enhanced-multiframe/eCT_Supplemental.dcm");
  VOBJ_REQUIRE_DIR(file);
  const auto h = io::readDicomHeader(file);
  EXPECT_TRUE(h.enhanced);
  ASSERT_EQ(h.frames.size(), 2u);
  ASSERT_TRUE(h.frames[0].position && h.frames[1].position);
  const auto vols = io::load(file);
  ASSERT_EQ(vols.size(), 1u);
  EXPECT_EQ(vols.front().dims(), glm::ivec3(512, 512, 2));
  // Each frame sits at its own PlanePositionSequence position.
  const dvec3 p0 = vols.front().worldPosition({0, 0, 0}), p1 = vols.front().worldPosition({0, 0, 1});
  const dvec3 a = *h.frames[0].position, b = *h.frames[1].position;
  EXPECT_NEAR(glm::length(p1 - p0), glm::length(b - a), 1e-6);
  EXPECT_TRUE(glm::length(p0 - a) < 1e-6 || glm::length(p0 - b) < 1e-6);
}

TEST(DicomEnhanced, MrInEveryTransferSyntaxDecodesIdentically) {
  const auto dir = sharedData("enhanced-multiframe");
  VOBJ_REQUIRE_DIR(dir);
  const auto ref = io::load(dir / "emri_small.dcm");
  ASSERT_EQ(ref.size(), 1u);
  EXPECT_EQ(ref.front().dims().z, 10);
  for (const char* name : {"emri_small_RLE.dcm", "emri_small_big_endian.dcm", "emri_small_jpeg_ls_lossless.dcm",
                           "emri_small_jpeg_2k_lossless.dcm"}) {
    SCOPED_TRACE(name);
    const auto v = io::load(dir / name);
    ASSERT_EQ(v.size(), 1u);
    ASSERT_EQ(v.front().dims(), ref.front().dims());
    std::size_t differ = 0;
    for (std::size_t p = 0; p < std::size_t(ref.front().voxelCount()); ++p)
      if (v.front().storedValue(p) != ref.front().storedValue(p)) ++differ;
    EXPECT_EQ(differ, 0u);
  }
}

TEST(DicomEnhanced, TruncatedJpeg2000IsATypedError) {
  const auto file = sharedData("enhanced-multiframe/emri_small_jpeg_2k_lossless_too_short.dcm");
  VOBJ_REQUIRE_DIR(file);
  try {
    io::load(file);
    FAIL() << "expected DicomError";
  } catch (const DicomError& e) {
    EXPECT_EQ(e.context().path, file.string());
  }
}

TEST(DicomProstateX, DceGroupsInto45TimePointsByAcquisitionTime) {
  const auto dir = sharedData("prostatex-dce");
  VOBJ_REQUIRE_DIR(dir);
  auto scan = io::scanDicom({dir});
  const auto series = io::groupDicom(scan);
  ASSERT_EQ(series.size(), 1u);
  EXPECT_EQ(series.front().memberSeriesUids.size(), 45u);
  const auto vols = io::load(dir);
  ASSERT_EQ(vols.size(), 45u);
  for (std::size_t t = 0; t < vols.size(); ++t) {
    EXPECT_EQ(vols[t].dims(), glm::ivec3(128, 128, 16));
    EXPECT_EQ(vols[t].metadata.timeIndex, int(t));
    EXPECT_EQ(vols[t].metadata.timeCount, 45);
    ASSERT_TRUE(vols[t].metadata.timeValueMs);
    if (t) {
      const double dt = *vols[t].metadata.timeValueMs - *vols[t - 1].metadata.timeValueMs;
      EXPECT_GT(dt, 2000.0);  // about 3.4 s apart, strictly increasing
      EXPECT_LT(dt, 6000.0);
    }
  }
  EXPECT_EQ(*vols.front().metadata.timeValueMs, 0.0);
  // One time point by index, and by a member series UID.
  io::LoadRequest request;
  request.seriesUid = series.front().memberSeriesUids[7];
  request.timeIndex = 7;
  const auto one = io::load(dir, request);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one.front().metadata.timeIndex, 7);
}
