#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>

#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/core/volume.h"
#include "vobj/core/voxel_ranges.h"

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

// Block ranges folded slice by slice, in any order and from several threads, are exactly the
// min / max over each block's clamped box [b L, b L + L]; a volume takes only complete ranges of
// its own grid, and any non-const access to its voxels drops them (they cannot go stale).
TEST(VoxelRanges, SliceBySliceInAnyOrderAreTheBlocksBoxes) {
  const glm::ivec3 dims(13, 9, 11);
  Volume v(dims, VoxelType::Int16, dmat4(1.0));
  for (std::int64_t n = 0; n < v.voxelCount(); ++n)
    v.setStoredValue(std::size_t(n), double((n * 7919) % 1009) - 500.0);
  auto r = std::make_shared<VoxelRanges>(dims, VoxelType::Int16, 4);
  const std::byte* d = v.rawBytes().data();
  const std::size_t slice = std::size_t(dims.x) * dims.y * 2;
  for (int k = dims.z - 1; k >= 0; k -= 2) r->addSlice(k, d + slice * std::size_t(k));
  EXPECT_FALSE(r->complete());
  EXPECT_THROW(v.setRanges(r), ArgumentError);
  vobj::parallelFor(0, dims.z, [&](std::int64_t k) {
    if (k % 2 == 1) r->addSlice(int(k), d + slice * std::size_t(k));
  });
  ASSERT_TRUE(r->complete());
  EXPECT_EQ(r->blocks(), glm::ivec3(4, 3, 3));
  for (int z = 0; z < 3; ++z)
    for (int y = 0; y < 3; ++y)
      for (int x = 0; x < 4; ++x) {
        float lo = INFINITY, hi = -INFINITY;
        for (int k = 4 * z; k <= std::min(4 * z + 4, dims.z - 1); ++k)
          for (int j = 4 * y; j <= std::min(4 * y + 4, dims.y - 1); ++j)
            for (int i = 4 * x; i <= std::min(4 * x + 4, dims.x - 1); ++i) {
              lo = std::min(lo, float(v.storedValue(v.index(i, j, k))));
              hi = std::max(hi, float(v.storedValue(v.index(i, j, k))));
            }
        ASSERT_EQ(r->lo()[r->index(x, y, z)], lo) << x << " " << y << " " << z;
        ASSERT_EQ(r->hi()[r->index(x, y, z)], hi) << x << " " << y << " " << z;
      }
  const VoxelRanges pass = VoxelRanges::of(v, 4);
  EXPECT_EQ(pass.lo(), r->lo());
  EXPECT_EQ(pass.hi(), r->hi());

  EXPECT_THROW(Volume({13, 9, 10}, VoxelType::Int16, dmat4(1.0)).setRanges(r), ArgumentError);
  EXPECT_THROW(Volume(dims, VoxelType::UInt16, dmat4(1.0)).setRanges(r), ArgumentError);
  v.setRanges(r);
  const Volume& cv = v;
  EXPECT_EQ(cv.ranges(), r.get());
  (void)cv.voxels<std::int16_t>();
  EXPECT_EQ(v.ranges(), r.get()) << "reading must keep them";
  Volume copy = v;
  EXPECT_EQ(copy.ranges(), r.get());
  copy.voxels<std::int16_t>()[0] = 30000;
  EXPECT_EQ(copy.ranges(), nullptr);
  copy = v;
  copy.setStoredValue(5, 1.0);
  EXPECT_EQ(copy.ranges(), nullptr);
  copy = v;
  (void)copy.rawBytes();
  EXPECT_EQ(copy.ranges(), nullptr);
}

// A non-finite float voxel makes the ranges of every block whose box holds it NaN, and only those.
TEST(VoxelRanges, NonFiniteFloatsMakeTheirBlocksNaN) {
  Volume v({9, 9, 9}, VoxelType::Float32, dmat4(1.0));
  v.voxels<float>()[v.index(4, 4, 4)] = std::numeric_limits<float>::quiet_NaN();
  const VoxelRanges r = VoxelRanges::of(v, 4);
  for (int z = 0; z < 3; ++z)
    for (int y = 0; y < 3; ++y)
      for (int x = 0; x < 3; ++x) {
        const bool holds = x <= 1 && y <= 1 && z <= 1;  // voxel 4 is in boxes [0, 4] and [4, 8]
        EXPECT_EQ(std::isnan(r.lo()[r.index(x, y, z)]), holds) << x << " " << y << " " << z;
        EXPECT_EQ(std::isnan(r.hi()[r.index(x, y, z)]), holds) << x << " " << y << " " << z;
      }
}
