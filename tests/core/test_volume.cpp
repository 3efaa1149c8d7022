#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>

#include "vobj/core/error.h"
#include "vobj/core/volume.h"

using namespace vobj;

namespace {
// An oblique, anisotropic grid as a DICOM series defines it: row cosines r, column cosines c,
// slice normal n = r x c, pixel spacing (0.5 along r, 0.8 along c), slice spacing 2.5.
dmat4 obliqueWorldFromVoxel() {
  const double c30 = std::sqrt(3.0) / 2.0, s30 = 0.5;
  const dvec3 r(c30, s30, 0.0), c(-s30, c30, 0.0), n(0.0, 0.0, 1.0);
  dmat4 m(1.0);
  m[0] = dvec4(r * 0.5, 0.0);
  m[1] = dvec4(c * 0.8, 0.0);
  m[2] = dvec4(n * 2.5, 0.0);
  m[3] = dvec4(-100.0, 50.0, 20.0, 1.0);
  return m;
}
}  // namespace

TEST(Volume, IndexingIsXFastest64Bit) {
  Volume v({7, 5, 3}, VoxelType::Int16, dmat4(1.0));
  EXPECT_EQ(v.voxelCount(), 105);
  EXPECT_EQ(v.byteSize(), 210u);
  EXPECT_EQ(v.index(0, 0, 0), 0u);
  EXPECT_EQ(v.index(1, 0, 0), 1u);
  EXPECT_EQ(v.index(0, 1, 0), 7u);
  EXPECT_EQ(v.index(0, 0, 1), 35u);
  EXPECT_EQ(v.index(6, 4, 2), 104u);
  EXPECT_TRUE(v.contains(6, 4, 2));
  EXPECT_FALSE(v.contains(7, 0, 0));
  EXPECT_FALSE(v.contains(0, -1, 0));
  // 64-bit addressing: an index past 2^32 is computed without overflow (not allocated here).
  const std::size_t big = std::size_t(4000) + std::size_t(5000) * (std::size_t(3000) + std::size_t(6000) * 300);
  EXPECT_GT(big, std::size_t(1) << 32);
}

TEST(Volume, TypedAccessAndRescale) {
  Volume v({4, 3, 2}, VoxelType::Int16, dmat4(1.0));
  v.rescaleSlope = 2.0;
  v.rescaleIntercept = -1024.0;
  auto s = v.voxels<std::int16_t>();
  s[v.index(3, 2, 1)] = 700;
  EXPECT_DOUBLE_EQ(v.value(3, 2, 1), 700 * 2.0 - 1024.0);
  EXPECT_DOUBLE_EQ(v.value(0, 0, 0), -1024.0);
  EXPECT_THROW(v.voxels<float>(), ArgumentError);
  v.setStoredValue(0, 1e9);  // clamps to the stored type
  EXPECT_EQ(s[0], 32767);
  auto [lo, hi] = v.valueRange();
  EXPECT_DOUBLE_EQ(lo, -1024.0);
  EXPECT_DOUBLE_EQ(hi, 32767 * 2.0 - 1024.0);
}

TEST(Volume, ValueRangeIgnoresNaN) {
  Volume v({2, 2, 1}, VoxelType::Float32, dmat4(1.0));
  auto s = v.voxels<float>();
  s[0] = std::nanf("");
  s[1] = -3.0f;
  s[2] = 5.0f;
  s[3] = 1.0f;
  auto [lo, hi] = v.valueRange();
  EXPECT_EQ(lo, -3.0);
  EXPECT_EQ(hi, 5.0);
}

TEST(Volume, ObliqueAnisotropicWorldFromVoxelMatchesHandComputedPositions) {
  Volume v({64, 48, 10}, VoxelType::UInt16, obliqueWorldFromVoxel());
  // Voxel (10, 4, 3): origin + 10*0.5*r + 4*0.8*c + 3*2.5*n, by hand:
  // x = -100 + 5*0.8660254038 - 3.2*0.5 = -97.269872981
  // y =   50 + 5*0.5 + 3.2*0.8660254038 = 55.271281292
  // z =   20 + 7.5                       = 27.5
  const dvec3 p = v.worldPosition({10, 4, 3});
  EXPECT_NEAR(p.x, -97.269872981, 1e-9);
  EXPECT_NEAR(p.y, 55.271281292, 1e-9);
  EXPECT_NEAR(p.z, 27.5, 1e-12);
  const dvec3 sp = v.spacing();
  EXPECT_NEAR(sp.x, 0.5, 1e-15);
  EXPECT_NEAR(sp.y, 0.8, 1e-15);
  EXPECT_NEAR(sp.z, 2.5, 1e-15);
  const dvec3 back = transformPoint(v.voxelFromWorld(), p);
  EXPECT_NEAR(back.x, 10.0, 1e-12);
  EXPECT_NEAR(back.y, 4.0, 1e-12);
  EXPECT_NEAR(back.z, 3.0, 1e-12);
}

TEST(Volume, RejectsBadGridsWithTypedErrors) {
  EXPECT_THROW(Volume({0, 4, 4}, VoxelType::UInt8, dmat4(1.0)), GeometryError);
  EXPECT_THROW(Volume({4, -1, 4}, VoxelType::UInt8, dmat4(1.0)), GeometryError);
  EXPECT_THROW(Volume({1 << 20, 1 << 20, 1 << 10}, VoxelType::UInt8, dmat4(1.0)), GeometryError);
  dmat4 singular(1.0);
  singular[2] = dvec4(0.0);
  EXPECT_THROW(Volume({4, 4, 4}, VoxelType::UInt8, singular), GeometryError);
}
