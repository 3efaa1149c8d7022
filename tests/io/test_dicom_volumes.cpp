// Several volumes in one series, Siemens mosaics, stacks and nested DICOMDIRs: never a silently
// wrong volume. Real series from ../shared/data are compared with dcm2niix's NIfTI of them.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <random>

#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <dcmtk/dcmdata/dcmetinf.h>
#include <dcmtk/dcmdata/dcuid.h>
#include <nlohmann/json.hpp>

#include "test_data.h"
#include "test_dicom_synth.h"
#include "volume_checks.h"
#include "vobj/core/error.h"
#include "vobj/io/bids.h"
#include "vobj/io/dicom.h"
#include "vobj/io/load.h"
#include "vobj/io/nifti.h"

using namespace vobj;
using vobj::test::freshDir;
using vobj::test::hasWarning;
using vobj::test::sharedData;
using vobj::test::SynthSlice;
using vobj::test::synthDicomBytes;
using vobj::test::writeFile;
namespace fs = std::filesystem;

namespace {

// Copies every file of `from` into a fresh folder under names in a shuffled order (a fixed seed:
// the test is repeatable), so path order says nothing about the volumes.
fs::path shuffledCopy(const fs::path& from, const std::string& name, unsigned seed) {
  std::vector<fs::path> files;
  for (const auto& e : fs::recursive_directory_iterator(from))
    if (e.is_regular_file() && e.path().extension() != ".txt") files.push_back(e.path());
  std::sort(files.begin(), files.end());
  std::vector<int> names(files.size());
  for (std::size_t i = 0; i < names.size(); ++i) names[i] = int(i);
  std::shuffle(names.begin(), names.end(), std::mt19937(seed));
  const fs::path dir = freshDir(name);
  for (std::size_t i = 0; i < files.size(); ++i) fs::copy_file(files[i], dir / ("f" + std::to_string(names[i]) + ".dcm"));
  return dir;
}

void expectSameVolumes(const std::vector<Volume>& a, const std::vector<Volume>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t t = 0; t < a.size(); ++t) {
    SCOPED_TRACE("volume " + std::to_string(t));
    ASSERT_EQ(a[t].dims(), b[t].dims());
    EXPECT_EQ(a[t].worldFromVoxel(), b[t].worldFromVoxel());
    EXPECT_EQ(a[t].metadata.timeValueMs, b[t].metadata.timeValueMs);
    std::size_t differ = 0;
    for (std::size_t p = 0; p < std::size_t(a[t].voxelCount()); ++p) differ += a[t].storedValue(p) != b[t].storedValue(p);
    EXPECT_EQ(differ, 0u);
  }
}

// Our volume against another converter's: the integer map between the two voxel grids (any axis
// order or flip) must put every voxel centre within 0.01 mm of one of the other's, and every
// physical value must be equal.
void expectSameVoxelsAs(const Volume& ours, const Volume& ref) {
  const dmat4 m = ref.voxelFromWorld() * ours.worldFromVoxel();
  const glm::ivec3 d = ours.dims();
  for (int c = 0; c < 8; ++c) {
    const dvec3 ijk((c & 1) ? d.x - 1 : 0, (c & 2) ? d.y - 1 : 0, (c & 4) ? d.z - 1 : 0);
    const dvec3 q = transformPoint(m, ijk);
    const dvec3 snapped = glm::round(q);
    ASSERT_LT(glm::length(ref.worldPosition(snapped) - ours.worldPosition(ijk)), 0.01) << "corner " << c;
    ASSERT_TRUE(ref.contains(int(snapped.x), int(snapped.y), int(snapped.z))) << "corner " << c;
  }
  std::size_t differ = 0;
  for (int k = 0; k < d.z; ++k)
    for (int j = 0; j < d.y; ++j)
      for (int i = 0; i < d.x; ++i) {
        const dvec3 q = glm::round(transformPoint(m, dvec3(i, j, k)));
        differ += ours.value(i, j, k) != ref.value(int(q.x), int(q.y), int(q.z));
      }
  EXPECT_EQ(differ, 0u);
}

bool haveDcm2niix() { return std::system("command -v dcm2niix >/dev/null 2>&1") == 0; }

}  // namespace

