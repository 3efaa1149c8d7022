// The segmented renderer gives the reference's image and takes a subset of its samples: exactly
// the grid samples the reference takes, minus those proven transparent.
#include <gtest/gtest.h>

#include <algorithm>
#include <set>

#include "vobj/core/parallel.h"
#include "vobj/render/accel/brick_slots.h"
#include "vobj/render/accel/gradient_records.h"
#include "vobj/render/kernels/shading.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/renderers/render_stats.h"
#include "vobj/render/renderers/segmented_renderer.h"
#include "brute_force.h"
#if __has_include("vobj/render/renderers/reference_renderer.h")
#include "vobj/render/renderers/reference_renderer.h"
#define VOBJ_TEST_HAVE_REFERENCE 1
#endif

using namespace vobj;
using namespace vobj::render;
using vobj::render::test::BruteSample;
using vobj::render::test::bruteForce;
using vobj::render::test::maxAlpha;
using vobj::render::test::maxDiff;

namespace {

// Compares segmented (several option sets) against the brute-force loop and the reference.
void expectMatchesReference(const Scene& scene, const std::string& what) {
  SCOPED_TRACE(what);
  const Image expected = bruteForce(scene);
  EXPECT_GT(maxAlpha(expected), 0.05f) << "scene shows nothing: the comparison would be vacuous";
#ifdef VOBJ_TEST_HAVE_REFERENCE
  ReferenceRenderer ref;
  EXPECT_LE(maxDiff(ref.render(scene), expected), 1e-6f) << "brute force differs from ReferenceRenderer";
#endif
  for (const int brick : {8, 16, 32})
    for (const test::KernelVariant& v : test::kKernelVariants) {
      if (!v.runsHere()) continue;
      const SegmentedOptions o = v.options(brick, brick == 16 ? 7 : 32);  // odd tiles too
      SegmentedRenderer seg(o);
      RenderStats st;
      const Image got = seg.render(scene, &st);
      EXPECT_LE(maxDiff(got, expected), 1e-4f) << v.name << ", brick " << brick;
    }
}

double counterOf(const RenderStats& st, const std::string& name) {
  for (const auto& [k, v] : st.counters)
    if (k == name) return v;
  ADD_FAILURE() << "no counter " << name;
  return 0.0;
}

}  // namespace

TEST(Segmented, OneObjectEveryVoxelType) {
  for (const VoxelType t : {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16, VoxelType::Float32})
    expectMatchesReference(synth::singleObjectScene(t, 40, 40, 40), toString(t));
}

