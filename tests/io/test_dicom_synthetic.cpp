// DICOM behaviour on files written by the test: geometry, sorting, time points, values, bad input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "test_dicom_synth.h"
#include "volume_checks.h"
#include "vobj/core/error.h"
#include "vobj/io/dicom.h"
#include "vobj/io/load.h"
#include "vobj/io/suv.h"

using namespace vobj;
using vobj::test::hasWarning;
using vobj::test::freshDir;
using vobj::test::SynthSlice;
using vobj::test::synthDicomBytes;
using vobj::test::writeFile;

namespace {


// Slice k of a series: every pixel holds `value`, positioned at z.
SynthSlice slice(int k, double z, std::uint16_t value) {
  SynthSlice s;
  s.sopUid = "1.2.3.4.1." + std::to_string(k + 1);
  s.position = "10\\-20\\" + std::to_string(z);
  s.pixels.assign(12, value);
  return s;
}

// The problem reported for `file`, or "" when none.
std::string problemTag(const io::DicomScan& scan, const std::filesystem::path& file) {
  for (const auto& p : scan.problems)
    if (p.path == file.string()) return p.tag.empty() ? "(no tag) " + p.message : p.tag;
  return "";
}

}  // namespace

TEST(DicomSynthetic, SortsByPositionNeverByInstanceNumber) {
  const auto dir = freshDir("sort");
  // Instance numbers and file names run opposite to (and shuffled against) the positions.
  const double z[] = {4.0, -2.0, 0.0, 6.0, 2.0};
  for (int k = 0; k < 5; ++k) {
    auto s = slice(k, z[k], std::uint16_t(100 + int(z[k])));
    s.instanceNumber = 5 - k;
    writeFile(dir / ("f" + std::to_string(k) + ".dcm"), synthDicomBytes(s));
  }
  const auto v = io::load(dir);
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].dims(), glm::ivec3(3, 4, 5));
  for (int k = 0; k < 5; ++k) EXPECT_EQ(v[0].value(1, 1, k), 100 - 2 + 2 * k);  // value follows z
  // i along the row direction at column spacing 0.7, j along columns at row spacing 0.5.
  EXPECT_EQ(v[0].worldPosition({0, 0, 0}), dvec3(10, -20, -2));
  EXPECT_EQ(v[0].worldPosition({1, 0, 0}), dvec3(10.7, -20, -2));
  EXPECT_EQ(v[0].worldPosition({0, 1, 0}), dvec3(10, -19.5, -2));
  EXPECT_NEAR(v[0].worldPosition({0, 0, 4}).z, 6.0, 1e-12);
  EXPECT_TRUE(v[0].metadata.warnings.empty());
}

TEST(DicomSynthetic, ObliqueOrientationGivesRotatedAxes) {
  const auto dir = freshDir("oblique");
  const double c = std::cos(0.3), s = std::sin(0.3);
  const dvec3 r(c, s, 0), col(0, 0, -1), n = glm::cross(r, col);
  for (int k = 0; k < 3; ++k) {
    auto sl = slice(k, 0, 7);
    const dvec3 p = dvec3(1, 2, 3) + n * (2.5 * k);
    sl.position = std::to_string(p.x) + "\\" + std::to_string(p.y) + "\\" + std::to_string(p.z);
    sl.orientation = std::to_string(c) + "\\" + std::to_string(s) + "\\0\\0\\0\\-1";
    writeFile(dir / ("o" + std::to_string(k)), synthDicomBytes(sl));
  }
  const auto v = io::load(dir);
  const dmat4& m = v[0].worldFromVoxel();
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(m[0][a], r[a] * 0.7, 1e-6);
    EXPECT_NEAR(m[1][a], col[a] * 0.5, 1e-6);
    EXPECT_NEAR(m[2][a], n[a] * 2.5, 1e-5);
  }
}