TEST(DicomVolumes, GeMultivolumeEpiSameVolumesWhateverTheFileNames) {
  const auto dir = sharedData("ge-multivolume-epi/dicom");
  VOBJ_REQUIRE_DIR(dir);
  const auto ref = io::load(dir);
  ASSERT_EQ(ref.size(), 10u);
  EXPECT_EQ(ref.front().dims(), glm::ivec3(64, 64, 15));
  EXPECT_EQ(ref.front().metadata.timeKey, "InstanceNumber");
  EXPECT_EQ(ref.front().metadata.timeMeaning, "time");
  for (std::size_t t = 0; t < ref.size(); ++t) {
    ASSERT_TRUE(ref[t].metadata.timeValueMs);
    EXPECT_EQ(*ref[t].metadata.timeValueMs, 5000.0 * double(t));  // RepetitionTime 5000 ms
  }
  for (unsigned seed : {1u, 2u}) {
    SCOPED_TRACE("seed " + std::to_string(seed));
    expectSameVolumes(io::load(shuffledCopy(dir, "ge_shuffled", seed)), ref);
  }
}

TEST(DicomVolumes, GeMultivolumeEpiMatchesDcm2niix) {
  const auto dir = sharedData("ge-multivolume-epi");
  VOBJ_REQUIRE_DIR(dir);
  const auto ours = io::load(dir / "dicom");
  const auto ref = io::readNifti(dir / "dcm2niix_regression_test_4.nii");
  ASSERT_EQ(ours.size(), ref.size());
  for (std::size_t t = 0; t < ours.size(); ++t) {
    SCOPED_TRACE("volume " + std::to_string(t));
    expectSameVoxelsAs(ours[t], ref[t]);
  }
}

TEST(DicomVolumes, CardiacPhantomSamePhasesWhateverTheFileNames) {
  const auto dir = vobj::test::sampleData("phantoms/cardiac");
  VOBJ_REQUIRE_DIR(dir);
  const auto ref = io::load(dir);
  ASSERT_EQ(ref.size(), 10u);
  EXPECT_EQ(ref.front().metadata.timeMeaning, "phase");
  expectSameVolumes(io::load(shuffledCopy(dir, "cardiac_shuffled", 3)), ref);
}

TEST(DicomVolumes, SiemensMosaicEpiMatchesDcm2niix) {
  const auto dir = sharedData("siemens-mosaic-epi");
  VOBJ_REQUIRE_DIR(dir);
  const auto ours = io::load(dir / "dicom");
  const auto ref = io::readNifti(dir / "dcm2niix_EPI_PE_AP_3.nii");
  ASSERT_EQ(ours.size(), 2u);
  ASSERT_EQ(ref.size(), 2u);
  EXPECT_EQ(ours.front().dims(), glm::ivec3(72, 72, 5));
  for (std::size_t t = 0; t < ours.size(); ++t) {
    SCOPED_TRACE("volume " + std::to_string(t));
    expectSameVoxelsAs(ours[t], ref[t]);
  }
}

// The mosaic of transfer-syntaxes is 35 tiles of 64x64 in a 384x384 image, in every syntax; the
// first file is compared with dcm2niix run into a temp folder (skipped without dcm2niix).
TEST(DicomVolumes, TransferSyntaxMosaicIs64x64x35AndMatchesDcm2niix) {
  const auto dir = sharedData("transfer-syntaxes");
  VOBJ_REQUIRE_DIR(dir);
  const auto first = io::loadOne(dir / "1.dcm");
  EXPECT_EQ(first.dims(), glm::ivec3(64, 64, 35));
  for (int i = 2; i <= 9; ++i) {
    const auto v = io::loadOne(dir / (std::to_string(i) + ".dcm"));
    EXPECT_EQ(v.dims(), glm::ivec3(64, 64, 35)) << i;
    EXPECT_EQ(v.worldFromVoxel(), first.worldFromVoxel()) << i;
  }
  if (!haveDcm2niix()) GTEST_SKIP() << "dcm2niix not installed";
  const fs::path out = freshDir("mosaic_dcm2niix");
  fs::copy_file(dir / "1.dcm", out / "1.dcm");
  const std::string cmd = "dcm2niix -b n -z n -f ref -o " + out.string() + " " + (out / "1.dcm").string() + " >/dev/null 2>&1";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  expectSameVoxelsAs(first, io::readNifti(out / "ref.nii").front());
}

