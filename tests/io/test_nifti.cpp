// NIfTI reader and writer: agreement with nibabel on real files, the qform/sform rule, scaling,
// 4D time, round trips and bad input.
#include <dlfcn.h>
#include <gtest/gtest.h>
#include <link.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "test_data.h"
#include "vobj/core/error.h"
#include "vobj/io/nifti.h"

namespace fs = std::filesystem;
using namespace vobj;
using vobj::io::NiftiWriteOptions;
using vobj::io::readNifti;
using vobj::io::writeNifti;

namespace {

// Data folders: tests/support/test_data.h (environment, else the folders CMake configured).
inline fs::path sampleDir(const std::string& sub) { return vobj::test::sampleData(sub); }
inline fs::path sharedDir(const std::string& sub) { return vobj::test::sharedData(sub); }

// RAS affine (nibabel's convention) of a volume whose worldFromVoxel is LPS.
dmat4 rasOf(const Volume& v) {
  dmat4 flip(1.0);
  flip[0][0] = flip[1][1] = -1.0;
  return flip * v.worldFromVoxel();
}

fs::path tempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("vobj_test_nifti_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::vector<char> readAll(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(f), {}};
}
void writeAll(const fs::path& p, const std::vector<char>& bytes) {
  std::ofstream f(p, std::ios::binary);
  f.write(bytes.data(), std::streamsize(bytes.size()));
}
template <class T>
void patch(std::vector<char>& bytes, std::size_t offset, T value) {
  std::memcpy(bytes.data() + offset, &value, sizeof(T));
}

// Expects readNifti(path) to throw IoError whose message names the file and contains `needle`.
void expectIoError(const fs::path& path, const std::string& needle) {
  try {
    readNifti(path);
    ADD_FAILURE() << "no error for " << path;
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(path.filename().string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

Volume rampVolume(glm::ivec3 dims, VoxelType type, const dmat4& m) {
  Volume v(dims, type, m);
  for (std::size_t i = 0; i < std::size_t(v.voxelCount()); ++i)
    v.setStoredValue(i, double((i * 37) % 251) - (type == VoxelType::Int16 ? 100 : 0));
  return v;
}

dmat4 obliqueAffine() {
  // Rotated about an oblique axis, anisotropic, translated far from the origin (LPS).
  return translation({-123.456, 78.9, -301.25}) * rotation({0.3, -0.5, 0.8}, 27.5) * scaling({0.7, 0.9, 2.5});
}

}  // namespace

// Expected values computed with nibabel 5 on Debian 12 (/usr/bin/python3):
//   im = nibabel.load(f); fd = im.get_fdata(dtype=float64)
//   shape = im.shape (padded with 1 to 4-D); affine = im.affine[:3, :] row by row (RAS);
//   slope, inter = im.dataobj.slope, im.dataobj.inter; sum = numpy.nansum(fd);
//   samples = fd[tuple(n * q // 4 for n in im.shape)] for q = 1, 2, 3.
struct NibabelCase {
  const char* file;
  int shape[4];
  double affine[12];
  double slope, inter, sum;
  double samples[3];
};
const NibabelCase kNibabel[] = {
    {"mricron/AICHAmc.nii.gz",
     {91, 109, 91, 1},
     {-2, 0, 0, 90, 0, 2, 0, -126, 0, 0, 2, -72},
     1.0,
     0.0,
     12270913,
     {0, 0, 0}},
    {"mricron/HarvardOxford-cort-maxprob-thr0-1mm.nii.gz",
     {182, 218, 182, 1},
     {-1, 0, 0, 90, 0, 1, 0, -126, 0, 0, 1, -72},
     1.0,
     0.0,
     32581128,
     {23, 0, 0}},
    {"mricron/JHU-WhiteMatter-labels-1mm.nii.gz",
     {182, 218, 182, 1},
     {1, 0, 0, -91, 0, 1, 0, -126, 0, 0, 1, -72},
     1.0,
     0.0,
     3384687,
     {0, 6, 0}},
    {"mricron/JHU-WhiteMatter-labels-2mm.nii.gz",
     {91, 109, 91, 1},
     {2, 0, 0, -90, 0, 2, 0, -126, 0, 0, 2, -72},
     1.0,
     0.0,
     420763,
     {0, 6, 0}},
    {"mricron/aal.nii.gz",
     {181, 217, 181, 1},
     {1, 0, 0, -90, 0, 1, 0, -125, 0, 0, 1, -71},
     1.0,
     0.0,
     76656511,
     {91, 0, 0}},
    {"mricron/brodmann.nii.gz",
     {181, 217, 181, 1},
     {1, 0, 0, -90, 0, 1, 0, -125, 0, 0, 1, -71},
     1.0,
     0.0,
     33673306,
     {19, 0, 0}},
    {"mricron/ch2.nii.gz",
     {181, 217, 181, 1},
     {1, 0, 0, -90, 0, 1, 0, -125, 0, 0, 1, -71},
     1.0,
     0.0,
     317151210,
     {76, 33, 77}},
    {"mricron/ch2bet.nii.gz",
     {181, 217, 181, 1},
     {1, 0, 0, -90, 0, 1, 0, -125, 0, 0, 1, -71},
     1.0,
     0.0,
     158526435,
     {76, 33, 0}},
    {"mricron/ch2better.nii.gz",
     {301, 370, 316, 1},
     {0.5, 0, 0, -75, 0, 0.5, 0, -107, 0, 0, 0.5, -69.5},
     1.0,
     0.0,
     1222013263,
     {87, 62, 0}},
    {"mricron/inia19-NeuroMaps.nii.gz",
     {168, 206, 128, 1},
     {0.5, 0, 0, -42, 0, 0.5, 0, -57.5, 0, 0, 0.5, -30},
     1.0,
     0.0,
     502525881,
     {0, 1497, 0}},
    {"mricron/inia19-t1-brain.nii.gz",
     {168, 206, 128, 1},
     {0.5, 0, 0, -42, 0, 0.5, 0, -57.5, 0, 0, 0.5, -30},
     1.0,
     0.0,
     75356682.643190384,
     {0, 88.773689270019531, 0}},
    {"mricron/jhu189.nii.gz",
     {157, 189, 136, 1},
     {-1, 0, 0, 78, 0, 1, 0, -112, 0, 0, 1, -50},
     1.0,
     0.0,
     106507886,
     {50, 0, 0}},
    {"mricron/natbrainlab.nii.gz",
     {157, 189, 136, 1},
     {-1, 0, 0, 78, 0, 1, 0, -112, 0, 0, 1, -50},
     1.0,
     0.0,
     23517800,
     {0, 0, 0}},
    {"nibabel/anatomical.nii",
     {33, 41, 25, 1},
     {-2, 0, 0, 32, 0, 2, 0, -40, 0, 0, 2, -16},
     1.0,
     0.0,
     284166082,
     {10447, 11881, 9094}},
    {"nibabel/example4d.nii.gz",
     {128, 96, 24, 2},
     {-2, 6.7147156535937462e-19, 9.0810245110817154e-18, 117.8551025390625, -6.7147156535937462e-19,
      1.9737114906311035, -0.35552823543548584, -35.722942352294922, 8.2554808889609302e-18,
      0.32320761680603027, 2.1710817813873291, -7.2487983703613281},
     1.0,
     0.0,
     101985356,
     {46, 266, 0}},
    {"nibabel/example_nifti2.nii.gz",
     {32, 20, 12, 2},
     {-2, 6.7147156535937462e-19, 9.0810245110817154e-18, 117.8551025390625, -6.7147156535937462e-19,
      1.9737114906311035, -0.35552823543548584, -35.722942352294922, 8.2554808889609302e-18,
      0.32320761680603027, 2.1710817813873291, -7.2487983703613281},
     1.0,
     0.0,
     6926802,
     {361, 266, 475}},
    {"nibabel/functional.nii",
     {17, 21, 3, 20},
     {-4, 0, 0, 32, 0, 4, 0, -40, 0, 0, 8, 0},
     0.07540696859359741,
     3100.76171875,
     77913290.362923622,
     {3698.2111309170723, 3937.2512213587761, 3745.8683350682259}},
    {"nibabel/reoriented_anat_moved.nii",
     {21, 26, 22, 1},
     {4, 0, 0, -35.297897338867188, 0, 4, 0, -47.977584838867188, 0, 0, 4, -27.599409103393555},
     1.0,
     0.0,
     32739769.449157715,
     {6892.01513671875, 8117.22021484375, 8715.93359375}},
    {"nibabel/resampled_anat_moved.nii",
     {17, 21, 3, 1},
     {-4, 0, 0, 32, 0, 4, 0, -40, 0, 0, 8, 0},
     1.0,
     0.0,
     7749957.0986633301,
     {8883.751953125, 10849.904296875, 7368.74560546875}},
    {"nibabel/standard.nii.gz",
     {4, 5, 7, 1},
     {1, 0, 0, 0, 0, 3, 0, 0, 0, 0, 2, 0},
     1.0,
     0.0,
     7650,
     {255, 0, 0}},
};

TEST(NiftiRead, AgreesWithNibabelOnPublicFiles) {
  VOBJ_REQUIRE_DIR(sampleDir("public/nibabel"));
  int checked = 0;
  for (const NibabelCase& c : kNibabel) {
    const fs::path path = sampleDir("public") / c.file;
    if (!fs::exists(path)) continue;
    SCOPED_TRACE(c.file);
    const std::vector<Volume> vols = readNifti(path);
    ASSERT_EQ(int(vols.size()), c.shape[3]);
    double sum = 0;
    for (int t = 0; t < c.shape[3]; ++t) {
      const Volume& v = vols[t];
      EXPECT_EQ(v.dims(), glm::ivec3(c.shape[0], c.shape[1], c.shape[2]));
      EXPECT_EQ(v.metadata.timeIndex, t);
      EXPECT_EQ(v.metadata.timeCount, c.shape[3]);
      const dmat4 ras = rasOf(v);
      for (int r = 0; r < 3; ++r)
        for (int col = 0; col < 4; ++col)
          EXPECT_NEAR(ras[col][r], c.affine[4 * r + col], 1e-5) << "row " << r << " col " << col;
      for (int k = 0; k < c.shape[2]; ++k)
        for (int j = 0; j < c.shape[1]; ++j)
          for (int i = 0; i < c.shape[0]; ++i) {
            const double x = v.value(i, j, k);
            if (!std::isnan(x)) sum += x;
          }
    }
    EXPECT_NEAR(sum, c.sum, 1e-9 * std::abs(c.sum) + 1e-6);
    for (int q = 1; q <= 3; ++q) {
      const int t = c.shape[3] * q / 4;
      const double x = vols[t].value(c.shape[0] * q / 4, c.shape[1] * q / 4, c.shape[2] * q / 4);
      EXPECT_NEAR(x, c.samples[q - 1], 1e-4 * std::abs(c.samples[q - 1]) + 1e-9) << "sample " << q;
    }
    if (c.slope != 1.0 || c.inter != 0.0) {
      // Integer data keeps its type, the scaling goes to the rescale fields.
      EXPECT_EQ(vols[0].type(), VoxelType::Int16);
      EXPECT_NEAR(vols[0].rescaleSlope, c.slope, 1e-12);
      EXPECT_NEAR(vols[0].rescaleIntercept, c.inter, 1e-12);
    }
    ++checked;
  }
  EXPECT_GE(checked, 8) << "expected most gathered nibabel/mricron files to be present";
}

TEST(NiftiRead, TimeValuesFromPixdim4AndUnits) {
  const fs::path path = sampleDir("public/nibabel/functional.nii");
  VOBJ_REQUIRE_DIR(path);
  // nibabel: pixdim[4] = 2.0, xyzt_units = ('mm', 'sec'), toffset = 0.
  const auto vols = readNifti(path);
  ASSERT_EQ(vols.size(), 20u);
  for (int t = 0; t < 20; ++t) {
    ASSERT_TRUE(vols[t].metadata.timeValueMs.has_value());
    EXPECT_DOUBLE_EQ(*vols[t].metadata.timeValueMs, 2000.0 * t);
  }
}

TEST(NiftiRead, Nifti2MatchesNibabelGeometry) {
  const fs::path path = sampleDir("public/nibabel/example_nifti2.nii.gz");
  VOBJ_REQUIRE_DIR(path);
  const auto vols = readNifti(path);
  ASSERT_EQ(vols.size(), 2u);
  EXPECT_EQ(vols[0].type(), VoxelType::Int16);
  // The sform of this file has an oblique y/z plane: spacing is (2, 2, 2.2) along the columns.
  EXPECT_NEAR(vols[0].spacing().z, 2.2, 1e-5);
}

// The rule: sform when sform_code > 0, else qform when qform_code > 0, else a centred fallback.
TEST(NiftiRead, SformPreferredOverDisagreeingQform) {
  // jhu189.nii.gz: qform (code 2) is the identity at the origin, sform (code 2) flips x and puts
  // the origin at (78, -112, -50) RAS. nibabel uses the sform; ITK 5.2 uses the qform.
  const fs::path path = sampleDir("public/mricron/jhu189.nii.gz");
  VOBJ_REQUIRE_DIR(path);
  const auto vols = readNifti(path);
  const dmat4 ras = rasOf(vols[0]);
  EXPECT_NEAR(ras[0][0], -1.0, 1e-12);
  EXPECT_NEAR(ras[3][0], 78.0, 1e-12);
  EXPECT_NEAR(ras[3][1], -112.0, 1e-12);
  EXPECT_NEAR(ras[3][2], -50.0, 1e-12);
  ASSERT_FALSE(vols[0].metadata.warnings.empty());
  EXPECT_NE(vols[0].metadata.warnings[0].find("sform used"), std::string::npos);
}

TEST(NiftiRead, QformAndFallbackRules) {
  const fs::path dir = tempDir("rule");
  // Written with sform == qform (code 1 each), then patched.
  const dmat4 lps = translation({10, 20, 30}) * rotation({0, 0, 1}, 30) * scaling({1.5, 2.0, 3.0});
  Volume v = rampVolume({6, 5, 4}, VoxelType::Int16, lps);
  const fs::path base = dir / "base.nii";
  writeNifti(v, base);
  std::vector<char> bytes = readAll(base);

  // 1. sform_code 0, sform rows garbage: the qform must be used.
  {
    std::vector<char> b = bytes;
    patch<std::int16_t>(b, 254, 0);
    for (int i = 0; i < 12; ++i) patch<float>(b, 280 + 4 * i, 999.0f);
    writeAll(dir / "qform.nii", b);
    const auto r = readNifti(dir / "qform.nii");
    for (int c = 0; c < 4; ++c)
      for (int row = 0; row < 3; ++row) EXPECT_NEAR(r[0].worldFromVoxel()[c][row], lps[c][row], 2e-5);
    EXPECT_TRUE(r[0].metadata.warnings.empty());
  }
  // 2. sform_code 1 with a different origin than the qform: sform wins, with a warning.
  {
    std::vector<char> b = bytes;
    patch<float>(b, 280 + 12, -10.0f - 5.0f);  // srow_x[3] is RAS x = -(LPS x) -> moved by 5 mm
    writeAll(dir / "both.nii", b);
    const auto r = readNifti(dir / "both.nii");
    EXPECT_NEAR(r[0].worldFromVoxel()[3][0], 15.0, 1e-5);
    ASSERT_EQ(r[0].metadata.warnings.size(), 1u);
    EXPECT_NE(r[0].metadata.warnings[0].find("disagree"), std::string::npos);
  }
  // 3. Both codes 0: diag(-dx, dy, dz) centred on the grid (RAS), and a warning.
  {
    std::vector<char> b = bytes;
    patch<std::int16_t>(b, 252, 0);
    patch<std::int16_t>(b, 254, 0);
    writeAll(dir / "none.nii", b);
    const auto r = readNifti(dir / "none.nii");
    const dmat4 ras = rasOf(r[0]);
    EXPECT_NEAR(ras[0][0], -1.5, 1e-6);
    EXPECT_NEAR(ras[1][1], 2.0, 1e-6);
    EXPECT_NEAR(ras[2][2], 3.0, 1e-6);
    // Centre voxel ((n - 1) / 2) at the origin.
    const dvec3 centre = transformPoint(ras, dvec3(2.5, 2.0, 1.5));
    EXPECT_NEAR(glm::length(centre), 0.0, 1e-9);
    ASSERT_EQ(r[0].metadata.warnings.size(), 1u);
  }
  // 4. qform with qfac = -1 (pixdim[0]) mirrors the third axis.
  {
    const dmat4 mirrored = lps * scaling({1, 1, -1});
    Volume m = rampVolume({6, 5, 4}, VoxelType::Int16, mirrored);
    writeNifti(m, dir / "mirror.nii");
    std::vector<char> b = readAll(dir / "mirror.nii");
    float qfac;
    std::memcpy(&qfac, b.data() + 76, 4);
    EXPECT_EQ(qfac, -1.0f);
    patch<std::int16_t>(b, 254, 0);  // force the qform path
    writeAll(dir / "mirror_q.nii", b);
    const auto r = readNifti(dir / "mirror_q.nii");
    for (int c = 0; c < 4; ++c)
      for (int row = 0; row < 3; ++row) EXPECT_NEAR(r[0].worldFromVoxel()[c][row], mirrored[c][row], 2e-5);
  }
}

TEST(NiftiRoundTrip, ObliqueAffineIdenticalVoxelsAndGeometry) {
  const fs::path dir = tempDir("roundtrip");
  const dmat4 m = obliqueAffine();
  for (VoxelType type : {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16, VoxelType::Float32}) {
    Volume v = rampVolume({7, 6, 5}, type, m);
    v.rescaleSlope = type == VoxelType::Float32 ? 1.0 : 0.5;
    v.rescaleIntercept = type == VoxelType::Float32 ? 0.0 : -1024.0;
    v.metadata.seriesDescription = "oblique ramp";
    for (const char* name : {"a.nii", "a.nii.gz", "a.hdr"}) {
      for (int version : {1, 2}) {
        SCOPED_TRACE(std::string(toString(type)) + " " + name + " v" + std::to_string(version));
        const fs::path p = dir / (std::to_string(version) + name);
        writeNifti(v, p, NiftiWriteOptions{version, 6});
        const auto r = readNifti(p);
        ASSERT_EQ(r.size(), 1u);
        ASSERT_EQ(r[0].type(), type);
        ASSERT_EQ(r[0].dims(), v.dims());
        EXPECT_TRUE(std::equal(v.rawBytes().begin(), v.rawBytes().end(), r[0].rawBytes().begin()));
        EXPECT_EQ(r[0].rescaleSlope, v.rescaleSlope);
        EXPECT_EQ(r[0].rescaleIntercept, v.rescaleIntercept);
        EXPECT_EQ(r[0].metadata.seriesDescription, "oblique ramp");
        EXPECT_TRUE(r[0].metadata.warnings.empty());
        // NIfTI-2 stores the sform in double: identical to 1e-6 mm. NIfTI-1 stores float32, whose
        // rounding is 6e-8 relative: 1e-6 relative to each entry's magnitude.
        for (int c = 0; c < 4; ++c)
          for (int row = 0; row < 3; ++row) {
            const double want = m[c][row], got = r[0].worldFromVoxel()[c][row];
            EXPECT_NEAR(got, want, version == 2 ? 1e-6 : 1e-6 * std::max(1.0, std::abs(want)));
          }
      }
    }
  }
}

TEST(NiftiRoundTrip, ShearedAffineKeptInSform) {
  // A gantry-tilted CT: slices sheared along y by tan(18.5 deg). The qform cannot hold a shear.
  const fs::path dir = tempDir("shear");
  dmat4 m = scaling({0.5, 0.5, 2.0});
  m[2][1] = 2.0 * std::tan(18.5 * 3.14159265358979 / 180.0);
  Volume v = rampVolume({4, 4, 3}, VoxelType::Int16, m);
  writeNifti(v, dir / "tilt.nii", NiftiWriteOptions{2, 6});
  const std::vector<char> b = readAll(dir / "tilt.nii");
  std::int32_t qcode, scode;
  std::memcpy(&qcode, b.data() + 344, 4);
  std::memcpy(&scode, b.data() + 348, 4);
  EXPECT_EQ(qcode, 0);
  EXPECT_EQ(scode, 1);
  const auto r = readNifti(dir / "tilt.nii");
  for (int c = 0; c < 4; ++c)
    for (int row = 0; row < 3; ++row) EXPECT_NEAR(r[0].worldFromVoxel()[c][row], m[c][row], 1e-12);
}

TEST(NiftiRoundTrip, FourDimensionalSeriesKeepsOrderAndTime) {
  const fs::path dir = tempDir("4d");
  std::vector<Volume> series;
  for (int t = 0; t < 3; ++t) {
    Volume v({3, 2, 2}, VoxelType::Float32, obliqueAffine());
    for (std::size_t i = 0; i < 12; ++i) v.setStoredValue(i, 100.0 * t + double(i) + 0.25);
    v.metadata.timeValueMs = 40.0 * t + 10.0;
    series.push_back(std::move(v));
  }
  writeNifti(series, dir / "cine.nii.gz");
  const auto r = readNifti(dir / "cine.nii.gz");
  ASSERT_EQ(r.size(), 3u);
  for (int t = 0; t < 3; ++t) {
    EXPECT_EQ(r[t].metadata.timeIndex, t);
    EXPECT_EQ(r[t].metadata.timeCount, 3);
    ASSERT_TRUE(r[t].metadata.timeValueMs.has_value());
    EXPECT_NEAR(*r[t].metadata.timeValueMs, 40.0 * t + 10.0, 1e-4);
    EXPECT_FLOAT_EQ(float(r[t].value(2, 1, 1)), float(100.0 * t + 11.25));
  }
}

// readNiftiInfo (what `vobj info` shows) describes exactly what readNifti returns, refuses the
// same headers with the same message, and reads no voxel: a .nii.gz whose compressed voxels are
// cut off still has its header described, while readNifti reports the truncation.
TEST(NiftiRead, InfoIsReadNiftiWithoutTheVoxels) {
  const fs::path dir = tempDir("info");
  std::vector<Volume> series;
  for (int t = 0; t < 3; ++t) {
    Volume v({40, 30, 20}, VoxelType::Int16, obliqueAffine());
    for (std::size_t i = 0; i < std::size_t(v.voxelCount()); ++i) {
      std::uint32_t h = std::uint32_t(i) * 2654435761u ^ std::uint32_t(t) * 97u;  // a hash: gzip cannot shrink it
      h ^= h >> 15;
      h *= 2246822519u;
      h ^= h >> 13;
      v.setStoredValue(i, double(h % 3001u));
    }
    v.rescaleSlope = 0.5;
    v.rescaleIntercept = -100.0;
    v.metadata.timeValueMs = 40.0 * t + 10.0;
    v.metadata.seriesDescription = "cine";
    series.push_back(std::move(v));
  }
  writeNifti(series, dir / "cine.nii.gz");
  const auto full = readNifti(dir / "cine.nii.gz");
  const auto info = vobj::io::readNiftiInfo(dir / "cine.nii.gz");
  ASSERT_EQ(info.size(), full.size());
  for (std::size_t t = 0; t < full.size(); ++t) {
    EXPECT_EQ(info[t].dims, full[t].dims());
    EXPECT_EQ(info[t].type, full[t].type());
    EXPECT_EQ(info[t].worldFromVoxel, full[t].worldFromVoxel());
    EXPECT_EQ(info[t].rescaleSlope, full[t].rescaleSlope);
    EXPECT_EQ(info[t].rescaleIntercept, full[t].rescaleIntercept);
    EXPECT_EQ(info[t].metadata.timeIndex, full[t].metadata.timeIndex);
    EXPECT_EQ(info[t].metadata.timeCount, 3);
    EXPECT_EQ(info[t].metadata.timeValueMs, full[t].metadata.timeValueMs);
    EXPECT_EQ(info[t].metadata.seriesDescription, "cine");
    EXPECT_EQ(info[t].metadata.warnings, full[t].metadata.warnings);
  }
  // The voxels compress badly (a hash), so half the file is far past the header.
  const std::vector<char> gz = readAll(dir / "cine.nii.gz");
  ASSERT_GT(gz.size(), 20000u);
  writeAll(dir / "cut.nii.gz", std::vector<char>(gz.begin(), gz.begin() + std::ptrdiff_t(gz.size() / 2)));
  EXPECT_THROW(readNifti(dir / "cut.nii.gz"), IoError);
  const auto cut = vobj::io::readNiftiInfo(dir / "cut.nii.gz");
  ASSERT_EQ(cut.size(), 3u);
  EXPECT_EQ(cut[2].dims, glm::ivec3(40, 30, 20));
  // A header readNifti refuses is refused alike.
  writeNifti(series[0], dir / "one.nii");
  std::vector<char> bad = readAll(dir / "one.nii");
  std::memcpy(bad.data() + 344, "xyz\0", 4);
  writeAll(dir / "magic.nii", bad);
  std::string a, b;
  try {
    readNifti(dir / "magic.nii");
  } catch (const IoError& e) {
    a = e.what();
  }
  try {
    vobj::io::readNiftiInfo(dir / "magic.nii");
  } catch (const IoError& e) {
    b = e.what();
  }
  EXPECT_FALSE(a.empty());
  EXPECT_EQ(a, b);
}

TEST(NiftiRead, ScaledIntegerAndFloatData) {
  const fs::path dir = tempDir("scale");
  Volume v({4, 3, 2}, VoxelType::Int16, dmat4(1.0));
  for (std::size_t i = 0; i < 24; ++i) v.setStoredValue(i, double(i) - 12);
  v.rescaleSlope = 2.5;
  v.rescaleIntercept = -1000;
  writeNifti(v, dir / "s.nii");
  auto r = readNifti(dir / "s.nii");
  EXPECT_EQ(r[0].type(), VoxelType::Int16);
  EXPECT_DOUBLE_EQ(r[0].value(3, 2, 1), 11 * 2.5 - 1000);
  // Float data with a slope in the header: scaling applied into the float values.
  std::vector<char> b = readAll(dir / "s.nii");
  Volume f({4, 3, 2}, VoxelType::Float32, dmat4(1.0));
  for (std::size_t i = 0; i < 24; ++i) f.setStoredValue(i, double(i) * 0.5);
  writeNifti(f, dir / "f.nii");
  b = readAll(dir / "f.nii");
  patch<float>(b, 112, 4.0f);
  patch<float>(b, 116, 1.0f);
  writeAll(dir / "f2.nii", b);
  r = readNifti(dir / "f2.nii");
  EXPECT_EQ(r[0].type(), VoxelType::Float32);
  EXPECT_EQ(r[0].rescaleSlope, 1.0);
  EXPECT_FLOAT_EQ(float(r[0].value(3, 2, 1)), float(23 * 0.5 * 4 + 1));
  // scl_slope 0 means unscaled.
  patch<float>(b, 112, 0.0f);
  writeAll(dir / "f3.nii", b);
  r = readNifti(dir / "f3.nii");
  EXPECT_FLOAT_EQ(float(r[0].value(3, 2, 1)), 11.5f);
  // int32 datatype (8) becomes float32 with the scaling applied.
  std::vector<char> i32(352 + 24 * 4, 0);
  std::memcpy(i32.data(), b.data(), 352);
  patch<std::int16_t>(i32, 70, 8);
  patch<std::int16_t>(i32, 72, 32);
  patch<float>(i32, 112, 3.0f);
  for (int i = 0; i < 24; ++i) patch<std::int32_t>(i32, 352 + 4 * i, 100000 + i);
  writeAll(dir / "i32.nii", i32);
  r = readNifti(dir / "i32.nii");
  EXPECT_EQ(r[0].type(), VoxelType::Float32);
  EXPECT_DOUBLE_EQ(r[0].value(1, 0, 0), 300003.0 + 1.0);
}

TEST(NiftiRead, BigEndianFile) {
  // nibabel's anatomical.nii is big endian (">i2"); the nibabel test above checks its values.
  const fs::path path = sampleDir("public/nibabel/anatomical.nii");
  VOBJ_REQUIRE_DIR(path);
  const auto v = readNifti(path);
  EXPECT_EQ(v[0].value(0, 0, 0), 10712.0);  // nibabel: fd.flat[0]
}

TEST(NiftiBadInput, TypedErrorsNamingTheFile) {
  const fs::path dir = tempDir("bad");
  Volume v = rampVolume({16, 16, 8}, VoxelType::Int16, dmat4(1.0));
  writeNifti(v, dir / "good.nii");
  writeNifti(v, dir / "good.nii.gz");
  const std::vector<char> good = readAll(dir / "good.nii");

  expectIoError(dir / "absent.nii", "no such file");
  writeAll(dir / "empty.nii", {});
  expectIoError(dir / "empty.nii", "too short");
  writeAll(dir / "short_header.nii", std::vector<char>(good.begin(), good.begin() + 200));
  expectIoError(dir / "short_header.nii", "truncated NIfTI header");
  writeAll(dir / "truncated.nii", std::vector<char>(good.begin(), good.end() - 100));
  expectIoError(dir / "truncated.nii", "more than the file holds");
  const std::vector<char> gz = readAll(dir / "good.nii.gz");
  writeAll(dir / "truncated.nii.gz",
           std::vector<char>(gz.begin(), gz.begin() + std::ptrdiff_t(gz.size() / 2)));
  EXPECT_THROW(readNifti(dir / "truncated.nii.gz"), IoError);
  {
    std::vector<char> b = good;
    std::memcpy(b.data() + 344, "xyz\0", 4);
    writeAll(dir / "magic.nii", b);
    expectIoError(dir / "magic.nii", "magic");
  }
  {
    std::vector<char> b = good;
    patch<std::int32_t>(b, 0, 1234);
    writeAll(dir / "sizeof.nii", b);
    expectIoError(dir / "sizeof.nii", "not a NIfTI file");
  }
  {
    std::vector<char> b = good;
    for (int i = 1; i <= 3; ++i) patch<std::int16_t>(b, 40 + 2 * i, 2000);
    writeAll(dir / "absurd.nii", b);
    expectIoError(dir / "absurd.nii", "more than the file holds");
    for (int i = 1; i <= 3; ++i) patch<std::int16_t>(b, 40 + 2 * i, 32767);
    writeAll(dir / "huge.nii", b);
    expectIoError(dir / "huge.nii", "too large");
  }
  {
    std::vector<char> b = good;
    patch<std::int16_t>(b, 42, -5);
    writeAll(dir / "negative.nii", b);
    expectIoError(dir / "negative.nii", "must be positive");
  }
  {
    std::vector<char> b = good;
    patch<std::int16_t>(b, 40, 0);
    writeAll(dir / "dim0.nii", b);
    expectIoError(dir / "dim0.nii", "dim[0]");
  }
  {
    std::vector<char> b = good;
    patch<std::int16_t>(b, 70, 128);  // RGB24
    patch<std::int16_t>(b, 72, 24);
    writeAll(dir / "rgb.nii", b);
    expectIoError(dir / "rgb.nii", "RGB24");
  }
  {
    std::vector<char> b = good;
    patch<std::int16_t>(b, 40, 5);
    patch<std::int16_t>(b, 48, 1);
    patch<std::int16_t>(b, 50, 3);
    writeAll(dir / "fived.nii", b);
    expectIoError(dir / "fived.nii", "more than 4 dimensions");
  }
  {
    std::vector<char> b = good;
    patch<float>(b, 280, std::nanf(""));
    writeAll(dir / "nan.nii", b);
    expectIoError(dir / "nan.nii", "non-finite");
  }
  {
    std::vector<char> b(good.begin(), good.begin() + 348);
    std::memcpy(b.data() + 344, "ni1\0", 4);
    writeAll(dir / "lonely.hdr", b);
    expectIoError(dir / "lonely.hdr", "lonely.img is missing");
  }
}

TEST(NiftiBadInput, PublicFilesThatCannotLoad) {
  VOBJ_REQUIRE_DIR(sampleDir("public/nibabel"));
  const fs::path nib = sampleDir("public/nibabel");
  if (fs::exists(nib / "analyze.hdr")) expectIoError(nib / "analyze.hdr", "Analyze");
  if (fs::exists(nib / "nifti1.hdr")) expectIoError(nib / "nifti1.hdr", "is missing");
  if (fs::exists(nib / "nifti2.hdr")) expectIoError(nib / "nifti2.hdr", "is missing");
  if (fs::exists(nib / "row_major.dconn.nii"))
    expectIoError(nib / "row_major.dconn.nii", "more than 4 dimensions");
}

TEST(NiftiWrite, DeterministicBytes) {
  const fs::path dir = tempDir("det");
  Volume v = rampVolume({20, 10, 5}, VoxelType::Int16, obliqueAffine());
  writeNifti(v, dir / "a.nii.gz");
  writeNifti(v, dir / "b.nii.gz");
  EXPECT_EQ(readAll(dir / "a.nii.gz"), readAll(dir / "b.nii.gz"));
}

TEST(NiftiWrite, BadArguments) {
  const fs::path dir = tempDir("badwrite");
  Volume v({2, 2, 2}, VoxelType::UInt8, dmat4(1.0));
  EXPECT_THROW(writeNifti(v, dir / "x.png"), ArgumentError);
  EXPECT_THROW(writeNifti(std::span<const Volume>(), dir / "x.nii"), ArgumentError);
  writeAll(dir / "plain_file", {'x'});
  EXPECT_THROW(writeNifti(v, dir / "plain_file" / "y.nii"), IoError);  // parent is a file
}

// ---- nifticlib-specific behaviour ---------------------------------------------------------------

TEST(NiftiRead, KeepsNanAndInfInFloatData) {
  // nifticlib's nifti_read_buffer replaces non-finite floats by 0; nibabel keeps them, and so do we.
  const fs::path dir = tempDir("nan_data");
  Volume v({3, 2, 2}, VoxelType::Float32, dmat4(1.0));
  for (std::size_t i = 0; i < 12; ++i) v.setStoredValue(i, double(i));
  v.voxels<float>()[1] = std::nanf("");
  v.voxels<float>()[2] = std::numeric_limits<float>::infinity();
  for (int version : {1, 2}) {
    const fs::path p = dir / ("v" + std::to_string(version) + ".nii.gz");
    writeNifti(v, p, NiftiWriteOptions{version, 6});
    const auto r = readNifti(p);
    EXPECT_TRUE(std::isnan(r[0].voxels<float>()[1]));
    EXPECT_EQ(r[0].voxels<float>()[2], std::numeric_limits<float>::infinity());
    EXPECT_EQ(r[0].voxels<float>()[3], 3.0f);
  }
}

TEST(NiftiWrite, HeaderBytesAreStandard) {
  const fs::path dir = tempDir("header_bytes");
  Volume v = rampVolume({5, 4, 3}, VoxelType::Int16, obliqueAffine());
  // gzip member header: no modification time (bytes 4..7), so the output is reproducible.
  writeNifti(v, dir / "a.nii.gz");
  const std::vector<char> gz = readAll(dir / "a.nii.gz");
  ASSERT_GT(gz.size(), 10u);
  EXPECT_EQ(static_cast<unsigned char>(gz[0]), 0x1f);
  EXPECT_EQ(static_cast<unsigned char>(gz[1]), 0x8b);
  for (int i = 4; i < 8; ++i) EXPECT_EQ(gz[i], 0) << "gzip MTIME byte " << i;
  // NIfTI-1: 348-byte header, "n+1", vox_offset 352 after the empty extension flag.
  writeNifti(v, dir / "a1.nii");
  const std::vector<char> b1 = readAll(dir / "a1.nii");
  ASSERT_EQ(b1.size(), 352u + 5 * 4 * 3 * 2);
  EXPECT_EQ(std::memcmp(b1.data() + 344, "n+1\0", 4), 0);
  float vox1;
  std::memcpy(&vox1, b1.data() + 108, 4);
  EXPECT_EQ(vox1, 352.0f);
  // NIfTI-2: 540-byte header, "n+2" with its 4 check bytes, vox_offset 544.
  writeNifti(v, dir / "a2.nii", NiftiWriteOptions{2, 6});
  const std::vector<char> b2 = readAll(dir / "a2.nii");
  ASSERT_EQ(b2.size(), 544u + 5 * 4 * 3 * 2);
  std::int32_t size2;
  std::int64_t vox2;
  std::memcpy(&size2, b2.data(), 4);
  std::memcpy(&vox2, b2.data() + 168, 8);
  EXPECT_EQ(size2, 540);
  EXPECT_EQ(std::memcmp(b2.data() + 4, "n+2\0\r\n\032\n", 8), 0);
  EXPECT_EQ(vox2, 544);
  // A NIfTI-2 pair: "ni2" header (with the extension flag), voxels alone in the .img.
  writeNifti(v, dir / "p2.hdr", NiftiWriteOptions{2, 6});
  EXPECT_EQ(std::memcmp(readAll(dir / "p2.hdr").data() + 4, "ni2\0\r\n\032\n", 8), 0);
  EXPECT_EQ(readAll(dir / "p2.img").size(), std::size_t(5 * 4 * 3 * 2));
  // Too large for NIfTI-1 dims (int16): a typed error, not a silent switch to NIfTI-2.
  Volume wide({40000, 1, 1}, VoxelType::UInt8, dmat4(1.0));
  EXPECT_THROW(writeNifti(wide, dir / "wide.nii"), IoError);
  writeNifti(wide, dir / "wide2.nii", NiftiWriteOptions{2, 6});
  EXPECT_EQ(readNifti(dir / "wide2.nii")[0].dims(), glm::ivec3(40000, 1, 1));
}

TEST(NiftiBadInput, MoreHeaderChecks) {
  const fs::path dir = tempDir("bad_more");
  Volume v = rampVolume({8, 8, 4}, VoxelType::Int16, dmat4(1.0));
  writeNifti(v, dir / "good.nii");
  writeNifti(v, dir / "good2.nii", NiftiWriteOptions{2, 6});
  writeNifti(v, dir / "good.nii.gz");
  const std::vector<char> good = readAll(dir / "good.nii");
  const std::vector<char> good2 = readAll(dir / "good2.nii");
  {
    std::vector<char> b = good;
    patch<std::int16_t>(b, 72, 8);  // bitpix 8 for int16
    writeAll(dir / "bitpix.nii", b);
    expectIoError(dir / "bitpix.nii", "bitpix");
  }
  {
    std::vector<char> b = good;
    patch<float>(b, 108, 100.0f);  // nifticlib would read voxels from byte 348
    writeAll(dir / "inside.nii", b);
    expectIoError(dir / "inside.nii", "inside the header");
  }
  {
    // vox_offset 0 in a single file: the voxels are read after the extension flag.
    std::vector<char> b = good;
    patch<float>(b, 108, 0.0f);
    writeAll(dir / "zero_offset.nii", b);
    const auto r = readNifti(dir / "zero_offset.nii");
    EXPECT_TRUE(std::equal(v.rawBytes().begin(), v.rawBytes().end(), r[0].rawBytes().begin()));
  }
  {
    std::vector<char> b = good2;
    std::memcpy(b.data() + 8, "\0\0\0\0", 4);  // NIfTI-2 magic without its check bytes
    writeAll(dir / "magic2.nii", b);
    expectIoError(dir / "magic2.nii", "NIfTI-2 magic");
  }
  {
    std::vector<char> b = good;
    for (int i = 0; i < 12; ++i) patch<float>(b, 280 + 4 * i, 0.0f);  // sform of zeros
    writeAll(dir / "singular.nii", b);
    expectIoError(dir / "singular.nii", "orientation");
  }
  {
    // gzip data under a .nii name: nifticlib decides compression by the name.
    writeAll(dir / "gz_named.nii", readAll(dir / "good.nii.gz"));
    expectIoError(dir / "gz_named.nii", "gzip");
  }
  {
    std::vector<char> b = good2;
    patch<std::int64_t>(b, 168, std::int64_t(1) << 40);  // vox_offset far past the end
    writeAll(dir / "far.nii", b);
    expectIoError(dir / "far.nii", "vox_offset");
  }
}

TEST(NiftiBadInput, NifticlibPrintsNothing) {
  // nifticlib reports on stderr only; every refusal must come as an IoError and nothing else.
  const fs::path dir = tempDir("quiet");
  Volume v = rampVolume({8, 8, 4}, VoxelType::Int16, dmat4(1.0));
  writeNifti(v, dir / "good.nii");
  std::vector<char> b = readAll(dir / "good.nii");
  patch<std::int16_t>(b, 42, -5);
  writeAll(dir / "negative.nii", b);
  b = readAll(dir / "good.nii");
  patch<std::int16_t>(b, 70, 999);
  writeAll(dir / "datatype.nii", b);
  b = readAll(dir / "good.nii");
  b.resize(200);
  writeAll(dir / "short.nii", b);
  writeAll(dir / "plain_file", {'x'});
  testing::internal::CaptureStderr();
  for (const char* name : {"negative.nii", "datatype.nii", "short.nii", "absent.nii"})
    EXPECT_THROW(readNifti(dir / name), IoError) << name;
  EXPECT_THROW(writeNifti(v, dir / "plain_file" / "y.nii"), IoError);
  EXPECT_THROW(writeNifti(Volume({40000, 1, 1}, VoxelType::UInt8, dmat4(1.0)), dir / "wide.nii"), IoError);
  readNifti(dir / "good.nii");
  if (fs::exists(sampleDir("public/nibabel")))
    for (const auto& entry : fs::directory_iterator(sampleDir("public/nibabel"))) {
      const std::string n = entry.path().filename().string();
      if (n.find(".nii") == std::string::npos && n.find(".hdr") == std::string::npos) continue;
      try {
        readNifti(entry.path());
      } catch (const IoError&) {
      }
    }
  EXPECT_EQ(testing::internal::GetCapturedStderr(), "");
}

TEST(NiftiLib, OnlyNifticlibsNifti2InTheProcess) {
  // ITK's libITKniftiio exports the same names (nifti_image_read, znzopen, ...) with NIfTI-1
  // structs; if it were loaded, calls could bind to it and corrupt memory. io/CMakeLists.txt does
  // not link ITKIONIFTI, and readNifti refuses when it is loaded anyway. Check where names bind.
  bool itk = false;
  dl_iterate_phdr(
      [](dl_phdr_info* info, std::size_t, void* data) {
        if (info->dlpi_name && std::strstr(info->dlpi_name, "libITKniftiio"))
          *static_cast<bool*>(data) = true;
        return 0;
      },
      &itk);
  EXPECT_FALSE(itk) << "libITKniftiio is loaded";
  for (const char* symbol : {"nifti_image_read", "nifti_image_free", "znzopen", "znzread"}) {
    void* address = dlsym(RTLD_DEFAULT, symbol);
    ASSERT_NE(address, nullptr) << symbol;
    Dl_info info{};
    ASSERT_NE(dladdr(address, &info), 0) << symbol;
    const std::string lib = info.dli_fname ? info.dli_fname : "";
    EXPECT_TRUE(lib.find("libnifti2") != std::string::npos || lib.find("libznz") != std::string::npos)
        << symbol << " binds to " << lib;
  }
}

// Found by fuzzing (tests/fuzz/regressions/nifti/vox_offset_1e30_ub): a vox_offset of 1e30 was
// cast to int64 for the message, undefined behaviour that printed -9223372036854775808.
TEST(NiftiBadInput, AHugeVoxOffsetIsNamedAsWritten) {
  const fs::path dir = tempDir("huge_vox_offset");
  Volume v({2, 2, 2}, VoxelType::UInt8, dmat4(1.0));
  writeNifti(v, dir / "v.nii");
  std::fstream f(dir / "v.nii", std::ios::in | std::ios::out | std::ios::binary);
  const float huge = 1e30f;
  f.seekp(108);  // vox_offset of a NIfTI-1 header
  f.write(reinterpret_cast<const char*>(&huge), 4);
  f.close();
  expectIoError(dir / "v.nii", "vox_offset 1e+30 lies beyond the end of the file");
}

// A time point of a 4D file is read alone: its voxels and geometry are those of that time point
// in the whole read, and the counter of time points read grows by one, not by the file's five.
TEST(NiftiRead, OneTimePointReadsOnlyItsVoxels) {
  const fs::path dir = tempDir("4d_one");
  std::vector<Volume> series;
  for (int t = 0; t < 5; ++t) {
    Volume v({4, 3, 2}, VoxelType::Int16, obliqueAffine());
    for (std::size_t i = 0; i < 24; ++i) v.setStoredValue(i, 100.0 * t + double(i));
    series.push_back(std::move(v));
  }
  for (const char* name : {"cine.nii", "cine.nii.gz"}) {
    SCOPED_TRACE(name);
    writeNifti(series, dir / name);
    const std::vector<Volume> all = readNifti(dir / name);
    const std::uint64_t before = io::niftiTimePointsRead();
    const Volume three = readNifti(dir / name, 3);
    EXPECT_EQ(io::niftiTimePointsRead(), before + 1);
    EXPECT_EQ(three.metadata.timeIndex, 3);
    EXPECT_EQ(three.metadata.timeCount, 5);
    ASSERT_EQ(three.dims(), all[3].dims());
    for (std::size_t i = 0; i < 24; ++i) EXPECT_EQ(three.storedValue(i), all[3].storedValue(i)) << i;
    EXPECT_EQ(three.worldFromVoxel(), all[3].worldFromVoxel());
    EXPECT_THROW(readNifti(dir / name, 5), ArgumentError);
    EXPECT_THROW(readNifti(dir / name, -1), ArgumentError);
  }
}
