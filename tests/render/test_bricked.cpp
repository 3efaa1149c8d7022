// Bricked layout and min/max octree: exact values everywhere, conservative ranges, built once.
#include <gtest/gtest.h>

#include <random>

#include "vobj/core/error.h"
#include "vobj/core/voxel_ranges.h"
#include "vobj/render/accel/brick_octree.h"
#include "vobj/render/accel/bricked_volume.h"
#include "vobj/render/accel/gradient_records.h"
#include "vobj/render/kernels/reconstruction.h"
#include "vobj/render/phantoms/synthetic.h"

using namespace vobj;
using namespace vobj::render;

namespace {

template <class T>
void expectSameAsLinear(const Volume& v, int brickSize) {
  const BrickedVolume b(v, brickSize);
  const LinearAccessor<T> lin(v);
  const BrickedAccessor<T> bri(b);
  const glm::ivec3 n = v.dims();
  for (int k = 0; k < n.z; ++k)
    for (int j = 0; j < n.y; ++j)
      for (int i = 0; i < n.x; ++i) ASSERT_EQ(bri.fetch(i, j, k), lin.fetch(i, j, k)) << i << " " << j << " " << k;
  // Samples everywhere, including brick borders, the clamped margin and outside the box.
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.5f, 1.0f);
  for (int s = 0; s < 4000; ++s) {
    const glm::vec3 p(u(rng) * 0.0f + std::uniform_real_distribution<float>(-1.5f, float(n.x) + 0.5f)(rng),
                      std::uniform_real_distribution<float>(-1.5f, float(n.y) + 0.5f)(rng),
                      std::uniform_real_distribution<float>(-1.5f, float(n.z) + 0.5f)(rng));
    ASSERT_EQ(trilinear(bri, p), trilinear(lin, p));
    const glm::vec3 gb = gradient(bri, p), gl = gradient(lin, p);
    ASSERT_EQ(gb, gl);
  }
  // Exactly on brick borders.
  for (int i = 0; i < n.x; i += std::max(1, brickSize - 1))
    for (float f : {0.0f, 0.5f, 0.999f}) {
      const glm::vec3 p(float(i) + f, float(n.y) * 0.5f, float(n.z) - 1.0f);
      ASSERT_EQ(trilinear(bri, p), trilinear(lin, p));
      ASSERT_EQ(gradient(bri, p), gradient(lin, p));
    }
}

Volume noiseVolume(glm::ivec3 dims, VoxelType type) {
  return synth::makeVolume(dims, dvec3(1.0), type, [&](const dvec3& w) {
    return 100.0 + 90.0 * synth::hashNoise(int(std::lround(w.x * 3)), int(std::lround(w.y * 5)), int(std::lround(w.z * 7)), 11);
  });
}

}  // namespace

TEST(Bricked, ExactValuesEveryTypeOddSizesAndBorders) {
  for (const glm::ivec3 dims : {glm::ivec3(37, 19, 5), glm::ivec3(1, 1, 1), glm::ivec3(16, 17, 33), glm::ivec3(2, 40, 3)})
    for (int b : {2, 4, 8, 16, 32}) {
      SCOPED_TRACE(testing::Message() << dims.x << "x" << dims.y << "x" << dims.z << " brick " << b);
      expectSameAsLinear<std::uint8_t>(noiseVolume(dims, VoxelType::UInt8), b);
      expectSameAsLinear<std::int16_t>(noiseVolume(dims, VoxelType::Int16), b);
      expectSameAsLinear<std::uint16_t>(noiseVolume(dims, VoxelType::UInt16), b);
      expectSameAsLinear<float>(noiseVolume(dims, VoxelType::Float32), b);
    }
}

