// `vobj convert`: the ACRIN CT converted by us agrees with dcm2niix on size, affine and every voxel;
// 4D phantoms and NIfTI inputs convert; bad input gives a one-line error and a non-zero exit.
#include <dcmtk/config/osconfig.h>
#include <dcmtk/dcmdata/dcdeftag.h>
#include <dcmtk/dcmdata/dcfilefo.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "test_data.h"
#include "vobj/core/error.h"
#include "vobj/io/nifti.h"

namespace fs = std::filesystem;
using namespace vobj;

namespace {

// Data folders: tests/support/test_data.h (environment, else the folders CMake configured).
inline fs::path sampleDir(const std::string& sub) { return vobj::test::sampleData(sub); }
inline fs::path sharedDir(const std::string& sub) { return vobj::test::sharedData(sub); }

fs::path vobjExe() { return vobj::test::binaryDir("bin/vobj"); }

bool haveTool(const std::string& name) {
  return std::system(("command -v " + name + " >/dev/null 2>&1").c_str()) == 0;
}

int run(const std::string& cmd) {
  const int rc = std::system(cmd.c_str());
  return WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
}

fs::path tempDir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("vobj_test_convert_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::string q(const fs::path& p) {
  return "'" + p.string() + "'";
}

// Same world grid and the same value at every voxel. `theirs` may store the grid in another
// voxel order (dcm2niix flips rows): each of its voxel centres must land on one of ours within
// tolMm, with an identical value.
void expectSameVolume(const Volume& ours, const Volume& theirs, double tolMm) {
  ASSERT_EQ(ours.voxelCount(), theirs.voxelCount());
  const dmat4 oursFromTheirs = ours.voxelFromWorld() * theirs.worldFromVoxel();
  // A signed permutation with integer offsets: check it on the corners, in mm.
  const glm::ivec3 d = theirs.dims();
  for (int c = 0; c < 8; ++c) {
    const dvec3 ijk((c & 1) ? d.x - 1 : 0, (c & 2) ? d.y - 1 : 0, (c & 4) ? d.z - 1 : 0);
    const dvec3 o = transformPoint(oursFromTheirs, ijk);
    const dvec3 rounded = glm::round(o);
    ASSERT_TRUE(ours.contains(int(rounded.x), int(rounded.y), int(rounded.z))) << "corner " << c;
    EXPECT_LT(glm::length(ours.worldPosition(rounded) - theirs.worldPosition(ijk)), tolMm) << "corner " << c;
  }
  std::int64_t mismatches = 0;
  for (int k = 0; k < d.z; ++k)
    for (int j = 0; j < d.y; ++j)
      for (int i = 0; i < d.x; ++i) {
        const dvec3 o = glm::round(transformPoint(oursFromTheirs, dvec3(i, j, k)));
        if (ours.value(int(o.x), int(o.y), int(o.z)) != theirs.value(i, j, k)) {
          if (mismatches < 5)
            ADD_FAILURE() << "voxel " << i << "," << j << "," << k << ": ours "
                          << ours.value(int(o.x), int(o.y), int(o.z)) << " dcm2niix "
                          << theirs.value(i, j, k);
          ++mismatches;
        }
      }
  EXPECT_EQ(mismatches, 0);
}

}  // namespace

TEST(Convert, AcrinCtAgreesWithDcm2niix) {
  const fs::path ct = sharedDir("acrin-nsclc-fdg-pet/CT");
  VOBJ_REQUIRE_DIR(ct);
  if (!fs::exists(vobjExe())) GTEST_SKIP() << "vobj executable not built: " << vobjExe();
  if (!haveTool("dcm2niix") || !haveTool("dcmdjpls"))
    GTEST_SKIP() << "dcm2niix or dcmdjpls (dcmtk) not installed";
  const fs::path dir = tempDir("acrin");
  // dcm2niix cannot decode JPEG-LS: decompress every slice first.
  fs::create_directories(dir / "plain");
  int files = 0;
  for (const auto& e : fs::directory_iterator(ct)) {
    if (!e.is_regular_file()) continue;
    ASSERT_EQ(run("dcmdjpls " + q(e.path()) + " " + q(dir / "plain" / e.path().filename())), 0) << e.path();
    ++files;
  }
  ASSERT_EQ(files, 135);
  ASSERT_EQ(run("dcm2niix -z n -b n -f ref -o " + q(dir) + " " + q(dir / "plain") + " >/dev/null"), 0);
  ASSERT_EQ(run(q(vobjExe()) + " convert " + q(ct) + " -o " + q(dir / "ours.nii") + " >/dev/null"), 0);
  const auto ref = io::readNifti(dir / "ref.nii");
  const auto ours = io::readNifti(dir / "ours.nii");
  ASSERT_EQ(ref.size(), 1u);
  ASSERT_EQ(ours.size(), 1u);
  EXPECT_EQ(ours[0].dims(), glm::ivec3(512, 512, 135));
  EXPECT_EQ(ref[0].dims(), glm::ivec3(512, 512, 135));
  // 1e-3 mm: both store the affine in float32 (about 2e-5 mm at 400 mm from the origin).
  expectSameVolume(ours[0], ref[0], 1e-3);
}

