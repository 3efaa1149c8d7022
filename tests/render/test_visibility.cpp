// Per-object visibility: conservative (no transparent verdict for a node holding a visible
// sample), keyed on classification inputs only.
#include <gtest/gtest.h>

#include <random>

#include "vobj/render/accel/brick_octree.h"
#include "vobj/render/accel/visibility.h"
#include "vobj/render/kernels/shading.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/renderers/segmented_renderer.h"

using namespace vobj;
using namespace vobj::render;

TEST(Visibility, AlphaRangeTestIsConservative) {
  std::mt19937 rng(9);
  const std::vector<TransferFunction> tfs = {
      synth::rampTransfer(50.0f, 170.0f, glm::vec3(1.0f), 0.12f),
      TransferFunction({{0.0f, glm::vec3(1), 0.0f}, {10.0f, glm::vec3(1), 0.0f}, {10.5f, glm::vec3(1), 0.3f},
                        {11.0f, glm::vec3(1), 0.0f}, {100.0f, glm::vec3(1), 0.0f}}),
      TransferFunction({{-1000.0f, glm::vec3(1), 0.0f}, {3000.0f, glm::vec3(1), 0.0f}}),
      synth::ctTransfer()};
  for (const TransferFunction& tf : tfs) {
    const TransferTable table(tf, 0.5, 1.0, 256);
    const AlphaRangeTest test(table);
    for (int s = 0; s < 3000; ++s) {
      float lo = std::uniform_real_distribution<float>(-1200.0f, 3200.0f)(rng);
      float hi = lo + std::exponential_distribution<float>(0.05f)(rng);
      bool any = false;
      for (int i = 0; i <= 64 && !any; ++i) any = table.lookup(lo + (hi - lo) * float(i) / 64.0f).a > 0.0f;
      if (any) {
        ASSERT_TRUE(test.visible(lo, hi)) << lo << " " << hi;
      }
      if (test.visible(lo, hi)) {
        ASSERT_GT(table.maxAlpha(lo - 50.0f, hi + 50.0f), 0.0f);
      }
    }
    EXPECT_TRUE(test.visible(NAN, 1.0f) || table.fullyTransparent());
  }
}

// A leaf marked transparent holds no sample with non-zero alpha (labels and clip planes included).
TEST(Visibility, TransparentLeavesHoldOnlyTransparentSamples) {
  Scene scene = synth::torsoScene({48, 32, 40}, {8.0, 8.0, 8.0}, 32, 32);
  scene.objects[0].clipPlanes.push_back({dvec3(1.0, 0.2, 0.0), 30.0});
  const auto prepared = prepareObjects(scene);
  const PreparedObject& o = prepared[0];
  const MinMaxOctree tree(*o.volume, o.labels, 8, 2);
  const ObjectVisibility vis = computeVisibility(o, tree);
  EXPECT_GT(vis.visibleLeaves, 0u);
  EXPECT_LT(vis.visibleLeaves, tree.leaves().count());
  const LinearAccessor<std::int16_t> acc(*o.volume);
  const FrameLights lights = FrameLights::from(scene);
  std::mt19937 rng(2);
  int checked = 0;
  for (int s = 0; s < 200000; ++s) {
    const glm::vec3 p(std::uniform_real_distribution<float>(-0.5f, o.dims.x - 0.5f)(rng),
                      std::uniform_real_distribution<float>(-0.5f, o.dims.y - 0.5f)(rng),
                      std::uniform_real_distribution<float>(-0.5f, o.dims.z - 0.5f)(rng));
    bool inside = true;
    for (const auto& pl : o.voxelClipPlanes) inside = inside && glm::dot(dvec3(pl), dvec3(p)) <= pl.w;
    if (!inside) continue;
    const glm::ivec3 c = glm::clamp(glm::ivec3(glm::floor(p)), glm::ivec3(0), o.dims - 1);
    if (vis.leafVisible(c)) continue;
    glm::vec4 out;
    ++checked;
    ASSERT_FALSE(sampleObject(o, acc, p, glm::vec3(0, 0, 1), lights, out)) << p.x << " " << p.y << " " << p.z;
  }
  EXPECT_GT(checked, 1000);
}