// What the packet kernels rely on: 32-bit offset tables equal to the 64-bit ones, and at least
// 8 bytes of storage after the last brick (4- and 8-byte loads at any voxel stay inside).
TEST(Bricked, ThirtyTwoBitOffsetsAndPadding) {
  for (const VoxelType t : {VoxelType::UInt8, VoxelType::Int16, VoxelType::Float32}) {
    const Volume v = noiseVolume({37, 19, 5}, t);
    const BrickedVolume b(v, 8);
    ASSERT_NE(b.offX32(), nullptr);
    for (int i = 0; i < 37; ++i) EXPECT_EQ(std::size_t(b.offX32()[i]), b.offX()[i]);
    for (int j = 0; j < 19; ++j) EXPECT_EQ(std::size_t(b.offY32()[j]), b.offY()[j]);
    for (int k = 0; k < 5; ++k) EXPECT_EQ(std::size_t(b.offZ32()[k]), b.offZ()[k]);
    EXPECT_GE(b.byteSize(), std::size_t(b.brickCount()) * 512u * voxelSize(t) + 8u);
  }
}

// Gradient records of a ramp v = c + i + 2j + 3k (c = 100, 0 for 8 bits): the value and its voxel
// central differences, 2 * (1, 2, 3) inside, one-sided (1, 2, 3) on the faces (the clamped
// neighbour is the voxel itself), 0 along an axis one voxel thick; at the voxel's bricked address.
TEST(Bricked, GradientRecordsHoldValuesAndCentralDifferences) {
  for (const glm::ivec3 dims : {glm::ivec3(37, 19, 5), glm::ivec3(1, 9, 7), glm::ivec3(16, 17, 33)})
    for (const VoxelType t : {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16})
      for (const int brick : {8, 32}) {
        SCOPED_TRACE(testing::Message() << dims.x << "x" << dims.y << "x" << dims.z << " " << toString(t) << " brick " << brick);
        Volume v(dims, t, dmat4(1.0));
        for (int k = 0; k < dims.z; ++k)
          for (int j = 0; j < dims.y; ++j)
            for (int i = 0; i < dims.x; ++i) v.setStoredValue(v.index(i, j, k), (t == VoxelType::UInt8 ? 0 : 100) + i + 2 * j + 3 * k);
        const BrickedVolume b(v, brick);
        const GradientRecords r(v, b);
        ASSERT_TRUE(r.available()) << r.reason();
        EXPECT_EQ(r.unsignedValue(), t == VoxelType::UInt16);
        EXPECT_GE(r.byteSize(), std::size_t(b.brickCount()) * std::size_t(brick * brick * brick) * 8u + 16u);
        const auto diff = [](int i, int n, int slope) { return n == 1 ? 0 : (i == 0 || i == n - 1) ? slope : 2 * slope; };
        for (int k = 0; k < dims.z; ++k)
          for (int j = 0; j < dims.y; ++j)
            for (int i = 0; i < dims.x; ++i) {
              const std::int16_t* rec = r.data() + 4 * b.address(i, j, k);
              ASSERT_EQ(rec[0], std::int16_t(v.storedValue(v.index(i, j, k)))) << i << " " << j << " " << k;
              ASSERT_EQ(rec[1], diff(i, dims.x, 1)) << i << " " << j << " " << k;
              ASSERT_EQ(rec[2], diff(j, dims.y, 2)) << i << " " << j << " " << k;
              ASSERT_EQ(rec[3], diff(k, dims.z, 3)) << i << " " << j << " " << k;
            }
      }
}