namespace {
SynthSlice at(int k, double z, std::uint16_t value, const std::string& sop) {
  SynthSlice s;
  s.position = "0\\0\\" + std::to_string(z);
  s.sopUid = sop;
  s.instanceNumber = k + 1;
  s.pixels.assign(std::size_t(s.rows * s.columns), value);
  return s;
}
}  // namespace

// Two volumes at the same three positions, nothing to tell them apart: a DicomError naming two
// files; with allowAmbiguous one volume, the lower InstanceNumber at each position, whatever the
// file names.
TEST(DicomVolumes, RepeatedPositionsWithoutAKeyAreATypedError) {
  for (const bool swapNames : {false, true}) {
    const auto dir = freshDir("ambiguous");
    for (int v = 0; v < 2; ++v)
      for (int k = 0; k < 3; ++k) {
        const std::string name = std::string((v == 0) != swapNames ? "a" : "b") + std::to_string(k);
        writeFile(dir / name, synthDicomBytes(at(v * 3 + k, k, std::uint16_t(10 * v + k), "1.2.3." + std::to_string(v * 3 + k))));
      }
    try {
      io::load(dir);
      ADD_FAILURE() << "no error";
    } catch (const DicomError& e) {
      EXPECT_EQ(e.context().tag, "(0020,0032) ImagePositionPatient");
      EXPECT_NE(e.message().find("same slice position as " + dir.string()), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(dir.string()), std::string::npos);
    }
    io::LoadRequest allow;
    allow.allowAmbiguous = true;
    const auto v = io::load(dir, allow);
    ASSERT_EQ(v.size(), 1u);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(v[0].value(0, 0, k), k);  // InstanceNumbers 1-3, not 4-6
    EXPECT_TRUE(hasWarning(v[0].metadata, "--allow-ambiguous"));
  }
}

// Echoes at the same positions are told apart by EchoNumbers, the volumes labelled "echo" with their
// echo times, and the sidecar carries them in seconds.
TEST(DicomVolumes, EchoNumbersSeparateVolumesAndReachTheSidecar) {
  const auto dir = freshDir("echoes");
  for (int e = 0; e < 2; ++e)
    for (int k = 0; k < 3; ++k) {
      auto s = at(e * 3 + k, k, std::uint16_t(100 * e + k), "1.2.4." + std::to_string(e * 3 + k));
      s.modality = "MR";
      s.extra[0x00180086] = {"IS", std::to_string(e + 1)};
      s.extra[0x00180081] = {"DS", std::to_string(10 * (e + 1))};
      writeFile(dir / ("x" + std::to_string((e * 3 + k) * 7 % 6)), synthDicomBytes(s));
    }
  const auto v = io::load(dir);
  ASSERT_EQ(v.size(), 2u);
  for (int e = 0; e < 2; ++e) {
    EXPECT_EQ(v[std::size_t(e)].metadata.timeKey, "EchoNumbers");
    EXPECT_EQ(v[std::size_t(e)].metadata.timeMeaning, "echo");
    EXPECT_EQ(v[std::size_t(e)].metadata.echoTimeMs, 10.0 * (e + 1));
    for (int k = 0; k < 3; ++k) EXPECT_EQ(v[std::size_t(e)].value(0, 0, k), 100 * e + k);
  }
  const fs::path json = dir / "out.json";
  io::writeBidsSidecar(v, json);
  const auto j = nlohmann::json::parse(std::ifstream(json));
  EXPECT_EQ(j["FourthDimension"], "echo");
  EXPECT_EQ(j["FourthDimensionKey"], "EchoNumbers");
  EXPECT_EQ(j["FourthDimensionValues"], nlohmann::json({0.01, 0.02}));
  EXPECT_EQ(j["Modality"], "MR");
}

