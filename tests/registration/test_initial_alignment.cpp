#include <gtest/gtest.h>

#include <cmath>

#include "vobj/core/error.h"
#include "vobj/registration/initial_alignment.h"

using namespace vobj;
using namespace vobj::registration;

namespace {
// A 40x30x20 grid, 2 x 2 x 3 mm, rotated 30 degrees about z and placed at `origin`, holding a box of
// value 100 over voxels [10,20) x [5,15) x [4,10) in air (0).
Volume boxVolume(const dvec3& origin) {
  const dmat4 m = translation(origin) * rotation({0, 0, 1}, 30.0) * scaling({2.0, 2.0, 3.0});
  Volume v({40, 30, 20}, VoxelType::Float32, m);
  auto s = v.voxels<float>();
  for (int k = 4; k < 10; ++k)
    for (int j = 5; j < 15; ++j)
      for (int i = 10; i < 20; ++i) s[v.index(i, j, k)] = 100.0f;
  return v;
}
}  // namespace

TEST(Registration, SameFrameOfReferenceIsTheIdentity) {
  Volume a = boxVolume({0, 0, 0}), b = boxVolume({50, 0, 0});
  a.metadata.frameOfReferenceUid = b.metadata.frameOfReferenceUid = "1.2.3.4";
  const auto r = frameOfReferenceShortcut(a, b);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->method, "frame-of-reference");
  EXPECT_EQ(r->fixedFromMoving, dmat4(1.0));
  b.metadata.frameOfReferenceUid = "1.2.3.5";
  EXPECT_FALSE(frameOfReferenceShortcut(a, b));
  b.metadata.frameOfReferenceUid.clear();
  a.metadata.frameOfReferenceUid.clear();
  EXPECT_FALSE(frameOfReferenceShortcut(a, b)) << "two empty UIDs say nothing";
}

TEST(Registration, CentreOfMassIsTheBoxCentreInWorld) {
  const Volume v = boxVolume({-7, 3, 11});
  const auto c = centreOfMass(v, 50.0);
  ASSERT_TRUE(c);
  // Box centre in voxels (14.5, 9.5, 6.5) mapped by worldFromVoxel, by hand:
  // scaled (29, 19, 19.5); rotated 30 degrees: x = 29 cos30 - 19 sin30 = 15.614737, y = 29 sin30 + 19 cos30
  // = 30.954482; translated: (8.614737, 33.954482, 30.5).
  EXPECT_NEAR(c->x, 8.614737, 1e-5);
  EXPECT_NEAR(c->y, 33.954482, 1e-5);
  EXPECT_NEAR(c->z, 30.5, 1e-9);
  EXPECT_FALSE(centreOfMass(v, 100.0)) << "no voxel above the threshold";
}

TEST(Registration, MomentsRecoverAPureTranslation) {
  const Volume fixed = boxVolume({0, 0, 0});
  const Volume moving = boxVolume({-31.5, 12.25, 40.0});
  const Alignment a = momentsAlignment(fixed, 0.0, moving, 0.0);
  EXPECT_EQ(a.method, "moments");
  // fixedFromMoving maps any moving world point onto the same anatomy in the fixed volume.
  const dvec3 pMoving = moving.worldPosition({12, 7, 5});
  const dvec3 pFixed = fixed.worldPosition({12, 7, 5});
  const dvec3 mapped = transformPoint(a.fixedFromMoving, pMoving);
  EXPECT_NEAR(mapped.x, pFixed.x, 1e-9);
  EXPECT_NEAR(mapped.y, pFixed.y, 1e-9);
  EXPECT_NEAR(mapped.z, pFixed.z, 1e-9);
}

TEST(Registration, NaNVoxelsCarryNoMassAndEmptyVolumesAreTypedErrors) {
  Volume v = boxVolume({0, 0, 0});
  const auto before = centreOfMass(v, 0.0);
  v.voxels<float>()[v.index(0, 0, 0)] = std::nanf("");
  const auto after = centreOfMass(v, 0.0);
  ASSERT_TRUE(before && after);
  EXPECT_EQ(*before, *after);
  const Volume empty({4, 4, 4}, VoxelType::Float32, dmat4(1.0));
  EXPECT_THROW(momentsAlignment(v, 0.0, empty, 0.0), ArgumentError);
}