// Unsigned 16-bit values above 32767 keep their 16 bits (read back unsigned); float voxels and
// central differences beyond 16 bits make the records unavailable (the kernel then gathers).
TEST(Bricked, GradientRecordsOnlyWhereExact) {
  Volume high({6, 5, 4}, VoxelType::UInt16, dmat4(1.0));
  for (std::int64_t n = 0; n < high.voxelCount(); ++n) high.setStoredValue(std::size_t(n), 60000.0 + double(n));
  const GradientRecords hr(high, BrickedVolume(high, 8));
  ASSERT_TRUE(hr.available());
  EXPECT_TRUE(hr.unsignedValue());
  const BrickedVolume hb(high, 8);
  EXPECT_EQ(std::uint16_t(hr.data()[4 * hb.address(5, 4, 3)]), std::uint16_t(high.storedValue(high.index(5, 4, 3))));

  const Volume f = noiseVolume({8, 8, 8}, VoxelType::Float32);
  const GradientRecords fr(f, BrickedVolume(f, 8));
  EXPECT_FALSE(fr.available());
  EXPECT_EQ(fr.data(), nullptr);
  EXPECT_FALSE(fr.reason().empty());

  Volume steep({8, 8, 8}, VoxelType::Int16, dmat4(1.0));
  for (int k = 0; k < 8; ++k)
    for (int j = 0; j < 8; ++j)
      for (int i = 0; i < 8; ++i) steep.setStoredValue(steep.index(i, j, k), i < 4 ? -20000.0 : 20000.0);
  const GradientRecords sr(steep, BrickedVolume(steep, 8));
  EXPECT_FALSE(sr.available()) << "a difference of 40000 does not fit 16 bits";
  EXPECT_FALSE(sr.reason().empty());

  auto src = synth::makeSource("n", noiseVolume({20, 20, 20}, VoxelType::Int16));
  const std::uint64_t before = src->derivedBuildCount();
  EXPECT_EQ(&GradientRecords::of(*src, 8), &GradientRecords::of(*src, 8));
  EXPECT_EQ(src->derivedBuildCount(), before + 2);  // the bricked volume and the records, once
}

TEST(Bricked, RejectsBadBrickSizes) {
  const Volume v = noiseVolume({8, 8, 8}, VoxelType::UInt8);
  EXPECT_THROW(BrickedVolume(v, 12), ArgumentError);
  EXPECT_THROW(BrickedVolume(v, 1), ArgumentError);
  EXPECT_THROW(MinMaxOctree(v, nullptr, 8, 16), ArgumentError);
}

TEST(Bricked, BuiltOncePerSourceAndShared) {
  auto src = synth::makeSource("n", noiseVolume({20, 20, 20}, VoxelType::Int16));
  const std::uint64_t before = src->derivedBuildCount();
  const BrickedVolume& a = BrickedVolume::of(*src, 8);
  const BrickedVolume& b = BrickedVolume::of(*src, 8);
  EXPECT_EQ(&a, &b);
  const MinMaxOctree& t1 = MinMaxOctree::of(*src, 8, 2);
  const MinMaxOctree& t2 = MinMaxOctree::of(*src, 8, 2);
  EXPECT_EQ(&t1, &t2);
  EXPECT_EQ(src->derivedBuildCount(), before + 2);
}

// Every trilinear sample whose cell lies in a node stays within the node's range, and the label of
// its nearest voxel is in the node's label set: the ranges cover what classification reads.
TEST(Bricked, OctreeRangesCoverEverySampleOfANode) {
  const glm::ivec3 dims(29, 23, 18);
  const Volume v = noiseVolume(dims, VoxelType::Float32);
  const Volume labels = synth::makeVolume(dims, dvec3(1.0), VoxelType::UInt8, [](const dvec3& w) {
    return double((int(std::floor(w.x / 3.0)) + 2 * int(std::floor(w.z / 4.0)) + 100) % 7);
  });
  const MinMaxOctree tree(v, &labels, 8, 2);
  ASSERT_EQ(tree.levelCount(), 3);
  const LinearAccessor<float> lin(v);
  std::mt19937 rng(5);
  for (int s = 0; s < 20000; ++s) {
    const glm::vec3 p(std::uniform_real_distribution<float>(-0.5f, dims.x - 0.5f)(rng),
                      std::uniform_real_distribution<float>(-0.5f, dims.y - 0.5f)(rng),
                      std::uniform_real_distribution<float>(-0.5f, dims.z - 0.5f)(rng));
    const glm::ivec3 c = glm::clamp(glm::ivec3(glm::floor(p)), glm::ivec3(0), dims - 1);
    const float x = trilinear(lin, p);
    const int label = labelAt(labels, p);
    for (int l = 0; l < tree.levelCount(); ++l) {
      const auto& lv = tree.level(l);
      const glm::ivec3 node = c >> lv.shift;
      const std::size_t i = lv.index(node.x, node.y, node.z);
      ASSERT_LE(lv.lo[i], x);
      ASSERT_GE(lv.hi[i], x);
      ASSERT_TRUE(lv.labels[i] & (std::uint64_t(1) << label));
    }
  }
}