TEST(Visibility, RebuiltOnlyWhenClassificationChanges) {
  Scene scene = synth::overlappingPair(0.25, VoxelType::Int16, 32, 32, 32);
  SegmentedRenderer r;
  r.render(scene);
  const std::uint64_t builds = r.visibilityBuildCount();
  const std::uint64_t derived0 = scene.sources[0]->derivedBuildCount(), derived1 = scene.sources[1]->derivedBuildCount();
  EXPECT_EQ(builds, 2u);
  // Transform and camera changes: no brick, octree or visibility rebuild.
  scene.objects[0].worldFromObject = translation({5.0, -3.0, 2.0}) * rotation({0, 0, 1}, 30.0) * scaling(dvec3(1.3));
  scene.camera.position += dvec3(10.0, 0.0, 5.0);
  r.render(scene);
  EXPECT_EQ(r.visibilityBuildCount(), builds);
  EXPECT_EQ(scene.sources[0]->derivedBuildCount(), derived0);
  EXPECT_EQ(scene.sources[1]->derivedBuildCount(), derived1);
  // Material and colour changes do not change visibility either.
  scene.objects[1].material.specular = 0.9f;
  r.render(scene);
  EXPECT_EQ(r.visibilityBuildCount(), builds);
  // Transfer function change: that object only.
  scene.objects[0].transfer = synth::rampTransfer(100.0f, 180.0f, glm::vec3(1.0f), 0.2f);
  r.render(scene);
  EXPECT_EQ(r.visibilityBuildCount(), builds + 1);
  // Clip plane change: that object only.
  scene.objects[1].clipPlanes.push_back({dvec3(0, 0, 1), 0.0});
  r.render(scene);
  EXPECT_EQ(r.visibilityBuildCount(), builds + 2);
  EXPECT_EQ(scene.sources[0]->derivedBuildCount(), derived0);
  EXPECT_EQ(scene.sources[1]->derivedBuildCount(), derived1);
  // Back to a known classification: served from the cache.
  scene.objects[1].clipPlanes.clear();
  r.render(scene);
  EXPECT_EQ(r.visibilityBuildCount(), builds + 2);
}

// Leaves are classified only inside bricks whose own range may be visible (computeVisibility):
// every leaf must get the verdict it gets tested on its own, which an octree whose bricks are its
// leaves gives (brick size = leaf size). Labels and regions, clip planes, non-finite voxels,
// rescaled values and transfer functions whose visible band is narrower than a brick's range.
TEST(Visibility, BricksTestedFirstGiveEveryLeafItsOwnVerdict) {
  std::vector<Scene> scenes;
  scenes.push_back(synth::torsoScene({48, 32, 40}, {8.0, 8.0, 8.0}, 32, 32));
  scenes.back().objects[0].clipPlanes.push_back({dvec3(1.0, 0.2, 0.0), 30.0});
  for (const float band : {0.5f, 20.0f}) {
    Volume v = synth::makeVolume({45, 38, 29}, dvec3(1.0), VoxelType::Float32, [](const dvec3& p) {
      return 100.0 + 90.0 * std::sin(0.21 * p.x) * std::cos(0.17 * p.y) +
             5.0 * synth::hashNoise(int(p.x), int(p.y), int(p.z), 3);
    });
    v.setStoredValue(v.index(30, 5, 7), std::nan(""));
    v.rescaleSlope = 0.5;
    v.rescaleIntercept = 20.0;
    Scene s = synth::singleObjectScene();
    s.sources = {synth::makeSource("wave", std::move(v))};
    s.objects[0].source = s.sources[0];
    // Stored 170 (physical 105) and up: the wave's crests only.
    s.objects[0].transfer = TransferFunction({{105.0f, glm::vec3(1), 0.0f},
                                              {105.0f + band, glm::vec3(1), 0.4f},
                                              {105.0f + 2 * band, glm::vec3(1), 0.0f}});
    scenes.push_back(s);
  }
  for (const Scene& scene : scenes) {
    const auto prepared = prepareObjects(scene);
    const PreparedObject& o = prepared[0];
    const MinMaxOctree tree(*o.volume, o.labels, 8, 2), leavesOnly(*o.volume, o.labels, 2, 2);
    const ObjectVisibility vis = computeVisibility(o, tree), own = computeVisibility(o, leavesOnly);
    EXPECT_EQ(vis.visible.front(), own.visible.front());
    EXPECT_EQ(vis.visibleLeaves, own.visibleLeaves);
    EXPECT_GT(vis.visibleLeaves, 0u);
    EXPECT_LT(vis.visibleBricks, tree.bricks().count()) << "every brick visible: the bricks skip nothing";
  }
}
