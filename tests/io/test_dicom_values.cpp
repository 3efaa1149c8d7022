// Values and geometry a radiologist could get silently wrong: 1-bit packing across frames, grid
// frame offsets, padding, rescale type. Files written by the test, every byte known.
#include <gtest/gtest.h>

#include <cstring>

#include "test_dicom_synth.h"
#include "volume_checks.h"
#include "vobj/core/error.h"
#include "vobj/io/dicom.h"
#include "vobj/io/load.h"

using namespace vobj;
using vobj::test::hasWarning;
using vobj::test::freshDir;
using vobj::test::synthDicomBytes;
using vobj::test::SynthSlice;
using vobj::test::writeFile;

namespace {


std::string allWarnings(const VolumeMetadata& md) {
  std::string s;
  for (const auto& w : md.warnings) s += w + "\n";
  return s;
}

constexpr std::uint32_t tag(std::uint16_t g, std::uint16_t e) {
  return (std::uint32_t(g) << 16) | e;
}

}  // namespace

// PS3.5 8.1.1: 1-bit pixels are packed LSB first and frames are not padded to a byte, so frame 1
// of a 3x3 image starts at bit 9, in the middle of the second byte.
TEST(DicomValues, OneBitFramesAreUnpackedAcrossByteBoundaries) {
  const auto dir = freshDir("one_bit_frames");
  // Frame 0 (row-major): 1 0 0 / 0 1 0 / 0 0 1   Frame 1: 0 1 1 / 1 1 1 / 0 0 0
  const int bits[18] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 1, 1, 1, 0, 0, 0};
  std::uint8_t bytes[4] = {0, 0, 0, 0};
  for (int i = 0; i < 18; ++i)
    if (bits[i]) bytes[i / 8] |= std::uint8_t(1u << (i % 8));
  SynthSlice s;
  s.rows = 3;
  s.columns = 3;
  s.frames = 2;
  s.bitsAllocated = 1;
  s.bitsStored = 1;
  s.highBit = 0;
  s.pixelRepresentation = 0;
  s.modality = "SEG";
  s.pixels.resize(2);
  std::memcpy(s.pixels.data(), bytes, 4);
  s.pixelWords = 2;
  writeFile(dir / "seg.dcm", synthDicomBytes(s));
  const Volume v = io::loadOne(dir / "seg.dcm");
  ASSERT_EQ(v.dims(), glm::ivec3(3, 3, 2));
  ASSERT_EQ(v.type(), VoxelType::UInt8);
  for (int k = 0; k < 2; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i)
        EXPECT_EQ(v.value(i, j, k), bits[k * 9 + j * 3 + i]) << i << "," << j << "," << k;
}