TEST(Bricked, NonFiniteVoxelsMakeRangesUnknown) {
  Volume v = noiseVolume({10, 10, 10}, VoxelType::Float32);
  v.voxels<float>()[v.index(5, 5, 5)] = std::numeric_limits<float>::infinity();
  const MinMaxOctree tree(v, nullptr, 8, 2);
  const auto& leaves = tree.leaves();
  EXPECT_TRUE(std::isnan(leaves.lo[leaves.index(2, 2, 2)]));  // cells 4..5 read voxel 5 (c + 1)
  EXPECT_TRUE(std::isnan(leaves.lo[leaves.index(1, 2, 2)]) == false);
  EXPECT_TRUE(std::isnan(tree.bricks().lo[0]));
}

// Leaf ranges are exactly the min and max of the stored values in [c0, c0 + L] per axis, clamped
// to the grid (the separable passes of integer volumes and the direct loop of float ones alike).
TEST(Bricked, LeafRangesAreExactClampedBoxes) {
  for (const VoxelType t : {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16, VoxelType::Float32})
    for (const int leaf : {2, 4, 8}) {
      const Volume v = noiseVolume({37, 21, 11}, t);
      const MinMaxOctree tree(v, nullptr, 8, leaf);
      const MinMaxOctree::Level& l = tree.leaves();
      for (int z = 0; z < l.nodes.z; ++z)
        for (int y = 0; y < l.nodes.y; ++y)
          for (int x = 0; x < l.nodes.x; ++x) {
            float lo = INFINITY, hi = -INFINITY;
            for (int k = z * leaf; k <= std::min(z * leaf + leaf, v.dims().z - 1); ++k)
              for (int j = y * leaf; j <= std::min(y * leaf + leaf, v.dims().y - 1); ++j)
                for (int i = x * leaf; i <= std::min(x * leaf + leaf, v.dims().x - 1); ++i) {
                  lo = std::min(lo, float(v.storedValue(v.index(i, j, k))));
                  hi = std::max(hi, float(v.storedValue(v.index(i, j, k))));
                }
            ASSERT_EQ(l.lo[l.index(x, y, z)], lo) << toString(t) << " leaf " << leaf << " at " << x << " " << y << " " << z;
            ASSERT_EQ(l.hi[l.index(x, y, z)], hi) << toString(t) << " leaf " << leaf << " at " << x << " " << y << " " << z;
          }
    }
}

// A generated volume carries the block ranges taken while each slice was written, and the octree
// of its default leaf size takes its leaves from them: the same leaves as the octree of the same
// voxels without them (a pass of its own). Writing a voxel afterwards drops the ranges, so the
// octree sees the new value.
TEST(Bricked, OctreeLeavesFromRangesTakenWhileGenerating) {
  for (const VoxelType t : {VoxelType::UInt8, VoxelType::Int16, VoxelType::Float32}) {
    const Volume v = noiseVolume({37, 21, 11}, t);
    ASSERT_NE(v.ranges(), nullptr) << toString(t);
    EXPECT_EQ(v.ranges()->blockSize(), 4);
    Volume bare = v;
    (void)bare.rawBytes();  // a non-const access: the ranges are dropped
    ASSERT_EQ(bare.ranges(), nullptr);
    const MinMaxOctree fromRanges(v, nullptr, 8, 4), fromPass(bare, nullptr, 8, 4);
    for (int l = 0; l < fromRanges.levelCount(); ++l) {
      EXPECT_EQ(fromRanges.level(l).lo, fromPass.level(l).lo) << toString(t) << " level " << l;
      EXPECT_EQ(fromRanges.level(l).hi, fromPass.level(l).hi) << toString(t) << " level " << l;
    }
    Volume changed = v;
    changed.setStoredValue(changed.index(36, 20, 10), 250.0);
    const MinMaxOctree after(changed, nullptr, 8, 4);
    EXPECT_EQ(after.leaves().hi[after.leaves().index(9, 5, 2)], 250.0f) << toString(t);
  }
}