// One render with the packet kernels and one without (same options otherwise), with their stats.
struct PacketAndScalar {
  Image packet, scalar;
  RenderStats sp, ss;
};
// The packet render reads gradient records where the source has them; a third render without
// them must give the same bits and counts.
PacketAndScalar renderBoth(const Scene& s, int brick = 8, int leaf = 2) {
  SegmentedOptions o;
  o.brickSize = brick;
  o.leafSize = leaf;
  o.recordsFromFirstUse = true;  // records in the first frame (by default from the second)
  SegmentedRenderer packet(o);
  o.gradientRecords = false;
  SegmentedRenderer gathering(o);
  o.simd = false;
  SegmentedRenderer scalar(o);
  PacketAndScalar r;
  r.packet = packet.render(s, &r.sp);
  r.scalar = scalar.render(s, &r.ss);
  RenderStats sg;
  const Image g = gathering.render(s, &sg);
  EXPECT_EQ(maxDiff(r.packet, g), 0.0f) << "gradient records changed the image";
  EXPECT_EQ(r.sp.samples, sg.samples);
  EXPECT_EQ(counterOf(sg, "packet_record_samples"), 0.0);
  EXPECT_EQ(counterOf(r.ss, "packet_record_samples"), 0.0);
  EXPECT_EQ(counterOf(r.ss, "packet_lanes"), 0.0);
  if (counterOf(r.sp, "packet_brick_passes") > 0.0) {
    const double lanes = double(SegmentedRenderer::packetLanesAvailable());
    EXPECT_EQ(counterOf(r.sp, "packet_lanes"), lanes);
    // One shade call per mono step with a working lane, each with at most `lanes` of them (record
    // samples count the multi kernel's too: the bound holds without multi segments).
    const double calls = counterOf(r.sp, "packet_shade_calls");
    EXPECT_LE(calls, counterOf(r.sp, "packet_steps"));
    if (r.sp.multiSamples == 0) {
      EXPECT_GE(calls * lanes, counterOf(r.sp, "packet_record_samples"));
    }
    if (counterOf(r.sp, "packet_record_samples") > 0.0) {
      EXPECT_GT(calls, 0.0);
    }
  }
  EXPECT_EQ(counterOf(r.ss, "packet_shade_calls"), 0.0);
  // The widest kernels (two vectors per value) ran above; the one-vector ones must give the same
  // bits and counts (the same operations in the same order, lane by lane). Other targets: the
  // VOBJ_SIMD variants of this test (tests/render/CMakeLists.txt).
  if (const int lanes = SegmentedRenderer::packetLanesAvailable() / 2; lanes > 0) {
    SegmentedOptions on;
    on.brickSize = brick;
    on.leafSize = leaf;
    on.simdLanes = lanes;
    SegmentedRenderer narrower(on);
    RenderStats sn;
    const Image in = narrower.render(s, &sn);
    EXPECT_EQ(maxDiff(r.packet, in), 0.0f) << SegmentedRenderer::packetLanesAvailable() << " and " << lanes
                                            << " lanes differ";
    EXPECT_EQ(r.sp.samples, sn.samples);
    EXPECT_EQ(r.sp.earlyTerminations, sn.earlyTerminations);
    // (Record samples may differ: a packet reads records only when all its lanes' cells are inner.)
    if (counterOf(sn, "packet_brick_passes") > 0.0) {
      EXPECT_EQ(counterOf(sn, "packet_lanes"), double(lanes));
    }
  }
  return r;
}

Light directionalLight(const dvec3& direction) {
  Light l;
  l.type = Light::Type::Directional;
  l.direction = direction;
  return l;
}

// The packet kernel repeats the scalar kernel's float operations in the same order without fused
// multiply-adds, so on a baseline x86-64 build (no FMA) the two images are bit-identical: the
// tolerance is 0. A build whose scalar code the compiler may contract into FMAs (-march=native)
// gets 1e-6.
#ifdef __FMA__
constexpr float kPacketTolerance = 1e-6f;
#else
constexpr float kPacketTolerance = 0.0f;
#endif
TEST(Segmented, PacketKernelGivesTheScalarKernelsImage) {
  if (!SegmentedRenderer::packetKernelAvailable()) GTEST_SKIP() << "no SIMD target for the packet kernels here (or VOBJ_SIMD=0)";
  for (const VoxelType t : {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16, VoxelType::Float32}) {
    SCOPED_TRACE(toString(t));
    Scene s = synth::singleObjectScene(t, 40, 48, 40);
    Light key = directionalLight(dvec3(0.3, -1.0, -0.4));
    key.color = glm::vec3(1.0f, 0.9f, 0.8f);
    key.intensity = 0.7f;
    s.lights.push_back(key);
    s.objects[0].material.shininess = 12.0f;
    s.objects[0].material.emissive = glm::vec3(0.01f, 0.0f, 0.02f);
    s.objects[0].worldFromObject = rotation({1, 2, 0.5}, 27.0) * scaling({1.2, 0.9, 1.0});
    s.objects[0].clipPlanes.push_back({dvec3(0.2, 1.0, 0.1), 3.0});
    // Shininess 300: most highlights underflow (base below 1e-18 before the last squaring).
    for (const float shininess : {12.0f, 300.0f})
    for (const float et : {1.0f, 0.6f})
      for (const bool shading : {true, false}) {
        if (shininess > 12.0f && (!shading || et < 1.0f)) continue;
        s.objects[0].material.shininess = shininess;
        s.render.earlyTermination = et;
        s.objects[0].shading = shading;
        const auto [a, b, sp, ss] = renderBoth(s);
        EXPECT_GT(counterOf(sp, "packet_brick_passes"), 0.0) << "the packet kernel did not run";
        EXPECT_EQ(counterOf(ss, "packet_brick_passes"), 0.0);
        if (t == VoxelType::Float32)
          EXPECT_EQ(counterOf(sp, "packet_record_samples"), 0.0) << "float sources have no records";
        else
          EXPECT_GT(counterOf(sp, "packet_record_samples"), 0.5 * double(sp.monoSamples)) << "records unused";
        EXPECT_GT(maxAlpha(a), 0.05f);
        EXPECT_LE(maxDiff(a, b), kPacketTolerance) << "early termination " << et << " shading " << shading << " shininess "
                                         << shininess;
        EXPECT_EQ(sp.samples, ss.samples);
        EXPECT_EQ(sp.earlyTerminations, ss.earlyTerminations);
        EXPECT_EQ(counterOf(sp, "contributing_samples"), counterOf(ss, "contributing_samples"));
      }
  }
}

