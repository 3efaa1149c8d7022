// The NIfTI and DICOM writers under a write that cannot finish (a file size limit, as a full
// disk): a typed error naming the file, the previous file intact, nothing else left beside it.
#include <gtest/gtest.h>

#include <filesystem>

#include "vobj/core/error.h"
#include "vobj/io/dicom_writer.h"
#include "vobj/io/load.h"
#include "vobj/io/nifti.h"
#include "write_checks.h"

namespace fs = std::filesystem;
using namespace vobj;

namespace {

Volume ramp(glm::ivec3 dims) {
  Volume v(dims, VoxelType::Int16, dmat4(1.0));
  auto vox = v.voxels<std::int16_t>();
  for (std::size_t i = 0; i < vox.size(); ++i) vox[i] = std::int16_t(i % 3000);
  return v;
}

}  // namespace

TEST(WritesKeepPrevious, NiftiFileAndPair) {
  const fs::path d = test::freshTempDir("writes_nifti");
  const Volume small = ramp({4, 4, 4}), big = ramp({64, 64, 64});  // 512 KB of voxels
  for (const char* name : {"v.nii", "v.nii.gz", "v.hdr"}) {
    SCOPED_TRACE(name);
    const fs::path f = d / name;
    io::writeNifti(small, f);
    const std::string before = test::fileBytes(f);
    const std::string listing = test::folderListing(d);
    // gzip level 1 of a ramp still needs far more than 4 KB. A pair writes its .img first: the
    // error names that file.
    const fs::path failing = f.extension() == ".hdr" ? fs::path(f).replace_extension(".img") : f;
    EXPECT_EQ(test::writeWithFileSizeLimit(failing, 4096, [&] { io::writeNifti(big, f); }), 2);
    EXPECT_EQ(test::fileBytes(f), before);
    EXPECT_EQ(test::folderListing(d), listing);
    EXPECT_EQ(io::loadOne(f).dims(), glm::ivec3(4, 4, 4));
  }
  fs::remove_all(d);
}

TEST(WritesKeepPrevious, DicomSeries) {
  const fs::path d = test::freshTempDir("writes_dicom");
  io::DicomSeriesParams p;
  p.modality = "CT";
  const std::vector<fs::path> files = io::writeDicomSeries(ramp({8, 8, 3}), d, p);
  ASSERT_EQ(files.size(), 3u);
  std::vector<std::string> before;
  for (const fs::path& f : files) before.push_back(test::fileBytes(f));
  const std::string listing = test::folderListing(d);
  // The child writes one file at a time: the first one fails.
  EXPECT_EQ(test::writeWithFileSizeLimit(files[0], 4096, [&] { io::writeDicomSeries(ramp({256, 256, 3}), d, p); }), 2);
  for (std::size_t i = 0; i < files.size(); ++i) EXPECT_EQ(test::fileBytes(files[i]), before[i]) << files[i];
  EXPECT_EQ(test::folderListing(d), listing);
  EXPECT_EQ(io::loadOne(d).dims(), glm::ivec3(8, 8, 3)) << "the previous series still loads whole";
  fs::remove_all(d);
}