TEST(DicomSynthetic, NonUniformSpacingIsResampledAndSaid) {
  const auto dir = freshDir("nonuniform");
  // z = 0, 1, 2, 4, 5 (a missing slice at 3); value = 10 * z, so linear interpolation is exact.
  const double z[] = {0, 1, 2, 4, 5};
  for (int k = 0; k < 5; ++k) writeFile(dir / std::to_string(k), synthDicomBytes(slice(k, z[k], std::uint16_t(10 * z[k]))));
  const auto v = io::load(dir);
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].dims().z, 6);
  EXPECT_NEAR(v[0].spacing().z, 1.0, 1e-12);
  for (int k = 0; k < 6; ++k) EXPECT_NEAR(v[0].value(0, 0, k), 10.0 * k, 1e-4);
  EXPECT_TRUE(hasWarning(v[0].metadata, "missing slices"));
  EXPECT_TRUE(hasWarning(v[0].metadata, "resampled"));
}

// Four slices 1 mm apart and one 9 km away: at the median step resampling would make 9 million
// slices (72 GB of float); the grid is capped at 4 x 5 + 64 slices, the values at the slices that
// land on a source position stay exact, and the warning says so.
TEST(DicomSynthetic, ResamplingAStrayPositionIsCappedNotMillionsOfSlices) {
  const auto dir = freshDir("stray");
  const double z[] = {0, 1, 2, 3, 9e6};
  for (int k = 0; k < 5; ++k) writeFile(dir / std::to_string(k), synthDicomBytes(slice(k, z[k], std::uint16_t(10 + k))));
  const auto v = io::load(dir);
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].dims().z, 4 * 5 + 64);
  EXPECT_NEAR(v[0].spacing().z, 9e6 / (4 * 5 + 63), 1e-6);
  EXPECT_NEAR(v[0].value(0, 0, 0), 10.0, 1e-4);
  EXPECT_NEAR(v[0].value(0, 0, 4 * 5 + 63), 14.0, 1e-4);
  EXPECT_TRUE(hasWarning(v[0].metadata, "resampled onto 84 slices only"));
}

TEST(DicomSynthetic, SpacingWithinToleranceIsUniform) {
  const auto dir = freshDir("jitter");
  // Steps 2.0 +- 0.5 % (DS rounding): under the stated 1 % tolerance, no resampling.
  const double z[] = {0, 2.01, 4.01, 6.0};
  for (int k = 0; k < 4; ++k) writeFile(dir / std::to_string(k), synthDicomBytes(slice(k, z[k], 1)));
  const auto v = io::load(dir);
  EXPECT_EQ(v[0].dims().z, 4);
  EXPECT_FALSE(hasWarning(v[0].metadata, "resampled"));
}

TEST(DicomSynthetic, CardiacPhasesByTriggerTimeCheckedAgainstCardiacNumberOfImages) {
  const auto dir = freshDir("cardiac");
  int n = 0;
  for (int phase = 0; phase < 4; ++phase)
    for (int k = 0; k < 3; ++k) {
      auto s = slice(n, 2.0 * k, std::uint16_t(phase * 10 + k));
      s.triggerTime = std::to_string(phase * 200 + k);  // a little jitter per slice
      s.cardiacImages = "5";                             // says 5, there are 4
      s.instanceNumber = 100 - n;
      writeFile(dir / ("c" + std::to_string(n++)), synthDicomBytes(s));
    }
  const auto v = io::load(dir);
  ASSERT_EQ(v.size(), 4u);
  for (int t = 0; t < 4; ++t) {
    EXPECT_EQ(v[std::size_t(t)].metadata.timeIndex, t);
    EXPECT_EQ(v[std::size_t(t)].metadata.timeCount, 4);
    ASSERT_TRUE(v[std::size_t(t)].metadata.timeValueMs);
    EXPECT_NEAR(*v[std::size_t(t)].metadata.timeValueMs, t * 200 + 1, 1e-9);
    for (int k = 0; k < 3; ++k) EXPECT_EQ(v[std::size_t(t)].value(0, 0, k), t * 10 + k);
  }
  EXPECT_TRUE(hasWarning(v[0].metadata, "CardiacNumberOfImages is 5"));
}