// Label regions with their own tables and materials (shininess differing per lane, 0 included):
// the packet kernel's per-lane regions give the scalar kernel's image.
TEST(Segmented, PacketKernelWithLabelRegions) {
  if (!SegmentedRenderer::packetKernelAvailable()) GTEST_SKIP() << "no SIMD target for the packet kernels here (or VOBJ_SIMD=0)";
  Scene s = synth::torsoScene({48, 32, 40}, {8.0, 8.0, 8.0}, 48, 40);
  ASSERT_GE(s.objects[0].regions.size(), 4u);
  const float shininess[] = {8.0f, 64.0f, 0.0f, 5.0f, 1.0f, 17.0f, 32.0f, 3.0f};
  for (std::size_t r = 0; r < s.objects[0].regions.size(); ++r) {
    Material& m = s.objects[0].regions[r].material;
    m.shininess = shininess[r % 8];
    m.ambient = 0.2f + 0.05f * float(r);
    m.emissive = glm::vec3(0.01f * float(r), 0.0f, 0.005f);
  }
  s.objects[0].worldFromObject = rotation({0, 0, 1}, 20.0) * scaling(dvec3(0.9));
  s.lights.push_back(directionalLight(dvec3(-0.2, -1.0, -0.5)));
  for (const int brick : {8, 16}) {
    const auto [a, b, sp, ss] = renderBoth(s, brick);
    EXPECT_GT(counterOf(sp, "packet_brick_passes"), 0.0) << "the packet kernel did not run";
    EXPECT_GT(maxAlpha(a), 0.05f);
    EXPECT_LE(maxDiff(a, b), kPacketTolerance) << "brick " << brick;
    EXPECT_EQ(counterOf(sp, "contributing_samples"), counterOf(ss, "contributing_samples"));
  }
}

// Multi-object segments: the packet kernel samples every active object of 8 rays per step and
// composites them in scene order, giving the scalar multi renderer's image.
TEST(Segmented, PacketKernelForMultiObjectSegments) {
  if (!SegmentedRenderer::packetKernelAvailable()) GTEST_SKIP() << "no SIMD target for the packet kernels here (or VOBJ_SIMD=0)";
  Scene pair = synth::overlappingPair(0.6, VoxelType::Int16, 36, 48, 40);
  Scene three = synth::manyObjects(3, VoxelType::Float32, 32, 48, 48);
  for (Scene* s : {&pair, &three}) {
    s->lights.push_back(directionalLight(dvec3(0.5, -1.0, -0.3)));
    for (const float et : {1.0f, 0.7f}) {
      s->render.earlyTermination = et;
      const auto [a, b, sp, ss] = renderBoth(*s);
      EXPECT_GT(counterOf(sp, "packet_multi_groups"), 0.0) << "no multi segment ran the packet kernel";
      EXPECT_GT(sp.multiSamples, 0u);
      EXPECT_EQ(sp.multiSamples, ss.multiSamples);
      EXPECT_EQ(sp.samplesPerObject, ss.samplesPerObject);
      EXPECT_EQ(sp.earlyTerminations, ss.earlyTerminations);
      EXPECT_GT(maxAlpha(a), 0.05f);
      EXPECT_LE(maxDiff(a, b), kPacketTolerance) << s->objects.size() << " objects, early termination " << et;
    }
  }
}