// An axial and a coronal stack of the same size under one SeriesInstanceUID: each converts on its
// own (LoadRequest::stack, `vobj convert --stack K`), the message says how they differ.
TEST(DicomVolumes, EachStackOfATwoStackSeriesLoads) {
  const auto dir = freshDir("two_stacks");
  for (int k = 0; k < 4; ++k)
    writeFile(dir / ("ax" + std::to_string(k)), synthDicomBytes(at(k, k, std::uint16_t(k), "1.2.5." + std::to_string(k))));
  for (int k = 0; k < 3; ++k) {
    auto s = at(10 + k, 0, std::uint16_t(50 + k), "1.2.5.1" + std::to_string(k));
    s.orientation = "1\\0\\0\\0\\0\\-1";  // coronal
    s.position = "0\\" + std::to_string(2.0 * k) + "\\0";
    writeFile(dir / ("cor" + std::to_string(k)), synthDicomBytes(s));
  }
  const auto first = io::loadOne(dir);
  EXPECT_EQ(first.dims(), glm::ivec3(3, 4, 4));
  EXPECT_TRUE(hasWarning(first.metadata, "stack 0: 4 slice(s) of 3x4 axial; stack 1: 3 slice(s) of 3x4 coronal"));
  EXPECT_FALSE(hasWarning(first.metadata, "smaller"));
  for (int stack = 0; stack < 2; ++stack) {
    io::LoadRequest r;
    r.stack = stack;
    const auto v = io::loadOne(dir, r);
    EXPECT_EQ(v.dims().z, stack == 0 ? 4 : 3);
    for (int k = 0; k < v.dims().z; ++k) EXPECT_EQ(v.value(0, 0, k), stack == 0 ? k : 50 + k);
    const dvec3 normal = glm::normalize(glm::cross(dvec3(v.worldFromVoxel()[0]), dvec3(v.worldFromVoxel()[1])));
    EXPECT_NEAR(std::abs(stack == 0 ? normal.z : normal.y), 1.0, 1e-9);
  }
  io::LoadRequest bad;
  bad.stack = 2;
  EXPECT_THROW(io::load(dir, bad), ArgumentError);
}

namespace {
// A directory file whose IMAGE records reference `ids` (backslash-separated, relative to its folder).
void writeDicomDir(const fs::path& path, const std::vector<std::string>& ids) {
  DcmFileFormat ff;
  // The meta header written as is: DCMTK's update would derive the SOP class from the dataset.
  DcmMetaInfo* meta = ff.getMetaInfo();
  const Uint8 version[2] = {0, 1};
  meta->putAndInsertUint8Array(DCM_FileMetaInformationVersion, version, 2);
  meta->putAndInsertString(DCM_MediaStorageSOPClassUID, UID_MediaStorageDirectoryStorage);
  meta->putAndInsertString(DCM_MediaStorageSOPInstanceUID, "1.2.3.99");
  meta->putAndInsertString(DCM_TransferSyntaxUID, UID_LittleEndianExplicitTransferSyntax);
  meta->putAndInsertString(DCM_ImplementationClassUID, "1.2.3.100");
  DcmDataset* ds = ff.getDataset();
  ds->putAndInsertString(DCM_FileSetID, "VOBJ");
  for (const auto& id : ids) {
    DcmItem* item = nullptr;
    ASSERT_TRUE(ds->findOrCreateSequenceItem(DCM_DirectoryRecordSequence, item, -2).good());
    item->putAndInsertString(DCM_DirectoryRecordType, "IMAGE");
    item->putAndInsertString(DCM_ReferencedFileID, id.c_str());
  }
  ASSERT_TRUE(ff.saveFile(path.c_str(), EXS_LittleEndianExplicit, EET_UndefinedLength, EGL_recalcGL, EPD_noChange, 0, 0,
                          EWM_dontUpdateMeta)
                  .good());
}
}  // namespace

// A Philips-style tree: DICOMDIR -> A\DIRFILE (itself a directory file) -> the images beside it.
// The series loads through the root DICOMDIR, through the nested one, and from the folder (where
// the nested directory file is no problem).
TEST(DicomVolumes, NestedDicomDirLoadsItsSeries) {
  const auto root = freshDir("nested_dicomdir");
  for (int k = 0; k < 3; ++k)
    writeFile(root / "A" / ("IM" + std::to_string(k)), synthDicomBytes(at(k, k, std::uint16_t(7 + k), "1.2.6." + std::to_string(k))));
  writeDicomDir(root / "A" / "DIRFILE", {"IM0", "IM1", "IM2"});
  writeDicomDir(root / "DICOMDIR", {"A\\DIRFILE"});
  for (const fs::path& p : {root / "DICOMDIR", root / "A" / "DIRFILE", root}) {
    SCOPED_TRACE(p.string());
    auto scan = io::scanDicom({p});
    EXPECT_EQ(scan.files.size(), 3u);
    EXPECT_TRUE(scan.problems.empty()) << scan.problems.front().path << ": " << scan.problems.front().message;
    const auto v = io::loadOne(p);
    ASSERT_EQ(v.dims().z, 3);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(v.value(0, 0, k), 7 + k);
  }
}