// A second instance at one slice position with nothing to tell it apart is an error (which one
// belongs to the volume is unknown), or with allowAmbiguous a warning naming both files.
TEST(DicomSynthetic, DuplicatePositionsAreAnErrorOrANamedChoice) {
  const auto dir = freshDir("dup");
  for (int k = 0; k < 3; ++k) writeFile(dir / ("a" + std::to_string(k)), synthDicomBytes(slice(k, k, 1)));
  writeFile(dir / "b", synthDicomBytes(slice(7, 1, 2)));
  EXPECT_THROW(io::load(dir), DicomError);
  io::LoadRequest allow;
  allow.allowAmbiguous = true;
  const auto v = io::load(dir, allow);
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].dims().z, 3);
  EXPECT_TRUE(hasWarning(v[0].metadata, (dir / "b").string()));
}

TEST(DicomSynthetic, BitsStoredMaskingSignExtensionRescaleAndMonochrome1) {
  const auto dir = freshDir("bits");
  SynthSlice s = slice(0, 0, 0);
  s.bitsStored = 12;
  s.highBit = 11;
  s.pixelRepresentation = 1;
  s.photometric = "MONOCHROME1";
  s.slope = "2";
  s.intercept = "-10";
  // Garbage above bit 11 must be ignored; 0xFFF is -1 in 12-bit two's complement; 0x7FF = 2047.
  s.pixels = {0xF000 | 0xFFF, 0x07FF, 0xA000 | 0x800, 5, 0, 0, 0, 0, 0, 0, 0, 0};
  writeFile(dir / "x.dcm", synthDicomBytes(s));
  const auto v = io::load(dir / "x.dcm");
  EXPECT_EQ(v[0].value(0, 0, 0), -1 * 2 - 10);
  EXPECT_EQ(v[0].value(1, 0, 0), 2047 * 2 - 10);
  EXPECT_EQ(v[0].value(2, 0, 0), -2048 * 2 - 10);
  EXPECT_EQ(v[0].value(0, 1, 0), 5 * 2 - 10);
  EXPECT_TRUE(v[0].metadata.monochrome1);
  EXPECT_EQ(v[0].metadata.valueUnit, "HU");
}

TEST(DicomSynthetic, VaryingSlopesGiveFloatPhysicalValues) {
  const auto dir = freshDir("slopes");
  for (int k = 0; k < 3; ++k) {
    auto s = slice(k, k, 10);
    s.slope = std::to_string(0.5 * (k + 1));
    writeFile(dir / std::to_string(k), synthDicomBytes(s));
  }
  const auto v = io::load(dir);
  EXPECT_EQ(v[0].type(), VoxelType::Float32);
  for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(v[0].value(2, 3, k), 10 * 0.5 * (k + 1));
}

TEST(DicomSynthetic, DynamicSeriesOrderedByAcquisitionTimeOnly) {
  const auto dir = freshDir("dynamic");
  // Series numbers and UIDs run opposite to acquisition time; one crosses midnight.
  const char* times[] = {"235958", "000001.5", "235955"};  // order: 2, 0, 1
  for (int t = 0; t < 3; ++t)
    for (int k = 0; k < 2; ++k) {
      auto s = slice(t * 2 + k, k, std::uint16_t(t));
      s.seriesUid = "1.2.3.4." + std::to_string(9 - t);
      s.acquisitionTime = times[t];
      writeFile(dir / ("s" + std::to_string(t) + "_" + std::to_string(k)), synthDicomBytes(s));
    }
  auto scan = io::scanDicom({dir});
  const auto series = io::groupDicom(scan);
  ASSERT_EQ(series.size(), 1u);
  const auto v = io::load(dir);
  ASSERT_EQ(v.size(), 3u);
  EXPECT_EQ(v[0].value(0, 0, 0), 2);
  EXPECT_EQ(v[1].value(0, 0, 0), 0);
  EXPECT_EQ(*v[1].metadata.timeValueMs, 3000.0);
}

// ---- bad input: each corruption is a typed error or a per-file problem naming the file and tag.