// Odd grid sizes (1 voxel thick, not a multiple of the brick): clamped borders, bricks cut by the
// volume edge, voxel pairs that are not adjacent in memory. Every voxel type.
TEST(Segmented, PacketKernelOnOddGrids) {
  if (!SegmentedRenderer::packetKernelAvailable()) GTEST_SKIP() << "no SIMD target for the packet kernels here (or VOBJ_SIMD=0)";
  for (const glm::ivec3 dims : {glm::ivec3(37, 19, 5), glm::ivec3(1, 9, 7), glm::ivec3(2, 40, 3), glm::ivec3(17, 17, 17)})
    for (const VoxelType t : {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16, VoxelType::Float32}) {
      SCOPED_TRACE(testing::Message() << dims.x << "x" << dims.y << "x" << dims.z << " " << toString(t));
      Scene s = synth::singleObjectScene(t, 8, 40, 32);
      s.sources[0] = synth::makeSource("noise", synth::makeVolume(dims, dvec3(1.0), t, [](const dvec3& w) {
                                         return 100.0 + 90.0 * synth::hashNoise(int(std::lround(w.x * 3)),
                                                                                int(std::lround(w.y * 5)),
                                                                                int(std::lround(w.z * 7)), 5);
                                       }));
      s.objects[0].source = s.sources[0];
      s.objects[0].transfer = synth::rampTransfer(90.0f, 180.0f, glm::vec3(0.9f, 0.7f, 0.5f), 0.5f);
      s.objects[0].worldFromObject = rotation({0.3, 1.0, 0.2}, 35.0);
      s.camera = synth::framingCamera(dvec3(0.0), 0.6 * glm::length(dvec3(dims)));
      s.render.stepMm = 0.3;
      for (const int brick : {4, 8}) {
        const auto [a, b, sp, ss] = renderBoth(s, brick, 2);
        EXPECT_GT(counterOf(sp, "packet_brick_passes"), 0.0);
        EXPECT_GT(maxAlpha(a), 0.05f);
        EXPECT_LE(maxDiff(a, b), kPacketTolerance) << "brick " << brick;
        EXPECT_EQ(sp.samples, ss.samples);
      }
      // A negative rescale slope (physical = -0.5 stored + 150): values and gradients flip.
      Volume rescaled = s.sources[0]->volume();
      rescaled.rescaleSlope = -0.5;
      rescaled.rescaleIntercept = 150.0;
      s.sources[0] = synth::makeSource("rescaled", std::move(rescaled));
      s.objects[0].source = s.sources[0];
      s.objects[0].transfer = synth::rampTransfer(70.0f, 110.0f, glm::vec3(0.5f, 0.8f, 0.9f), 0.5f);
      const auto [a, b, sp, ss] = renderBoth(s, 8, 2);
      EXPECT_GT(counterOf(sp, "packet_brick_passes"), 0.0);
      EXPECT_GT(maxAlpha(a), 0.05f) << "rescaled";
      EXPECT_LE(maxDiff(a, b), kPacketTolerance) << "rescaled";
    }
}