TEST(DicomValues, OneBitDataShorterThanItsFramesIsATypedError) {
  const auto dir = freshDir("one_bit_short");
  SynthSlice s;
  s.rows = 4;
  s.columns = 4;
  s.frames = 3;  // 48 bits = 6 bytes needed, 2 written
  s.bitsAllocated = 1;
  s.bitsStored = 1;
  s.highBit = 0;
  s.pixelRepresentation = 0;
  s.pixelWords = 1;
  writeFile(dir / "short.dcm", synthDicomBytes(s));
  try {
    io::load(dir / "short.dcm");
    FAIL() << "expected a typed error";
  } catch (const DicomError& e) {
    EXPECT_NE(std::string(e.what()).find("short.dcm"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("(7FE0,0010)"), std::string::npos) << e.what();
  }
}

// PS3.3 C.8.8.3.2: GridFrameOffsetVector is relative to ImagePositionPatient when its first value
// is 0, and holds z coordinates otherwise. Both encodings of one grid give the same geometry.
TEST(DicomValues, GridFrameOffsetVectorRelativeAndAbsoluteAgree) {
  const auto dir = freshDir("grid_offsets");
  for (const char* offsets : {"0\\2.5\\5", "100\\102.5\\105"}) {
    SCOPED_TRACE(offsets);
    SynthSlice s;
    s.rows = 2;
    s.columns = 2;
    s.frames = 3;
    s.position = "-10\\-20\\100";
    s.extra[tag(0x3004, 0x000C)] = {"DS", offsets};
    writeFile(dir / "dose.dcm", synthDicomBytes(s));
    const Volume v = io::loadOne(dir / "dose.dcm");
    ASSERT_EQ(v.dims(), glm::ivec3(2, 2, 3));
    const dvec3 first = v.worldPosition(dvec3(0, 0, 0)), last = v.worldPosition(dvec3(0, 0, 2));
    EXPECT_NEAR(first.z, 100.0, 1e-9);
    EXPECT_NEAR(last.z, 105.0, 1e-9);
    EXPECT_NEAR(first.x, -10.0, 1e-9);
    EXPECT_NEAR(first.y, -20.0, 1e-9);
  }
}

// Padding keeps its value (as dcm2niix does) and is named in the warnings in stored and physical
// units. With implicit VR the dictionary's US-or-SS comes back as US: a signed image's 63536 is -2000.
TEST(DicomValues, PixelPaddingValueIsReportedSigned) {
  const auto dir = freshDir("padding");
  for (const char* vr : {"SS", "US"}) {
    SCOPED_TRACE(vr);
    SynthSlice s;
    s.intercept = "-1024";
    s.pixels.assign(12, std::uint16_t(std::int16_t(-2000)));
    s.pixels[5] = 1064;  // 40 HU
    s.extra[tag(0x0028, 0x0120)] = {vr, vobj::test::synth::us(std::uint16_t(std::int16_t(-2000)))};
    writeFile(dir / "pad.dcm", synthDicomBytes(s));
    const Volume v = io::loadOne(dir / "pad.dcm");
    EXPECT_TRUE(hasWarning(v.metadata, "PixelPaddingValue -2000 (stored; -3024 physical)"))
        << allWarnings(v.metadata);
    EXPECT_DOUBLE_EQ(v.value(0, 0, 0), -3024.0);
    EXPECT_DOUBLE_EQ(v.value(2, 1, 0), 40.0);
  }
}

// RescaleType US is "unspecified", not a unit: a CT so labelled is not reported in HU.
TEST(DicomValues, RescaleTypeUnspecifiedIsNotAUnit) {
  const auto dir = freshDir("rescale_type");
  SynthSlice s;
  writeFile(dir / "hu.dcm", synthDicomBytes(s));
  EXPECT_EQ(io::loadOne(dir / "hu.dcm").metadata.valueUnit, "HU");
  s.extra[tag(0x0028, 0x1054)] = {"LO", "US"};
  writeFile(dir / "us.dcm", synthDicomBytes(s));
  EXPECT_EQ(io::loadOne(dir / "us.dcm").metadata.valueUnit, "");
}

// WindowCenter/Width are display settings: values are stored * slope + intercept, whatever the window.
TEST(DicomValues, WindowDoesNotChangeValues) {
  const auto dir = freshDir("window");
  SynthSlice s;
  s.slope = "2";
  s.intercept = "-100";
  s.pixels.assign(12, 300);
  s.extra[tag(0x0028, 0x1050)] = {"DS", "40"};
  s.extra[tag(0x0028, 0x1051)] = {"DS", "400"};
  writeFile(dir / "w.dcm", synthDicomBytes(s));
  const Volume v = io::loadOne(dir / "w.dcm");
  EXPECT_DOUBLE_EQ(v.value(1, 1, 0), 500.0);
}

// PlanarConfiguration 0 (R G B R G B ...) and 1 (all R, all G, all B) of one RGB image give the
// same luminance, 0.299 R + 0.587 G + 0.114 B rounded to the stored 8 bits.
TEST(DicomValues, PlanarConfigurationOfColourImages) {
  const auto dir = freshDir("planar");
  const std::uint8_t rgb[4][3] = {{255, 0, 0}, {0, 255, 0}, {0, 0, 255}, {100, 100, 100}};
  const double expected[4] = {76, 150, 29, 100};  // 76.245, 149.685, 29.07, 100
  for (int planar : {0, 1}) {
    SCOPED_TRACE(planar);
    std::uint8_t bytes[12];
    for (int p = 0; p < 4; ++p)
      for (int c = 0; c < 3; ++c) bytes[planar ? c * 4 + p : p * 3 + c] = rgb[p][c];
    SynthSlice s;
    s.rows = 2;
    s.columns = 2;
    s.bitsAllocated = 8;
    s.bitsStored = 8;
    s.highBit = 7;
    s.pixelRepresentation = 0;
    s.photometric = "RGB";
    s.modality = "OT";
    s.pixels.resize(6);
    std::memcpy(s.pixels.data(), bytes, 12);
    s.pixelWords = 6;
    s.extra[tag(0x0028, 0x0002)] = {"US", vobj::test::synth::us(3)};
    s.extra[tag(0x0028, 0x0006)] = {"US", vobj::test::synth::us(std::uint16_t(planar))};
    writeFile(dir / "rgb.dcm", synthDicomBytes(s));
    const Volume v = io::loadOne(dir / "rgb.dcm");
    ASSERT_EQ(v.dims(), glm::ivec3(2, 2, 1));
    for (int p = 0; p < 4; ++p) EXPECT_DOUBLE_EQ(v.value(p % 2, p / 2, 0), expected[p]) << "pixel " << p;
  }
}
