// The ITK transform file of a registration under a write that cannot finish (a file size limit,
// as a full disk): a typed error naming the file, the previous file intact, nothing else left
// beside it; a write that finishes replaces it.
#include <gtest/gtest.h>

#include <filesystem>

#include "vobj/core/error.h"
#include "vobj/registration/register.h"
#include "write_checks.h"

namespace fs = std::filesystem;
using namespace vobj;
using namespace vobj::registration;

namespace {

RegistrationResult rigidResult(double tx) {
  RegistrationResult r;
  r.optimised = true;
  r.itkTransformType = "VersorRigid3DTransform_double_3_3";
  r.itkParameters = {0.01, -0.02, 0.03, tx, 2.5, -3.25};
  r.itkCenter = {10.0, -20.0, 30.0};
  return r;
}

}  // namespace

TEST(WritesKeepPrevious, ItkTransformFile) {
  const fs::path d = test::freshTempDir("writes_itk_transform");
  const fs::path f = d / "t.tfm";
  writeItkTransform(rigidResult(1.5), f.string());
  const std::string before = test::fileBytes(f);
  ASSERT_NE(before.find("VersorRigid3DTransform_double_3_3"), std::string::npos) << before;
  ASSERT_NE(before.find("1.5"), std::string::npos) << before;
  const std::string listing = test::folderListing(d);
  // The text file is about 250 bytes: a limit of 80 stops it in its parameters.
  EXPECT_EQ(test::writeWithFileSizeLimit(f, 80, [&] { writeItkTransform(rigidResult(7.75), f.string()); }), 2);
  EXPECT_EQ(test::fileBytes(f), before);
  EXPECT_EQ(test::folderListing(d), listing) << "no temporary file left beside it";
  // Without the limit the new transform replaces the old one.
  writeItkTransform(rigidResult(7.75), f.string());
  const std::string after = test::fileBytes(f);
  EXPECT_NE(after.find("7.75"), std::string::npos) << after;
  EXPECT_EQ(after.find("1.5 "), std::string::npos) << after;
  EXPECT_EQ(test::folderListing(d), listing);
  fs::remove_all(d);
}