// Gradient records for unsigned 16-bit values above 32767 (read back unsigned) and in multi
// segments; a source whose central differences exceed 16 bits has none, and the kernel gathers.
TEST(Segmented, PacketKernelWithAndWithoutGradientRecords) {
  if (!SegmentedRenderer::packetKernelAvailable()) GTEST_SKIP() << "no SIMD target for the packet kernels here (or VOBJ_SIMD=0)";
  Scene s = synth::singleObjectScene(VoxelType::UInt16, 36, 40, 40);
  Volume high = s.sources[0]->volume();
  for (std::int64_t n = 0; n < high.voxelCount(); ++n)
    high.setStoredValue(std::size_t(n), high.storedValue(std::size_t(n)) * 20.0 + 40000.0);
  high.rescaleSlope = 0.05;
  high.rescaleIntercept = -2000.0;  // the physical values of the original volume again
  s.sources[0] = synth::makeSource("high", std::move(high));
  s.objects[0].source = s.sources[0];
  s.objects[0].worldFromObject = rotation({1, 0.5, 0.2}, 31.0);
  s.lights.push_back(directionalLight(dvec3(0.2, -1.0, -0.6)));
  {
    const auto [a, b, sp, ss] = renderBoth(s);
    EXPECT_GT(maxAlpha(a), 0.05f);
    EXPECT_LE(maxDiff(a, b), kPacketTolerance) << "values above 32767";
    EXPECT_GT(counterOf(sp, "packet_record_samples"), 0.5 * double(sp.monoSamples));
  }
  Scene pair = synth::overlappingPair(0.6, VoxelType::Int16, 36, 48, 40);
  {
    const auto [a, b, sp, ss] = renderBoth(pair);
    EXPECT_GT(sp.multiSamples, 0u);
    EXPECT_GT(counterOf(sp, "packet_record_samples"), double(sp.monoSamples)) << "multi segments read no records";
    EXPECT_LE(maxDiff(a, b), kPacketTolerance) << "pair";
  }
  // Steps of +-20000 between neighbours: central differences of 40000, no records.
  Volume steep = pair.sources[0]->volume();
  for (std::int64_t n = 0; n < steep.voxelCount(); ++n)
    steep.setStoredValue(std::size_t(n), (n / 3) % 2 ? 20000.0 : -20000.0);
  pair.sources[0] = synth::makeSource("steep", std::move(steep));
  for (auto& o : pair.objects) o.source = pair.sources[0];
  for (auto& o : pair.objects) o.transfer = synth::rampTransfer(-1000.0f, 1000.0f, glm::vec3(0.8f), 0.3f);
  const auto [a, b, sp, ss] = renderBoth(pair);
  EXPECT_GT(counterOf(sp, "packet_brick_passes"), 0.0);
  EXPECT_EQ(counterOf(sp, "packet_record_samples"), 0.0);
  // The memory budget of derived brick data (brick_slots.h): with no room at all, a fresh
  // source's object gets neither bricks nor records and samples its linear voxels with the scalar
  // kernel, for the same image; its bricks are released with the source.
  {
    Scene fresh = s;
    fresh.sources[0] = synth::makeSource("fresh", fresh.sources[0]->volume());
    fresh.objects[0].source = fresh.sources[0];
    SegmentedOptions o;
    o.memoryBudgetBytes = 1;
    RenderStats st;
    const Image tiny = SegmentedRenderer(o).render(fresh, &st);
    EXPECT_EQ(counterOf(st, "linear_objects"), 1.0);
    EXPECT_EQ(counterOf(st, "record_bricks_filled"), 0.0);
    EXPECT_EQ(counterOf(st, "packet_brick_passes"), 0.0);
    o.memoryBudgetBytes = 0;
    o.recordsFromFirstUse = true;
    const Image full = SegmentedRenderer(o).render(fresh, &st);
    EXPECT_EQ(counterOf(st, "linear_objects"), 0.0);
    EXPECT_GT(counterOf(st, "packet_record_samples"), 0.0);
    EXPECT_GT(maxAlpha(full), 0.05f);
    EXPECT_LE(maxDiff(tiny, full), kPacketTolerance) << "tiny budget";
    const std::size_t withFresh = brickMemory().residentBytes;
    fresh.sources[0].reset();
    fresh.objects[0].source.reset();
    EXPECT_LT(brickMemory().residentBytes, withFresh) << "bricks not released with their source";
  }
  EXPECT_GT(maxAlpha(a), 0.05f);
  EXPECT_LE(maxDiff(a, b), kPacketTolerance) << "steep";
}

// Objects the packet kernel does not take (a non-integer shininess) run the scalar kernel, with
// the same image as the reference.
TEST(Segmented, PacketKernelDeclinesWhatItDoesNotImplement) {
  Scene s = synth::singleObjectScene(VoxelType::Int16, 32, 32, 32);
  s.objects[0].material.shininess = 7.5f;
  expectMatchesReference(s, "shininess 7.5");
  SegmentedRenderer seg;
  RenderStats st;
  seg.render(s, &st);
  EXPECT_EQ(counterOf(st, "packet_brick_passes"), 0.0);
}