TEST(Convert, CardiacPhantomBecomes4dOrOnePhase) {
  const fs::path cardiac = sampleDir("phantoms/cardiac");
  VOBJ_REQUIRE_DIR(cardiac);
  if (!fs::exists(vobjExe())) GTEST_SKIP() << "vobj executable not built: " << vobjExe();
  const fs::path dir = tempDir("cardiac");
  ASSERT_EQ(run(q(vobjExe()) + " convert " + q(cardiac) + " -o " + q(dir / "all.nii.gz") + " >/dev/null"), 0);
  ASSERT_EQ(
      run(q(vobjExe()) + " convert " + q(cardiac) + " --time 5 -o " + q(dir / "t5.nii.gz") + " >/dev/null"),
      0);
  const auto all = io::readNifti(dir / "all.nii.gz");
  const auto t5 = io::readNifti(dir / "t5.nii.gz");
  ASSERT_EQ(all.size(), 10u);
  ASSERT_EQ(t5.size(), 1u);
  // Phase order: time point t holds the pixels of the phantom's files of phase t (instances are
  // phase-major, 48 slices per phase, slice k at IPP z increasing with k).
  for (int t = 0; t < 10; t += 3) {
    for (int k : {0, 24, 47}) {
      char name[32];
      std::snprintf(name, sizeof name, "IM%06d.dcm", t * 48 + k + 1);
      DcmFileFormat ff;
      ASSERT_TRUE(ff.loadFile((cardiac / name).c_str()).good()) << name;
      const Uint16* w = nullptr;
      ASSERT_TRUE(ff.getDataset()->findAndGetUint16Array(DCM_PixelData, w).good());
      const auto vox = all[t].voxels<std::int16_t>();
      EXPECT_EQ(std::memcmp(w, vox.data() + all[t].index(0, 0, k), 256 * 256 * 2), 0)
          << "phase " << t << " slice " << k;
    }
  }
  EXPECT_TRUE(std::equal(all[5].rawBytes().begin(), all[5].rawBytes().end(), t5[0].rawBytes().begin()));
  EXPECT_FALSE(std::equal(all[0].rawBytes().begin(), all[0].rawBytes().end(), t5[0].rawBytes().begin()));
}

TEST(Convert, NiftiInputRoundTrips) {
  if (!fs::exists(vobjExe())) GTEST_SKIP() << "vobj executable not built: " << vobjExe();
  const fs::path dir = tempDir("nifti");
  Volume v({9, 7, 5}, VoxelType::Int16,
           translation({-20, 30, 40}) * rotation({1, 1, 0}, 20) * scaling({1, 1.5, 3}));
  for (std::size_t i = 0; i < std::size_t(v.voxelCount()); ++i) v.setStoredValue(i, double(i) * 3 - 100);
  v.rescaleSlope = 0.5;
  io::writeNifti(v, dir / "in.nii.gz", {2, 6});
  ASSERT_EQ(run(q(vobjExe()) + " convert " + q(dir / "in.nii.gz") + " --nifti2 -o " + q(dir / "out.nii") +
                " >/dev/null"),
            0);
  const auto r = io::readNifti(dir / "out.nii");
  ASSERT_EQ(r.size(), 1u);
  EXPECT_TRUE(std::equal(v.rawBytes().begin(), v.rawBytes().end(), r[0].rawBytes().begin()));
  EXPECT_EQ(r[0].rescaleSlope, 0.5);
  for (int c = 0; c < 4; ++c)
    for (int row = 0; row < 3; ++row)
      EXPECT_NEAR(r[0].worldFromVoxel()[c][row], v.worldFromVoxel()[c][row], 1e-9);
}

TEST(Convert, BadInputFailsWithOneLineNamingTheFile) {
  if (!fs::exists(vobjExe())) GTEST_SKIP() << "vobj executable not built: " << vobjExe();
  const fs::path dir = tempDir("bad");
  const fs::path junk = dir / "junk.nii";
  {
    std::FILE* f = std::fopen(junk.c_str(), "wb");
    std::fputs("not a nifti file at all", f);
    std::fclose(f);
  }
  const fs::path err = dir / "err.txt";
  EXPECT_EQ(run(q(vobjExe()) + " convert " + q(junk) + " -o " + q(dir / "o.nii") + " 2>" + q(err)), 2);
  std::FILE* f = std::fopen(err.c_str(), "rb");
  ASSERT_NE(f, nullptr);
  char buf[512] = {};
  const std::size_t n = std::fread(buf, 1, sizeof buf - 1, f);
  std::fclose(f);
  const std::string text(buf, n);
  EXPECT_NE(text.find("junk.nii"), std::string::npos) << text;
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 1) << text;
  EXPECT_FALSE(fs::exists(dir / "o.nii"));
}
