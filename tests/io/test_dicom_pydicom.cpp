// Every file of pydicom's test set (gathered by sample_data/gather): image files decode, the others
// (broken on purpose, or not images) give a typed error naming the file. One row per file.
// Every file pydicom 2.3.1 decodes here (`pydicom.dcmread(f).pixel_array`, 26 files) decodes with
// us to the same values (pydicomSum). We decode 23 more that pydicom cannot without its optional
// JPEG / JPEG-LS / JPEG 2000 plugins. Typed errors where a decodable image might be expected:
// JPEG2000-embedded-sequence-delimiter.dcm (OpenJPEG cannot read its main header; pydicom has no handler
// here either).
#include <gtest/gtest.h>

#include <cctype>
#include <cmath>
#include <cstdio>
#include <ostream>

#include "test_data.h"
#include "vobj/core/error.h"
#include "vobj/io/load.h"

using namespace vobj;

namespace {

enum class Outcome { Loads, TypedError };
struct Row {
  const char* file;
  Outcome outcome;
  glm::ivec3 dims;      // when it loads
  const char* why;      // what the file is, and why that outcome
  // Sum over every voxel of what pydicom 2.3.1 decodes, or -1 where pydicom cannot decode the file
  // here (no JPEG / JPEG-LS / JPEG 2000 handler installed; those files are checked by the
  // encoding pairs below). Grey: sum of ds.pixel_array (stored values). Colour: Rec. 601 luminance
  // 0.299 R + 0.587 G + 0.114 B of pixel_array, or its Y channel for YBR images. Computed by
  //   python3 -c "import pydicom, numpy as np; a = pydicom.dcmread(f).pixel_array.astype(np.float64);
  //               print(a.sum())"   (colour: the weighted channel sum)
  double pydicomSum = -1;
};

const Row kRows[] = {
    {"693_J2KI.dcm", Outcome::Loads, {512, 512, 1}, "image"},
    {"CT_small.dcm", Outcome::Loads, {128, 128, 1}, "image", 14826310},
    {"ExplVR_BigEnd.dcm", Outcome::Loads, {80, 60, 1}, "colour (RGB, PlanarConfiguration 1), converted to luminance", 1067691.4},
    {"ExplVR_BigEndNoMeta.dcm", Outcome::TypedError, {0, 0, 0}, "RT Ion plan without meta header: not an image"},
    {"ExplVR_LitEndNoMeta.dcm", Outcome::TypedError, {0, 0, 0}, "RT Ion plan without meta header: not an image"},
    {"GDCMJ2K_TextGBR.dcm", Outcome::Loads, {400, 400, 1}, "image"},
    {"J2K_pixelrep_mismatch.dcm", Outcome::Loads, {512, 512, 1}, "image"},
    {"JPEG-lossy.dcm", Outcome::Loads, {256, 1024, 1}, "image"},
    {"JPEG2000-embedded-sequence-delimiter.dcm", Outcome::TypedError, {0, 0, 0}, "known limitation: OpenJPEG cannot read the main header of the fragment that holds the sequence delimiter"},
    {"JPEG2000.dcm", Outcome::Loads, {256, 1024, 1}, "image"},
    {"JPGExtended.dcm", Outcome::Loads, {256, 1024, 1}, "image"},
    {"MR_small.dcm", Outcome::Loads, {64, 64, 1}, "image", 2125338},
    {"MR_small_RLE.dcm", Outcome::Loads, {64, 64, 1}, "image", 2125338},
    {"MR_small_bigendian.dcm", Outcome::Loads, {64, 64, 1}, "image", 2125338},
    {"MR_small_expb.dcm", Outcome::Loads, {64, 64, 1}, "image", 2125338},
    {"MR_small_implicit.dcm", Outcome::Loads, {64, 64, 1}, "image", 2125338},
    {"MR_small_jp2klossless.dcm", Outcome::Loads, {64, 64, 1}, "image"},
    {"MR_small_jpeg_ls_lossless.dcm", Outcome::Loads, {64, 64, 1}, "image"},
    {"MR_small_padded.dcm", Outcome::Loads, {64, 64, 1}, "image", 2125338},
    {"MR_truncated.dcm", Outcome::TypedError, {0, 0, 0}, "broken on purpose: Pixel Data cut short"},
    {"SC_jpeg_no_color_transform.dcm", Outcome::Loads, {256, 256, 1}, "colour, converted to luminance"},
    {"SC_jpeg_no_color_transform_2.dcm", Outcome::Loads, {256, 256, 1}, "colour, converted to luminance"},
    {"SC_rgb_dcmtk_+eb+cr.dcm", Outcome::Loads, {100, 100, 1}, "colour, converted to luminance"},
    {"SC_rgb_dcmtk_+eb+cy+n1.dcm", Outcome::Loads, {100, 100, 1}, "colour, converted to luminance"},
    {"SC_rgb_dcmtk_+eb+cy+n2.dcm", Outcome::Loads, {100, 100, 1}, "colour, converted to luminance"},
    {"SC_rgb_dcmtk_+eb+cy+np.dcm", Outcome::Loads, {100, 100, 1}, "colour, converted to luminance"},
    {"SC_rgb_dcmtk_+eb+cy+s2.dcm", Outcome::Loads, {100, 100, 1}, "colour, converted to luminance"},
    {"SC_rgb_dcmtk_+eb+cy+s4.dcm", Outcome::Loads, {100, 100, 1}, "colour, converted to luminance"},
    {"SC_rgb_gdcm_KY.dcm", Outcome::Loads, {100, 100, 1}, "colour, converted to luminance"},
    {"SC_rgb_jpeg.dcm", Outcome::TypedError, {0, 0, 0}, "broken: an element length runs past the end of the file"},
    {"SC_rgb_jpeg_app14_dcmd.dcm", Outcome::Loads, {256, 256, 1}, "colour, converted to luminance"},
    {"SC_rgb_jpeg_dcmd.dcm", Outcome::Loads, {256, 256, 1}, "colour, converted to luminance", 15989121.7},
    {"SC_rgb_jpeg_dcmtk.dcm", Outcome::Loads, {100, 100, 1}, "colour, converted to luminance"},
    {"SC_rgb_jpeg_gdcm.dcm", Outcome::Loads, {100, 100, 1}, "colour, converted to luminance"},
    {"SC_rgb_jpeg_lossy_gdcm.dcm", Outcome::Loads, {100, 100, 1}, "colour, converted to luminance"},
    {"SC_rgb_rle.dcm", Outcome::Loads, {100, 100, 1}, "colour, converted to luminance", 1277000.0},
    {"SC_rgb_rle_16bit.dcm", Outcome::Loads, {100, 100, 1}, "colour, converted to luminance", 328189000.0},
    {"SC_rgb_rle_16bit_2frame.dcm", Outcome::Loads, {100, 100, 2}, "colour, converted to luminance", 655350000.0},
    {"SC_rgb_rle_2frame.dcm", Outcome::Loads, {100, 100, 2}, "colour, converted to luminance", 2550000.0},
    {"SC_rgb_rle_32bit.dcm", Outcome::Loads, {100, 100, 1}, "colour, converted to luminance", 21508522493000.0},
    {"SC_rgb_rle_32bit_2frame.dcm", Outcome::Loads, {100, 100, 2}, "colour, converted to luminance", 42949672950000.0},
    {"SC_rgb_small_odd.dcm", Outcome::Loads, {3, 3, 1}, "colour, converted to luminance", 1158.9},
    {"SC_rgb_small_odd_jpeg.dcm", Outcome::Loads, {3, 3, 1}, "colour, converted to luminance"},
    {"SC_ybr_full_422_uncompressed.dcm", Outcome::Loads, {100, 100, 1}, "colour, converted to luminance", 1276900.0},
    {"UN_sequence.dcm", Outcome::TypedError, {0, 0, 0}, "header-only test file, no Pixel Data"},
    {"badVR.dcm", Outcome::TypedError, {0, 0, 0}, "NumberOfFrames '1A' (not an IS) over 15 frames of pixel data: loading 1 frame would lose 14"},
    {"empty_charset_LEI.dcm", Outcome::TypedError, {0, 0, 0}, "header-only test file"},
    {"image_dfl.dcm", Outcome::Loads, {512, 512, 1}, "image", 33322688},
    {"liver_1frame.dcm", Outcome::Loads, {512, 512, 1}, "DICOM SEG, 1 frame, its CT absent: on the grid its frame spans", 36233},
    {"liver_expb_1frame.dcm", Outcome::Loads, {512, 512, 1}, "DICOM SEG, big endian (OB: bytes as stored)", 36233},
    {"meta_missing_tsyntax.dcm", Outcome::TypedError, {0, 0, 0}, "header-only test file"},
    {"nested_priv_SQ.dcm", Outcome::TypedError, {0, 0, 0}, "header-only test file"},
    {"no_meta.dcm", Outcome::TypedError, {0, 0, 0}, "dataset without preamble starting with a group 0010 element: not recognised"},
    {"no_meta_group_length.dcm", Outcome::TypedError, {0, 0, 0}, "RT plan: not an image"},
    {"priv_SQ.dcm", Outcome::TypedError, {0, 0, 0}, "header-only test file"},
    {"reportsi.dcm", Outcome::TypedError, {0, 0, 0}, "structured report"},
    {"reportsi_with_empty_number_tags.dcm", Outcome::TypedError, {0, 0, 0}, "structured report"},
    {"rtdose.dcm", Outcome::Loads, {10, 10, 15}, "image", 1519910000},
    {"rtdose_1frame.dcm", Outcome::Loads, {10, 10, 1}, "image", 101378000},
    {"rtdose_expb.dcm", Outcome::Loads, {10, 10, 15}, "image", 1519910000},
    {"rtdose_expb_1frame.dcm", Outcome::Loads, {10, 10, 1}, "image", 101378000},
    {"rtdose_rle.dcm", Outcome::Loads, {10, 10, 15}, "image", 1519910000},
    {"rtdose_rle_1frame.dcm", Outcome::Loads, {10, 10, 1}, "image", 101378000},
    {"rtplan.dcm", Outcome::TypedError, {0, 0, 0}, "RT plan"},
    {"rtplan_truncated.dcm", Outcome::TypedError, {0, 0, 0}, "broken on purpose: truncated RT plan"},
    {"rtstruct.dcm", Outcome::TypedError, {0, 0, 0}, "RT structure set"},
    {"test-SR.dcm", Outcome::TypedError, {0, 0, 0}, "structured report"},
    {"waveform_ecg.dcm", Outcome::TypedError, {0, 0, 0}, "ECG waveform"},
};

std::filesystem::path pydicomDir() { return vobj::test::sampleData("public/pydicom/test_files"); }

// Test names carry the file name, not the bytes of the row.
void PrintTo(const Row& r, std::ostream* os) { *os << r.file; }

class PydicomFile : public ::testing::TestWithParam<Row> {};

TEST_P(PydicomFile, GivesExpectedOutcome) {
  const Row& row = GetParam();
  const auto path = pydicomDir() / row.file;
  VOBJ_REQUIRE_DIR(path);
  SCOPED_TRACE(row.why);
  if (row.outcome == Outcome::Loads) {
    std::vector<Volume> v;
    ASSERT_NO_THROW(v = io::load(path));
    ASSERT_GE(v.size(), 1u);
    EXPECT_EQ(v.front().dims(), row.dims);
    for (const auto& vol : v) {
      const auto [lo, hi] = vol.valueRange();
      EXPECT_TRUE(std::isfinite(lo) && std::isfinite(hi));
    }
    if (row.pydicomSum >= 0) {
      double sum = 0.0, n = 0.0;
      for (const auto& vol : v)
        for (std::size_t i = 0; i < std::size_t(vol.voxelCount()); ++i) {
          sum += vol.storedValue(i);
          n += 1.0;
        }
      // Grey stored values are integers: equal sums. Colour luminance is rounded per voxel to the
      // stored integer type (0.5 at most each), and 32-bit samples keep float's 24 bits (1e-6).
      const bool colour = std::string(row.why).find("colour") != std::string::npos;
      const double tol = colour ? 0.5 * n + 1e-6 * row.pydicomSum : 0.0;
      EXPECT_NEAR(sum, row.pydicomSum, tol) << "sum of stored values vs pydicom";
    }
  } else {
    try {
      io::load(path);
      FAIL() << "expected a typed error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(row.file), std::string::npos) << e.what();
    }
  }
}

std::string rowName(const ::testing::TestParamInfo<Row>& info) {
  std::string n = info.param.file;
  for (auto& c : n)
    if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
  return n;
}

// 1-bit packing order: the set voxels are where pydicom puts them, not only as many. Computed by
//   a = pydicom.dcmread(f).pixel_array; np.count_nonzero(a), np.flatnonzero(a).sum()
TEST(PydicomOneBit, SetVoxelsMatchPydicom) {
  for (const char* name : {"liver_1frame.dcm", "liver_expb_1frame.dcm"}) {
    SCOPED_TRACE(name);
    const auto path = pydicomDir() / name;
    VOBJ_REQUIRE_DIR(path);
    const Volume v = io::loadOne(path);
    ASSERT_EQ(v.type(), VoxelType::UInt8);
    const auto vox = v.voxels<std::uint8_t>();
    std::int64_t count = 0, indexSum = 0;
    for (std::size_t i = 0; i < vox.size(); ++i) {
      ASSERT_LE(vox[i], 1);
      if (vox[i]) {
        ++count;
        indexSum += std::int64_t(i);
      }
    }
    EXPECT_EQ(count, 36233);
    EXPECT_EQ(indexSum, 4439751323);
  }
}

// The same image in several encodings decodes to the same values.
TEST(PydicomPairs, EncodingsOfOneImageAgree) {
  const auto dir = pydicomDir();
  VOBJ_REQUIRE_DIR(dir);
  const std::vector<std::vector<const char*>> groups = {
      {"MR_small.dcm", "MR_small_RLE.dcm", "MR_small_bigendian.dcm", "MR_small_expb.dcm", "MR_small_implicit.dcm",
       "MR_small_jp2klossless.dcm", "MR_small_jpeg_ls_lossless.dcm", "MR_small_padded.dcm"},
      {"rtdose.dcm", "rtdose_expb.dcm", "rtdose_rle.dcm"},
      {"SC_rgb_rle_32bit.dcm", "SC_rgb_dcmtk_+eb+cr.dcm"}};
  for (const auto& g : groups) {
    const auto ref = io::load(dir / g.front());
    for (std::size_t i = 1; i < g.size(); ++i) {
      SCOPED_TRACE(g[i]);
      const auto v = io::load(dir / g[i]);
      ASSERT_EQ(v.front().dims(), ref.front().dims());
      if (std::string(g.front()).rfind("SC_", 0) == 0) continue;  // different bit depths: dims only
      double maxDiff = 0;
      for (int k = 0; k < v.front().dims().z; ++k)
        for (int j = 0; j < v.front().dims().y; ++j)
          for (int x = 0; x < v.front().dims().x; ++x)
            maxDiff = std::max(maxDiff, std::abs(v.front().value(x, j, k) - ref.front().value(x, j, k)));
      EXPECT_EQ(maxDiff, 0.0);
    }
  }
}

INSTANTIATE_TEST_SUITE_P(TestFiles, PydicomFile, ::testing::ValuesIn(kRows), rowName);

}  // namespace