TEST(Segmented, TwoObjectsAtEveryOverlap) {
  for (const double overlap : {0.0, 0.25, 0.5, 1.0})
    expectMatchesReference(synth::overlappingPair(overlap, VoxelType::Int16, 40, 48, 40),
                           "overlap " + std::to_string(overlap));
}

TEST(Segmented, ThreeAndEightObjectsRotatedSharedSources) {
  expectMatchesReference(synth::manyObjects(3, VoxelType::Float32, 32, 48, 48), "3 objects");
  Scene eight = synth::manyObjects(8, VoxelType::UInt16, 28, 56, 48);
  eight.objects[2].worldFromObject = eight.objects[2].worldFromObject * scaling({1.4, 0.8, 1.1});  // scaled
  eight.objects[5].clipPlanes.push_back({dvec3(1.0, 0.3, -0.2), 2.0});
  expectMatchesReference(eight, "8 objects");
}

TEST(Segmented, ClipPlanesOrthographicAndEarlyTermination) {
  Scene s = synth::overlappingPair(0.3, VoxelType::Float32, 36, 40, 40);
  s.objects[0].clipPlanes.push_back({dvec3(0.0, 0.0, 1.0), 4.0});
  s.objects[1].clipPlanes.push_back({dvec3(-1.0, 1.0, 0.0), 0.0});
  s.objects[1].clipPlanes.push_back({dvec3(0.0, -1.0, 0.3), 5.0});
  expectMatchesReference(s, "perspective");
  s.camera = synth::orthographicCamera(dvec3(0.0), 80.0, glm::normalize(dvec3(0.3, 1.0, -0.2)));
  expectMatchesReference(s, "orthographic oblique");
  for (auto& o : s.objects) o.transfer = synth::rampTransfer(20.0f, 120.0f, glm::vec3(0.8f, 0.5f, 0.2f), 0.9f);
  for (const float t : {0.3f, 0.9f, 0.99f, 1.0f}) {
    s.render.earlyTermination = t;
    expectMatchesReference(s, "early termination " + std::to_string(t));
  }
}

// Exact boundaries: the end samples of every object's interval are shortened to its boundary in
// every kernel alike (they leave the packet kernels for the scalar multi loop).
TEST(Segmented, ExactBoundariesGiveTheReferencesImage) {
  Scene pair = synth::overlappingPair(0.4, VoxelType::Int16, 40, 48, 40);
  pair.render.exactBoundaries = true;
  pair.render.stepMm = 1.7;
  expectMatchesReference(pair, "overlapping pair");
  Scene eight = synth::manyObjects(8, VoxelType::UInt16, 28, 56, 48);
  eight.render.exactBoundaries = true;
  eight.objects[5].clipPlanes.push_back({dvec3(1.0, 0.3, -0.2), 2.0});
  expectMatchesReference(eight, "8 objects, a clip plane");
  Scene torso = synth::torsoScene({48, 32, 40}, {8.0, 8.0, 8.0}, 40, 40);
  torso.render.exactBoundaries = true;
  torso.objects[0].clipPlanes.push_back({dvec3(0.0, 1.0, 0.0), 10.0});
  expectMatchesReference(torso, "torso, labels, a clip plane");
  Scene inside = synth::overlappingPair(0.5, VoxelType::Float32, 40, 32, 32);
  inside.render.exactBoundaries = true;
  inside.camera.position = dvec3(-5.0, -3.0, 2.0);
  inside.camera.target = dvec3(30.0, 40.0, 0.0);
  inside.camera.fovDegrees = 80.0;
  for (const float t : {0.5f, 1.0f}) {
    inside.render.earlyTermination = t;
    expectMatchesReference(inside, "eye inside, early termination " + std::to_string(t));
  }
}

