#include <gtest/gtest.h>

#include "vobj/core/error.h"

using namespace vobj;

TEST(Error, MessageNamesEveryContextPartInOrder) {
  const DicomError e("BitsStored 17 exceeds BitsAllocated 16", {"/data/a.dcm", "(0028,0101) BitsStored", ""});
  EXPECT_STREQ(e.what(), "/data/a.dcm: (0028,0101) BitsStored: BitsStored 17 exceeds BitsAllocated 16");
  EXPECT_EQ(e.context().tag, "(0028,0101) BitsStored");
  EXPECT_STREQ(e.kind(), "dicom error");
  const SceneError s("expected a number", {"scene.json", "", "/objects/0/opacity"});
  EXPECT_STREQ(s.what(), "scene.json: /objects/0/opacity: expected a number");
}

TEST(Error, HierarchyAllowsCatchingByFamily) {
  try {
    throw DicomError("x");
  } catch (const IoError& e) {
    EXPECT_STREQ(e.kind(), "dicom error");
    return;
  }
  FAIL() << "DicomError was not caught as IoError";
}