TEST(DicomBadInput, TruncatedFileIsATypedError) {
  const auto dir = freshDir("truncated");
  const std::string bytes = synthDicomBytes(slice(0, 0, 1));
  writeFile(dir / "t.dcm", bytes.substr(0, bytes.size() - 10));
  try {
    io::load(dir / "t.dcm");
    FAIL();
  } catch (const DicomError& e) {
    EXPECT_EQ(e.context().path, (dir / "t.dcm").string());
  }
}

TEST(DicomBadInput, LengthPastTheEndIsATypedError) {
  const auto dir = freshDir("lengthpast");
  auto s = slice(0, 0, 1);
  s.pixelLengthOverride = 0x7FFFFFF0u;
  writeFile(dir / "l.dcm", synthDicomBytes(s));
  EXPECT_THROW(io::load(dir / "l.dcm"), DicomError);
}

TEST(DicomBadInput, HeaderProblemsNameFileAndTag) {
  const auto dir = freshDir("headers");
  struct Case {
    const char* name;
    void (*corrupt)(SynthSlice&);
    const char* tag;
  };
  const Case cases[] = {
      {"rows_larger_than_data", [](SynthSlice& s) { s.rows = 1000; s.pixels.clear(); s.pixelWords = 12; }, "(7FE0,0010)"},
      {"absurd_dims", [](SynthSlice& s) { s.rows = 65535; s.columns = 65535; s.frames = 100000; s.pixels.clear(); s.pixelWords = 12; }, "(7FE0,0010)"},
      {"highbit_outside", [](SynthSlice& s) { s.highBit = 16; }, "(0028,0102)"},
      {"bits_stored_zero", [](SynthSlice& s) { s.bitsStored = 0; }, "(0028,0101)"},
      {"non_orthonormal_iop", [](SynthSlice& s) { s.orientation = "1\\0\\0\\0.5\\1\\0"; }, "(0020,0037)"},
      {"nan_spacing", [](SynthSlice& s) { s.pixelSpacing = "NaN\\0.5"; }, "(0028,0030)"},
      {"nan_position", [](SynthSlice& s) { s.position = "0\\nan\\0"; }, "(0020,0032)"},
      // DS/IS strings DCMTK would read as 0, a prefix or infinity:
      {"empty_spacing_component", [](SynthSlice& s) { s.pixelSpacing = "1\\"; }, "(0028,0030)"},
      {"overflowing_spacing", [](SynthSlice& s) { s.pixelSpacing = "1e400\\1"; }, "(0028,0030)"},
      {"absurd_spacing", [](SynthSlice& s) { s.pixelSpacing = "1e308\\1"; }, "(0028,0030)"},
      {"frames_not_an_integer", [](SynthSlice& s) { s.extra[0x00280008] = {"IS", "1A"}; }, "(0028,0008)"},
      {"rgb_with_one_sample", [](SynthSlice& s) { s.photometric = "RGB"; }, "(0028,0004)"},
      // Sizes of per-frame tables, before any pixel is read: the frame cap, offsets beyond 10 km.
      {"frames_beyond_cap", [](SynthSlice& s) { s.rows = 1; s.columns = 1; s.frames = 2000000; s.pixels.clear(); s.pixelWords = 12; }, "(0028,0008)"},
      {"grid_offset_beyond_10km", [](SynthSlice& s) { s.frames = 2; s.extra[0x3004000C] = {"DS", "0\\1e300"}; }, "(3004,000C)"},
      {"slice_spacing_beyond_100m", [](SynthSlice& s) { s.frames = 2; s.extra[0x00180088] = {"DS", "1e300"}; }, "(0018,0088)"},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    SynthSlice s = slice(0, 0, 1);
    c.corrupt(s);
    const std::string bytes = synthDicomBytes(s);
    const auto file = dir / (std::string(c.name) + ".dcm");
    writeFile(file, bytes);
    try {
      (void)io::readDicomHeader(file);
      FAIL() << "expected DicomError";
    } catch (const DicomError& e) {
      EXPECT_EQ(e.context().path, file.string());
      EXPECT_EQ(e.context().tag.substr(0, 11), c.tag) << e.what();
    }
  }
}