TEST(Segmented, LabelRegions) {
  Scene s = synth::torsoScene({48, 32, 40}, {8.0, 8.0, 8.0}, 40, 40);
  expectMatchesReference(s, "torso");
  s.objects[0].clipPlanes.push_back({dvec3(0.0, 1.0, 0.0), 10.0});
  s.objects[0].worldFromObject = rotation({0, 0, 1}, 20.0) * scaling(dvec3(0.9));
  expectMatchesReference(s, "torso clipped rotated");
}

TEST(Segmented, CameraInsideAnObject) {
  Scene s = synth::overlappingPair(0.5, VoxelType::Int16, 40, 32, 32);
  s.camera.position = dvec3(-5.0, -3.0, 2.0);
  s.camera.target = dvec3(30.0, 40.0, 0.0);
  s.camera.fovDegrees = 80.0;
  expectMatchesReference(s, "eye inside");
}

// The samples the segmented renderer takes: (pixel, object, k) from the reference's own set, with
// every contributing reference sample present; positions are samplePosition() of that k in both.
TEST(Segmented, SamplesAreTheReferencesMinusTransparentOnes) {
  Scene s = synth::overlappingPair(0.4, VoxelType::Float32, 24, 12, 10);
  s.render.stepMm = 0.7;
  s.objects[1].clipPlanes.push_back({dvec3(0.0, 1.0, 1.0), 3.0});
  std::vector<BruteSample> ref;
  bruteForce(s, &ref);
  std::set<SampleRecord> all, contributing;
  for (const BruteSample& b : ref) {
    all.insert({b.x, b.y, b.object, b.k});
    if (b.contributes) contributing.insert({b.x, b.y, b.object, b.k});
  }
  ASSERT_GT(contributing.size(), 100u);
  for (int variant = 0; variant < 4; ++variant) {
    SegmentedOptions o;
    o.brickSize = 8;
    o.leafSize = 2;
    o.traversal = variant == 3 ? SegmentedOptions::Traversal::PerRay : SegmentedOptions::Traversal::BrickWise;
    o.simd = variant == 0;  // packet kernel where available
    o.brickCache = variant == 2;
    SCOPED_TRACE("variant " + std::to_string(variant));
    SegmentedRenderer seg(o);
    std::vector<SampleRecord> rec;
    seg.setSampleRecorder(&rec);
    RenderStats st;
    seg.render(s, &st);
    const std::set<SampleRecord> got(rec.begin(), rec.end());
    EXPECT_EQ(got.size(), rec.size()) << "a sample was taken twice";
    EXPECT_TRUE(std::includes(all.begin(), all.end(), got.begin(), got.end())) << "a sample off the reference grid";
    EXPECT_TRUE(std::includes(got.begin(), got.end(), contributing.begin(), contributing.end()))
        << "a visible sample was skipped";
    EXPECT_LT(got.size(), all.size()) << "nothing was skipped";
    EXPECT_EQ(st.samples, rec.size());
    EXPECT_EQ(st.monoSamples + st.multiSamples, st.samples);
  }
}

TEST(Segmented, FullyTransparentObjectAddsNoSamples) {
  Scene s = synth::overlappingPair(0.5, VoxelType::Int16, 32, 32, 32);
  SegmentedRenderer seg;
  RenderStats before;
  const Image a = seg.render(s, &before);
  Scene t = s;
  VObject ghost = t.objects[0];
  ghost.id = "ghost";
  ghost.transfer = synth::constantTransfer(glm::vec3(1.0f), 0.0f);  // zero alpha everywhere
  t.objects.push_back(ghost);
  VObject high = t.objects[1];
  high.id = "high";
  high.transfer = synth::rampTransfer(5000.0f, 6000.0f, glm::vec3(1.0f), 1.0f);  // above the data range
  t.objects.push_back(high);
  RenderStats after;
  const Image b = seg.render(t, &after);
  ASSERT_EQ(after.samplesPerObject.size(), 4u);
  EXPECT_EQ(after.samplesPerObject[2], 0u);
  EXPECT_EQ(after.samplesPerObject[3], 0u);
  EXPECT_EQ(after.samples, before.samples);
  EXPECT_EQ(maxDiff(a, b), 0.0f);
}

