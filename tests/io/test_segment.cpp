// Threshold regions (vobj scene ghost --threshold): pieces of a value range, largest first.
#include <gtest/gtest.h>

#include "vobj/core/error.h"
#include "vobj/io/segment.h"

using namespace vobj;

namespace {

// Two boxes of value 100 in a zero volume, 4x4x4 and 2x3x2 voxels, and one voxel of 50.
Volume twoBoxes() {
  Volume v({16, 12, 10}, VoxelType::Int16, translation(dvec3(5, 6, 7)) * scaling(dvec3(0.5, 0.5, 2.0)));
  for (int k = 1; k < 5; ++k)
    for (int j = 1; j < 5; ++j)
      for (int i = 1; i < 5; ++i) v.setStoredValue(v.index(i, j, k), 100);
  for (int k = 6; k < 8; ++k)
    for (int j = 7; j < 10; ++j)
      for (int i = 10; i < 12; ++i) v.setStoredValue(v.index(i, j, k), 100);
  v.setStoredValue(v.index(14, 1, 1), 50);
  v.rescaleSlope = 2.0;  // physical values 0, 100 (stored 50) and 200 (stored 100)
  return v;
}

}  // namespace

TEST(ThresholdRegions, LargestPiecesOfTheRangeFirst) {
  const Volume v = twoBoxes();
  const io::ThresholdRegions r = io::thresholdRegions(v, 150, 250, 2);
  EXPECT_EQ(r.components, 2);
  ASSERT_EQ(r.voxels.size(), 2u);
  EXPECT_EQ(r.voxels[0], 64);
  EXPECT_EQ(r.voxels[1], 12);
  EXPECT_EQ(r.labels.type(), VoxelType::UInt8);
  EXPECT_EQ(r.labels.worldFromVoxel(), v.worldFromVoxel());
  const glm::ivec3 n = v.dims();
  for (int k = 0; k < n.z; ++k)
    for (int j = 0; j < n.y; ++j)
      for (int i = 0; i < n.x; ++i) {
        const bool big = i >= 1 && i < 5 && j >= 1 && j < 5 && k >= 1 && k < 5;
        const bool small = i >= 10 && i < 12 && j >= 7 && j < 10 && k >= 6 && k < 8;
        ASSERT_EQ(int(r.labels.value(i, j, k)), big ? 1 : small ? 2 : 0) << i << "," << j << "," << k;
      }
  // keep = 1 drops the smaller piece; the range is in physical values (stored 50 is 100).
  const io::ThresholdRegions one = io::thresholdRegions(v, 150, 250);
  EXPECT_EQ(int(one.labels.value(10, 7, 6)), 0);
  EXPECT_EQ(int(io::thresholdRegions(v, 90, 110).labels.value(14, 1, 1)), 1);
}

TEST(ThresholdRegions, DiagonalNeighboursArePiecesOfTheirOwn) {
  Volume v({4, 4, 4}, VoxelType::UInt8, dmat4(1.0));
  v.setStoredValue(v.index(1, 1, 1), 9);
  v.setStoredValue(v.index(2, 2, 1), 9);  // touches the first along an edge only
  EXPECT_EQ(io::thresholdRegions(v, 5, 10, 2).components, 2);
}

TEST(ThresholdRegions, EmptyRangeIsAnError) {
  const Volume v = twoBoxes();
  EXPECT_THROW(io::thresholdRegions(v, 300, 400), ArgumentError);
  EXPECT_THROW(io::thresholdRegions(v, 10, 5), ArgumentError);
  EXPECT_THROW(io::thresholdRegions(v, 0, 500, 0), ArgumentError);
}