// Uncompressed pixel data longer than the header says: whole frames more is an error (frames
// would be lost); a remainder, as trailing padding or a Columns one too small leaves, loads with
// a warning naming the file, never silently.
TEST(DicomBadInput, PixelDataLongerThanTheHeaderSays) {
  const auto dir = freshDir("longer");
  auto frames = slice(0, 0, 1);
  frames.frames = 2;
  frames.pixelWords = 3 * 4 * 5;  // five frames of data under NumberOfFrames 2
  writeFile(dir / "frames.dcm", synthDicomBytes(frames));
  try {
    io::load(dir / "frames.dcm");
    FAIL() << "expected DicomError";
  } catch (const DicomError& e) {
    EXPECT_EQ(e.context().path, (dir / "frames.dcm").string());
    EXPECT_EQ(e.context().tag, "(0028,0008) NumberOfFrames") << e.what();
  }
  auto padded = slice(0, 0, 1);
  padded.pixelWords = 3 * 4 + 2;  // two words of trailing bytes
  writeFile(dir / "padded.dcm", synthDicomBytes(padded));
  const auto v = io::load(dir / "padded.dcm");
  ASSERT_EQ(v.size(), 1u);
  const auto& w = v.front().metadata.warnings;
  EXPECT_TRUE(std::any_of(w.begin(), w.end(), [&](const std::string& m) {
    return m.find("padded.dcm") != std::string::npos && m.find("4 more") != std::string::npos;
  })) << "no warning about the 4 extra bytes";
}

// A malformed value the image does not depend on (here the patient weight, an SUV input) is left
// out with a warning naming the tag; the image still loads.
TEST(DicomBadInput, MalformedOptionalValueIsAWarning) {
  const auto dir = freshDir("weight");
  auto s = slice(0, 0, 1);
  s.extra[0x00101030] = {"DS", "75kg"};
  writeFile(dir / "w.dcm", synthDicomBytes(s));
  const io::DicomFile h = io::readDicomHeader(dir / "w.dcm");
  EXPECT_FALSE(h.pet.patientWeightKg.has_value());
  EXPECT_TRUE(std::any_of(h.warnings.begin(), h.warnings.end(), [](const std::string& w) {
    return w.find("(0010,1030)") != std::string::npos && w.find("75kg") != std::string::npos;
  }));
  EXPECT_EQ(io::load(dir / "w.dcm").size(), 1u);
}

TEST(DicomBadInput, BadFilesInAFolderDoNotStopTheGoodOnes) {
  const auto dir = freshDir("mixed");
  for (int k = 0; k < 3; ++k) writeFile(dir / ("good" + std::to_string(k)), synthDicomBytes(slice(k, k, 3)));
  writeFile(dir / "notes.txt", "not DICOM at all\n");
  writeFile(dir / "empty.dcm", "");
  auto noIop = slice(9, 9, 3);
  noIop.orientation = "";
  writeFile(dir / "noiop.dcm", synthDicomBytes(noIop));
  auto bad = slice(10, 10, 3);
  bad.highBit = 20;
  writeFile(dir / "badbits.dcm", synthDicomBytes(bad));
  auto scan = io::scanDicom({dir});
  const auto series = io::groupDicom(scan);
  ASSERT_EQ(series.size(), 1u);
  EXPECT_EQ(series[0].volumes[0].dims.z, 3);
  EXPECT_NE(problemTag(scan, dir / "notes.txt"), "");
  EXPECT_NE(problemTag(scan, dir / "empty.dcm"), "");
  EXPECT_EQ(problemTag(scan, dir / "noiop.dcm"), "(0020,0037) ImageOrientationPatient");
  EXPECT_EQ(problemTag(scan, dir / "badbits.dcm"), "(0028,0102) HighBit");
  const auto v = io::load(dir);
  EXPECT_EQ(v.size(), 1u);
}