// Volumes told apart by AcquisitionTime, slices acquired one after another: the first volume starts
// at exactly 0 (no "-0" in `vobj info`, toffset 0 in the NIfTI), the next one TR later.
TEST(DicomVolumes, AcquisitionTimeVolumesStartAtExactlyZero) {
  const auto dir = freshDir("acq_times");
  const char* times[2][3] = {{"120000.350", "120000.100", "120000.600"}, {"120002.350", "120002.100", "120002.600"}};
  for (int v = 0; v < 2; ++v)
    for (int k = 0; k < 3; ++k) {
      auto s = at(v * 3 + k, k, std::uint16_t(10 * v + k), "1.2.7." + std::to_string(v * 3 + k));
      s.acquisitionTime = times[v][k];
      writeFile(dir / ("t" + std::to_string(5 - (v * 3 + k))), synthDicomBytes(s));
    }
  const auto vols = io::load(dir);
  ASSERT_EQ(vols.size(), 2u);
  EXPECT_EQ(vols[0].metadata.timeKey, "AcquisitionTime");
  ASSERT_TRUE(vols[0].metadata.timeValueMs && vols[1].metadata.timeValueMs);
  EXPECT_EQ(*vols[0].metadata.timeValueMs, 0.0);
  EXPECT_FALSE(std::signbit(*vols[0].metadata.timeValueMs));
  EXPECT_NEAR(*vols[1].metadata.timeValueMs, 2000.0, 1e-6);
  for (int v = 0; v < 2; ++v)
    for (int k = 0; k < 3; ++k) EXPECT_EQ(vols[std::size_t(v)].value(0, 0, k), 10 * v + k);
  const fs::path nii = dir / "out.nii";
  io::writeNifti(vols, nii);
  const auto back = io::readNifti(nii);
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(*back[0].metadata.timeValueMs, 0.0);
  EXPECT_NEAR(*back[1].metadata.timeValueMs, 2000.0, 1e-3);
}

// Diffusion volumes at the same positions: b-value and gradient tell them apart, from the standard
// elements or from Siemens' private ones (found through their private creator, whatever the block).
TEST(DicomVolumes, DiffusionBValuesSeparateVolumes) {
  for (const bool privateTags : {false, true}) {
    SCOPED_TRACE(privateTags ? "Siemens private" : "standard");
    const auto dir = freshDir("diffusion");
    const double b[3] = {0, 1000, 1000};
    const double g[3][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
    for (int v = 0; v < 3; ++v)
      for (int k = 0; k < 2; ++k) {
        auto s = at(v * 2 + k, k, std::uint16_t(10 * v + k), "1.2.8." + std::to_string(v * 2 + k));
        s.modality = "MR";
        if (privateTags) {
          s.extra[0x00190012] = {"LO", "SIEMENS MR HEADER"};  // block 0x12: elements (0019,12xx)
          s.extra[0x0019120C] = {"IS", std::to_string(int(b[v]))};
          s.extra[0x0019120E] = {"FD", std::string(reinterpret_cast<const char*>(g[v]), 24)};
        } else {
          s.extra[0x00189087] = {"FD", std::string(reinterpret_cast<const char*>(&b[v]), 8)};
          s.extra[0x00189089] = {"FD", std::string(reinterpret_cast<const char*>(g[v]), 24)};
        }
        writeFile(dir / ("d" + std::to_string((v * 2 + k) * 5 % 6)), synthDicomBytes(s));
      }
    const auto vols = io::load(dir);
    ASSERT_EQ(vols.size(), 3u);
    for (int v = 0; v < 3; ++v) {
      const auto& m = vols[std::size_t(v)].metadata;
      EXPECT_EQ(m.timeKey, "DiffusionBValue");
      EXPECT_EQ(m.timeMeaning, "b-value");
      EXPECT_EQ(m.bValue, b[v]);
      ASSERT_TRUE(m.diffusionGradient);
      EXPECT_EQ(*m.diffusionGradient, dvec3(g[v][0], g[v][1], g[v][2]));
      for (int k = 0; k < 2; ++k) EXPECT_EQ(vols[std::size_t(v)].value(0, 0, k), 10 * v + k);
    }
  }
}