TEST(Segmented, TransformChangeRebuildsNothing) {
  Scene s = synth::manyObjects(3, VoxelType::Int16, 32, 32, 32);
  SegmentedRenderer seg;
  seg.render(s);
  std::vector<std::uint64_t> derived;
  for (const auto& src : s.sources) derived.push_back(src->derivedBuildCount());
  const std::uint64_t vis = seg.visibilityBuildCount();
  for (int frame = 0; frame < 3; ++frame) {
    for (auto& o : s.objects) o.worldFromObject = translation({1.0, 2.0, -1.0}) * rotation({1, 1, 0}, 7.0) * o.worldFromObject;
    s.camera.position = s.camera.position * 1.05;
    RenderStats st;
    seg.render(s, &st);
    EXPECT_EQ(seg.visibilityBuildCount(), vis);
    for (std::size_t i = 0; i < s.sources.size(); ++i) EXPECT_EQ(s.sources[i]->derivedBuildCount(), derived[i]);
  }
}

// One renderer lives across scenes (the viewer opens one study after another). Its visibility
// cache must never hand a new source the visibility of a freed one, even when the new source's
// octree is allocated at the freed one's address: a ball on the left, then one on the right of
// the same grid, in turn, each compared with the reference.
TEST(Segmented, ANewSourceNeverGetsAFreedSourcesVisibility) {
  SegmentedRenderer seg;
  ReferenceRenderer ref;
  for (int round = 0; round < 6; ++round) {
    SCOPED_TRACE("round " + std::to_string(round));
    const double cx = round % 2 == 0 ? -8.0 : 8.0;
    Scene s = synth::singleObjectScene(VoxelType::Int16, 32, 32, 32);
    Volume v = synth::makeVolume({32, 32, 32}, {1.0, 1.0, 1.0}, VoxelType::Int16, [cx](const dvec3& p) {
      return glm::length(p - dvec3(cx, 0.0, 0.0)) < 6.0 ? 200.0 : 0.0;
    });
    s.sources = {synth::makeSource("ball", std::move(v))};
    s.objects[0].source = s.sources[0];
    s.objects[0].transfer = synth::rampTransfer(50.0f, 150.0f, glm::vec3(1.0f), 1.0f);
    s.camera = synth::orthographicCamera(dvec3(0.0), 40.0, dvec3(0.0, 1.0, 0.0));
    const Image want = ref.render(s);
    ASSERT_GT(maxAlpha(want), 0.5f);
    EXPECT_LE(maxDiff(seg.render(s), want), 1e-4f);
  }
}

TEST(Segmented, SameImageForOneAndTwoThreads) {
  Scene s = synth::manyObjects(3, VoxelType::Float32, 32, 40, 40);
  SegmentedRenderer seg;
  s.render.threads = 1;
  const Image a = seg.render(s);
  s.render.threads = 2;
  const Image b = seg.render(s);
  EXPECT_EQ(maxDiff(a, b), 0.0f);
}

TEST(Segmented, ReportsSegmentsAndPhases) {
  Scene s = synth::overlappingPair(0.25, VoxelType::Int16, 40, 48, 40);
  SegmentedRenderer seg;
  RenderStats st;
  seg.render(s, &st);
  const auto counter = [&](const std::string& n) {
    for (const auto& [k, v] : st.counters)
      if (k == n) return v;
    ADD_FAILURE() << "no counter " << n;
    return -1.0;
  };
  EXPECT_GT(counter("mono_length"), 0.0);
  EXPECT_GT(counter("multi_length"), 0.0);
  EXPECT_GT(counter("mono_segments"), counter("multi_segments"));
  EXPECT_GT(st.monoSamples, 0u);
  EXPECT_GT(st.multiSamples, 0u);
  EXPECT_GT(counter("nodes_skipped") + counter("bricks_skipped"), 0.0);
  std::set<std::string> phases;
  for (const auto& [k, v] : st.phaseMs) phases.insert(k);
  for (const char* p : {"segmentation", "mono", "multi", "compositing"}) EXPECT_TRUE(phases.count(p)) << p;
  EXPECT_EQ(makeRenderer("segmented")->name(), "segmented");
}