// Two files of one SOPInstanceUID: before, the first in path order was kept and the other ignored,
// so a corrupt copy that sorts first made the series fail although a good copy was there. Now a
// duplicate with the same header is the kept file's alternate, decoded when the kept one cannot
// be, with a warning naming both; a duplicate whose header differs is still ignored, with the
// element that differs as the problem's tag.
TEST(DicomBadInput, ACorruptDuplicateNeverHidesTheGoodCopy) {
  const auto dir = freshDir("dupes");
  for (int k = 0; k < 3; ++k)
    writeFile(dir / ("good" + std::to_string(k) + ".dcm"), synthDicomBytes(slice(k, k, std::uint16_t(10 + k))));
  // "a_copy" sorts before "good1": slice 1's header, with two frames of data under
  // NumberOfFrames 1, which only decoding finds (a typed error on its own).
  auto corrupt = slice(1, 1, 11);
  corrupt.pixelWords = 2 * 3 * 4;
  writeFile(dir / "a_copy.dcm", synthDicomBytes(corrupt));
  EXPECT_THROW(io::load(dir / "a_copy.dcm"), DicomError);
  // A later copy of slice 2 at another position: not the same image.
  writeFile(dir / "z_moved.dcm", synthDicomBytes(slice(2, 7, 99)));

  auto scan = io::scanDicom({dir});
  EXPECT_EQ(problemTag(scan, dir / "good1.dcm"), "(0008,0018) SOPInstanceUID");
  EXPECT_EQ(problemTag(scan, dir / "z_moved.dcm"), "(0020,0032) ImagePositionPatient");
  EXPECT_EQ(problemTag(scan, dir / "good2.dcm"), "");
  const auto v = io::load(dir);
  ASSERT_EQ(v.size(), 1u);
  ASSERT_EQ(v[0].dims(), glm::ivec3(3, 4, 3));
  // Slice 1 comes from good1.dcm, slice 2 from good2.dcm (z_moved.dcm is ignored).
  EXPECT_EQ(v[0].value(2, 3, 0), 10);
  EXPECT_EQ(v[0].value(2, 3, 1), 11);
  EXPECT_EQ(v[0].value(2, 3, 2), 12);
  const auto& w = v[0].metadata.warnings;
  EXPECT_TRUE(std::any_of(w.begin(), w.end(), [&](const std::string& m) {
    return m.find((dir / "a_copy.dcm").string()) != std::string::npos &&
           m.find((dir / "good1.dcm").string()) != std::string::npos;
  })) << "no warning naming the corrupt file and the duplicate used";

  // Every copy corrupt: the typed error of the first, naming it.
  const auto bad = freshDir("dupes_bad");
  writeFile(bad / "a.dcm", synthDicomBytes(corrupt));
  writeFile(bad / "b.dcm", synthDicomBytes(corrupt));
  try {
    io::load(bad);
    FAIL() << "expected DicomError";
  } catch (const DicomError& e) {
    EXPECT_EQ(e.context().path, (bad / "a.dcm").string());
  }
}

TEST(DicomBadInput, SingleImageWithoutOrientationLoadsWithAWarning) {
  const auto dir = freshDir("single");
  auto s = slice(0, 0, 3);
  s.orientation = "";
  writeFile(dir / "one.dcm", synthDicomBytes(s));
  const auto v = io::load(dir / "one.dcm");
  EXPECT_TRUE(hasWarning(v[0].metadata, "ImageOrientationPatient"));
}

TEST(DicomBadInput, EmptyFolderAndMissingPathAreTypedErrors) {
  const auto dir = freshDir("empty");
  EXPECT_THROW(io::load(dir), IoError);
  EXPECT_THROW(io::load(dir / "nope"), IoError);
  writeFile(dir / "junk.bin", std::string(1000, '\x42'));
  try {
    io::load(dir);
    FAIL();
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("junk.bin"), std::string::npos) << e.what();
  }
}

TEST(DicomBadInput, RandomByteFlipsNeverCrash) {
  const auto dir = freshDir("fuzz");
  const std::string good = synthDicomBytes(slice(0, 0, 1));
  std::uint32_t seed = 12345;
  for (int i = 0; i < 300; ++i) {
    std::string b = good;
    for (int f = 0; f < 3; ++f) {
      seed = seed * 1664525u + 1013904223u;
      b[(seed >> 8) % b.size()] = char(seed >> 24);
    }
    const auto file = dir / "f.dcm";
    writeFile(file, b);
    try {
      (void)io::load(file);
    } catch (const Error&) {
      // typed: fine
    }
  }
}

// ---- SUV rules, analytically.

TEST(DicomSuv, QibaRulesAndMidnightCrossing) {
  io::DicomPetInfo pet;
  pet.units = "BQML";
  pet.decayCorrection = "START";
  pet.patientWeightKg = 70.0;
  pet.totalDoseBq = 370e6;
  pet.halfLifeS = 6586.2;
  pet.seriesDate = "20240101";
  pet.seriesTime = "001000";  // 00:10, injected 23:40 the day before
  pet.injectionTime = "234000";
  auto r = io::computeSuv(pet, "20240101", "001000");
  ASSERT_TRUE(r.factor) << r.reason;
  EXPECT_DOUBLE_EQ(r.decaySeconds, 1800.0);
  EXPECT_NEAR(*r.factor, 70000.0 / (370e6 * std::pow(2.0, -1800.0 / 6586.2)), 1e-15);
  // SeriesTime later than the earliest acquisition: the acquisition is the scan start.
  pet.seriesTime = "003000";
  r = io::computeSuv(pet, "20240101", "001000");
  EXPECT_EQ(r.scanTimeSource, "AcquisitionTime");
  EXPECT_DOUBLE_EQ(r.decaySeconds, 1800.0);
  // Full date-times take precedence and need no midnight rule.
  pet.injectionDateTime = "20231231233000";
  r = io::computeSuv(pet, "20240101", "001000");
  EXPECT_DOUBLE_EQ(r.decaySeconds, 2400.0);
  // Missing fields: no factor and a reason naming the tag.
  pet.patientWeightKg.reset();
  r = io::computeSuv(pet, "20240101", "001000");
  EXPECT_FALSE(r.factor);
  EXPECT_NE(r.reason.find("(0010,1030)"), std::string::npos);
  pet.patientWeightKg = 70.0;
  // ADMIN: already decay corrected to the injection, so the undecayed dose, and no time needed.
  pet.decayCorrection = "ADMIN";
  r = io::computeSuv(pet, "", "");
  ASSERT_TRUE(r.factor) << r.reason;
  EXPECT_DOUBLE_EQ(*r.factor, 70000.0 / 370e6);
  // NONE: one factor per volume cannot undo per-slice decay.
  pet.decayCorrection = "NONE";
  r = io::computeSuv(pet, "20240101", "001000");
  EXPECT_FALSE(r.factor);
  EXPECT_NE(r.reason.find("(0054,1102)"), std::string::npos);
  // Weight in grams, dose in MBq: implausible units give no factor rather than one off by 1000.
  pet.decayCorrection = "START";
  pet.patientWeightKg = 70000.0;
  r = io::computeSuv(pet, "20240101", "001000");
  EXPECT_FALSE(r.factor);
  EXPECT_NE(r.reason.find("(0010,1030)"), std::string::npos);
  pet.patientWeightKg = 70.0;
  pet.totalDoseBq = 370.0;
  r = io::computeSuv(pet, "20240101", "001000");
  EXPECT_FALSE(r.factor);
  EXPECT_NE(r.reason.find("(0018,1074)"), std::string::npos);
}

TEST(DicomTime, ParsesTmDaDt) {
  EXPECT_DOUBLE_EQ(*io::parseDicomTime("072100.00"), 7 * 3600 + 21 * 60);
  EXPECT_DOUBLE_EQ(*io::parseDicomTime("07:21:30.5"), 7 * 3600 + 21 * 60 + 30.5);
  EXPECT_DOUBLE_EQ(*io::parseDicomTime("0721"), 7 * 3600 + 21 * 60);
  EXPECT_FALSE(io::parseDicomTime("7"));
  EXPECT_FALSE(io::parseDicomTime("256000"));
  EXPECT_EQ(*io::parseDicomDate("19700102"), 1);
  EXPECT_FALSE(io::parseDicomDate("20240230"));
  EXPECT_DOUBLE_EQ(*io::parseDicomDateTime("19700102000010+0100"), 86410.0);
}
