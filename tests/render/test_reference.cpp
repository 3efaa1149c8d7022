// ReferenceRenderer: analytic transmission, invariances, determinism, finiteness, counters.
#include <gtest/gtest.h>


#include <cmath>
#include <functional>
#include <limits>
#include <cstring>

#include "vobj/core/error.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/renderers/reference_renderer.h"
#include "vobj/render/renderers/segmented_renderer.h"

using namespace vobj;
using namespace vobj::render;

namespace {

double maxAbsDiff(const Image& a, const Image& b) {
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  double m = 0.0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i)
    for (int c = 0; c < 4; ++c) m = std::max(m, double(std::abs(a.pixels[i][c] - b.pixels[i][c])));
  return m;
}

double maxAlpha(const Image& a) {
  double m = 0.0;
  for (const auto& p : a.pixels) m = std::max(m, double(p.a));
  return m;
}

// A slab 8 mm thick along z (8 voxels of 1 mm, box z in [-4, 4]), 24 mm wide, of constant value,
// seen orthographically along +z by a 4 mm wide view, so every ray crosses the full thickness.
// The camera plane sits (m + 1/2) steps in front of the slab, so the box faces fall halfway
// between grid points t_k = k * step and exactly L / step = 8 / step samples lie inside.
Scene slabScene(double stepMm, double opacityUnitMm, float alpha, double thicknessMm = 8.0) {
  Scene s;
  const int nz = int(thicknessMm);
  s.sources.push_back(synth::makeSource("slab", synth::makeSlab({24, 24, nz}, dvec3(1.0), 100.0)));
  VObject o;
  o.id = "slab";
  o.source = s.sources.back();
  o.transfer = synth::constantTransfer({0.2f, 0.6f, 1.0f}, alpha);
  o.shading = false;
  s.objects.push_back(o);
  const double m = std::round(20.0 / stepMm);
  const double distance = 0.5 * thicknessMm + (m + 0.5) * stepMm;
  s.camera = synth::orthographicCamera(dvec3(0.0), 4.0, {0, 0, 1}, distance);
  s.render.width = s.render.height = 8;
  s.render.stepMm = stepMm;
  s.render.opacityUnitMm = opacityUnitMm;
  s.render.earlyTermination = 2.0f;  // never: the test measures the full transmission
  return s;
}

}  // namespace

TEST(Reference, IsRegisteredInTheFactory) {
  EXPECT_EQ(makeRenderer("reference")->name(), "reference");
  const auto names = rendererNames();
  EXPECT_NE(std::find(names.begin(), names.end(), "reference"), names.end());
}

TEST(Reference, ConstantSlabTransmitsPowerOfThickness) {
  for (const double unit : {1.0, 2.0}) {
    for (const double step : {0.1, 0.5, 2.0}) {
      const float a = 0.2f;
      Scene s = slabScene(step, unit, a);
      ReferenceRenderer r;
      RenderStats st;
      const Image img = r.render(s, &st);
      // Exactly 8 / step samples per ray (see slabScene): the geometry is what the test claims.
      ASSERT_EQ(st.samples, std::uint64_t(std::llround(8.0 / step)) * 64u) << "step " << step;
      const double expectedAlpha = 1.0 - std::pow(1.0 - double(a), 8.0 / unit);
      for (const auto& p : img.pixels) {
        ASSERT_NEAR(p.a, expectedAlpha, 1e-4) << "step " << step << " unit " << unit;
        ASSERT_NEAR(p.r, 0.2 * expectedAlpha, 1e-4);
        ASSERT_NEAR(p.b, 1.0 * expectedAlpha, 1e-4);
      }
    }
  }
}

TEST(Reference, SlabEdgesHalfwayBetweenSamplesAlsoHoldForNonIntegerCounts) {
  // Thickness 3 mm at step 2 mm: the half-step placement puts 1 or 2 samples inside depending on
  // the phase. Expected value from the actual count N: 1 - (1-a)^(N * step / unit).
  Scene s = slabScene(2.0, 1.0, 0.3f, 3.0);
  RenderStats st;
  const Image img = ReferenceRenderer().render(s, &st);
  const double n = double(st.samples) / 64.0;
  ASSERT_EQ(n, std::floor(n));
  for (const auto& p : img.pixels) ASSERT_NEAR(p.a, 1.0 - std::pow(0.7, n * 2.0), 1e-5);
}

TEST(Reference, RigidMotionOfObjectAndCameraLeavesImageUnchanged) {
  Scene s;
  s.sources.push_back(synth::makeSource("blob", synth::makeGradientBlob({40, 36, 32}, {1.0, 1.2, 1.5})));
  VObject o;
  o.id = "blob";
  o.source = s.sources.back();
  o.transfer = TransferFunction({{30.0f, {1.0f, 0.5f, 0.2f}, 0.0f}, {120.0f, {0.3f, 0.6f, 1.0f}, 0.3f}});
  o.worldFromObject = rotation({1, 2, 3}, 20.0);
  s.objects.push_back(o);
  s.camera = synth::framingCamera(dvec3(0.0), 35.0);
  s.lights = {Light{}, Light{Light::Type::Directional, dvec3(1, 1, -1), glm::vec3(0.5f), 1.0f}};
  s.render.width = s.render.height = 48;
  s.render.stepMm = 0.7;

  const dmat4 m = translation({120.0, -40.0, 300.0}) * rotation({-2, 1, 0.5}, 73.0);
  Scene moved = s;
  moved.objects[0].worldFromObject = m * s.objects[0].worldFromObject;
  moved.camera.position = transformPoint(m, s.camera.position);
  moved.camera.target = transformPoint(m, s.camera.target);
  moved.camera.up = transformVector(m, s.camera.up);
  moved.lights[1].direction = transformVector(m, s.lights[1].direction);

  const Image a = ReferenceRenderer().render(s);
  const Image b = ReferenceRenderer().render(moved);
  ASSERT_GT(maxAlpha(a), 0.3);  // something is in view
  EXPECT_LT(maxAbsDiff(a, b), 1e-4);
}

TEST(Reference, TwoObjectsOnOneSourceShareOneCopyOfTheVoxels) {
  Scene s = synth::singleObjectScene(VoxelType::Int16, 32, 16, 16);
  const long before = s.sources[0]->volumePtr().use_count();
  VObject second = s.objects[0];
  second.id = "second";
  second.worldFromObject = translation({10, 0, 0});
  s.objects.push_back(second);
  EXPECT_EQ(s.objects[0].source.get(), s.objects[1].source.get());
  EXPECT_EQ(s.sources[0]->volumePtr().use_count(), before);  // no new owner of the voxels
  const auto prepared = prepareObjects(s);
  ASSERT_EQ(prepared.size(), 2u);
  EXPECT_EQ(prepared[0].volume, prepared[1].volume);
  EXPECT_EQ(prepared[0].volume->rawBytes().data(), prepared[1].volume->rawBytes().data());
  const LinearAccessor<std::int16_t> a0(*prepared[0].volume), a1(*prepared[1].volume);
  EXPECT_EQ(a0.data, a1.data);
  EXPECT_EQ(static_cast<const void*>(a0.data),
            static_cast<const void*>(s.sources[0]->volume().rawBytes().data()));
  const Image img = ReferenceRenderer().render(s);  // rendering copies nothing either
  EXPECT_EQ(s.sources[0]->volumePtr().use_count(), before);
  EXPECT_GT(maxAlpha(img), 0.1);
}

TEST(Reference, TwoIdenticalObjectsEqualOneWithCombinedAlpha) {
  for (const float a : {0.05f, 0.3f}) {
    Scene one = synth::singleObjectScene(VoxelType::Float32, 32, 24, 24);
    one.objects[0].transfer =
        TransferFunction({{0.0f, {1.0f, 0.2f, 0.1f}, 1.0f - (1.0f - a) * (1.0f - a)},
                          {200.0f, {0.1f, 0.4f, 1.0f}, 1.0f - (1.0f - a) * (1.0f - a)}});
    one.render.earlyTermination = 2.0f;
    Scene two = one;
    two.objects[0].transfer =
        TransferFunction({{0.0f, {1.0f, 0.2f, 0.1f}, a}, {200.0f, {0.1f, 0.4f, 1.0f}, a}});
    two.objects.push_back(two.objects[0]);
    const Image i1 = ReferenceRenderer().render(one);
    const Image i2 = ReferenceRenderer().render(two);
    ASSERT_GT(maxAlpha(i1), 0.5);
    EXPECT_LT(maxAbsDiff(i1, i2), 1e-5) << "alpha " << a;
  }
}

TEST(Reference, ClipPlaneParallelToRaysRemovesExactlyItsHalfSpace) {
  // Orthographic view along +y; the plane x <= 0 (object space) with the object moved by +6 mm in
  // x keeps world x <= 6. Pixel centres sit at x = -15.5 ... +15.5 mm (32 pixels over 32 mm).
  Scene s;
  s.sources.push_back(synth::makeSource("slab", synth::makeSlab({48, 8, 48}, dvec3(1.0), 100.0)));
  VObject o;
  o.id = "slab";
  o.source = s.sources.back();
  o.transfer = synth::constantTransfer({1, 1, 1}, 0.1f);
  o.worldFromObject = translation({6.0, 0.0, 0.0});
  s.objects.push_back(o);
  s.camera = synth::orthographicCamera(dvec3(0.0), 32.0, {0, 1, 0}, 100.0);
  s.render.width = s.render.height = 32;
  const Image full = ReferenceRenderer().render(s);
  s.objects[0].clipPlanes.push_back({dvec3(1, 0, 0), 0.0});
  const Image clipped = ReferenceRenderer().render(s);
  const RayGenerator rg(s.camera, 32, 32);
  int kept = 0, removed = 0;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      const double wx = rg.ray(x, y).origin.x;
      ASSERT_GT(full.at(x, y).a, 0.3f);
      if (wx < 6.0) {
        ++kept;
        ASSERT_EQ(clipped.at(x, y), full.at(x, y)) << x << "," << y;  // the very same samples
      } else {
        ++removed;
        ASSERT_EQ(clipped.at(x, y), glm::vec4(0.0f)) << x << "," << y;
      }
    }
  EXPECT_EQ(kept, 22 * 32);  // pixel centres -15.5 ... 5.5
  EXPECT_EQ(removed, 10 * 32);
}

TEST(Reference, ClipPlaneAcrossRaysShortensTheSlab) {
  // Slab 8 mm along z seen along +z; clip plane z <= 1 (object space normal (0,0,2), offset 2:
  // any scale of n and offset names the same half-space) leaves z in [-4, 1]: 5 mm, whose faces
  // sit halfway between samples for step 0.5 (camera at (m + 1/2) steps from z = -4).
  Scene s = slabScene(0.5, 1.0, 0.2f);
  s.objects[0].clipPlanes.push_back({dvec3(0, 0, 2), 2.0});
  RenderStats st;
  const Image img = ReferenceRenderer().render(s, &st);
  EXPECT_EQ(st.samples, 10u * 64u);
  for (const auto& p : img.pixels) ASSERT_NEAR(p.a, 1.0 - std::pow(0.8, 5.0), 1e-4);
  // Keeping the other side instead (normal flipped) leaves the complementary 3 mm.
  s.objects[0].clipPlanes = {{dvec3(0, 0, -1), -1.0}};
  const Image other = ReferenceRenderer().render(s, &st);
  EXPECT_EQ(st.samples, 6u * 64u);
  for (const auto& p : other.pixels) ASSERT_NEAR(p.a, 1.0 - std::pow(0.8, 3.0), 1e-4);
}

TEST(Reference, ScaledObjectWithScaledViewStepAndUnitGivesTheSameImage) {
  Scene s;
  s.sources.push_back(synth::makeSource("blob", synth::makeGradientBlob({32, 28, 24}, {1.0, 1.3, 1.1})));
  VObject o;
  o.id = "blob";
  o.source = s.sources.back();
  o.transfer = TransferFunction({{20.0f, {1.0f, 0.8f, 0.3f}, 0.0f}, {140.0f, {0.4f, 0.7f, 1.0f}, 0.4f}});
  o.worldFromObject = rotation({0, 0, 1}, 30.0);
  s.objects.push_back(o);
  s.camera = synth::orthographicCamera(dvec3(0.0), 40.0, {0.3, 1.0, -0.2}, 80.0);
  s.lights = {Light{}, Light{Light::Type::Directional, dvec3(0.5, 1, -1), glm::vec3(0.6f), 1.0f}};
  s.render.width = s.render.height = 40;
  s.render.stepMm = 0.6;
  s.render.opacityUnitMm = 1.5;

  Scene big = s;
  big.objects[0].worldFromObject = scaling(dvec3(2.0)) * s.objects[0].worldFromObject;
  big.camera.position = 2.0 * s.camera.position;
  big.camera.target = 2.0 * s.camera.target;
  big.camera.heightMm = 2.0 * s.camera.heightMm;
  big.render.stepMm = 2.0 * s.render.stepMm;
  big.render.opacityUnitMm = 2.0 * s.render.opacityUnitMm;
  const Image a = ReferenceRenderer().render(s);
  const Image b = ReferenceRenderer().render(big);
  ASSERT_GT(maxAlpha(a), 0.3);
  EXPECT_LT(maxAbsDiff(a, b), 1e-4);
}

TEST(Reference, OneAndTwoThreadsGiveBitIdenticalImages) {
  Scene s = synth::manyObjects(6, VoxelType::Int16, 32, 53, 47);  // tiles cut at odd sizes
  s.render.stepMm = 0.8;
  s.render.threads = 1;
  RenderStats st1, st2;
  const Image a = ReferenceRenderer().render(s, &st1);
  s.render.threads = 2;
  const Image b = ReferenceRenderer().render(s, &st2);
  ASSERT_EQ(a.pixels.size(), b.pixels.size());
  EXPECT_EQ(0, std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(glm::vec4)));
  EXPECT_EQ(st1.samples, st2.samples);
  EXPECT_EQ(st1.samplesPerObject, st2.samplesPerObject);
  EXPECT_EQ(st1.earlyTerminations, st2.earlyTerminations);
  ASSERT_GT(maxAlpha(a), 0.3);
}

TEST(Reference, MixedVoxelTypesSampleLikeUniformOnes) {
  // Integer-valued ramps are stored exactly in int16 and float, so the mixed-type path (variant
  // dispatch) must give the same bits as the all-float path.
  const auto build = [](VoxelType second) {
    Scene s = synth::overlappingPair(0.5, VoxelType::Float32, 24, 32, 32);
    s.sources[0] = synth::makeSource("a", synth::makeLinearRamp({24, 24, 24}, dvec3(1.0), {4, 2, 1, 10}));
    s.sources[1] =
        synth::makeSource("b", synth::makeLinearRamp({24, 24, 24}, dvec3(1.0), {1, 3, 5, 0}, second));
    s.objects[0].source = s.sources[0];
    s.objects[1].source = s.sources[1];
    return s;
  };
  RenderStats mixed;
  const Image a = ReferenceRenderer().render(build(VoxelType::Float32));
  const Image b = ReferenceRenderer().render(build(VoxelType::Int16), &mixed);
  EXPECT_EQ(mixed.counters.back().second, 0.0);  // really took the mixed path
  EXPECT_EQ(0, std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(glm::vec4)));
  EXPECT_GT(maxAlpha(a), 0.1);
}

TEST(Reference, NanAndInfDataGiveFinitePixels) {
  Volume v = synth::makeBall({24, 24, 24}, dvec3(1.0), 8.0);
  auto vox = v.voxels<float>();
  for (std::size_t i = 0; i < vox.size(); i += 7) vox[i] = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 3; i < vox.size(); i += 11) vox[i] = std::numeric_limits<float>::infinity();
  for (std::size_t i = 5; i < vox.size(); i += 13) vox[i] = -std::numeric_limits<float>::infinity();
  Scene s = synth::singleObjectScene(VoxelType::Float32, 24, 24, 24);
  s.sources[0] = synth::makeSource("bad", std::move(v));
  s.objects[0].source = s.sources[0];
  const Image img = ReferenceRenderer().render(s);
  for (const auto& p : img.pixels)
    for (int c = 0; c < 4; ++c) ASSERT_TRUE(std::isfinite(p[c]));
  EXPECT_GT(maxAlpha(img), 0.1);
}

TEST(Reference, EarlyTerminationStopsRaysAndChangesAlphaByLessThanTheRest) {
  Scene s = synth::singleObjectScene(VoxelType::UInt8, 32, 24, 24);
  s.objects[0].transfer = synth::rampTransfer(20.0f, 100.0f, {1, 1, 1}, 0.9f);
  s.render.stepMm = 0.5;
  RenderStats early, full;
  s.render.earlyTermination = 0.95f;
  const Image a = ReferenceRenderer().render(s, &early);
  s.render.earlyTermination = 2.0f;
  const Image b = ReferenceRenderer().render(s, &full);
  EXPECT_GT(early.earlyTerminations, 0u);
  EXPECT_EQ(full.earlyTerminations, 0u);
  EXPECT_LT(early.samples, full.samples);
  // Compositing after opacity 0.95 can add at most 1 - 0.95 to any channel.
  EXPECT_LE(maxAbsDiff(a, b), 0.05 + 1e-6);
  EXPECT_EQ(early.rays, 24u * 24u);
  std::uint64_t sum = 0;
  for (auto n : early.samplesPerObject) sum += n;
  EXPECT_EQ(sum, early.samples);
  EXPECT_GT(early.totalMs, 0.0);
}

TEST(Reference, InvisibleAndTransparentObjectsContributeNothing) {
  Scene s = synth::overlappingPair(0.3, VoxelType::Float32, 24, 24, 24);
  Scene onlyFirst = s;
  onlyFirst.objects[1].visible = false;
  Scene transparent = s;
  transparent.objects[1].transfer = synth::constantTransfer({1, 1, 1}, 0.0f);
  RenderStats st;
  const Image a = ReferenceRenderer().render(onlyFirst, &st);
  EXPECT_EQ(st.samplesPerObject[1], 0u);
  const Image b = ReferenceRenderer().render(transparent);
  EXPECT_EQ(0, std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(glm::vec4)));
}

TEST(Reference, DegenerateInputsAreTypedErrors) {
  Scene s = synth::singleObjectScene(VoxelType::Float32, 16, 8, 8);
  s.camera.target = s.camera.position;
  EXPECT_THROW(ReferenceRenderer().render(s), GeometryError);
  s = synth::singleObjectScene(VoxelType::Float32, 16, 8, 8);
  s.objects[0].worldFromObject = scaling({1, 0, 1});
  EXPECT_THROW(ReferenceRenderer().render(s), GeometryError);
  s = synth::singleObjectScene(VoxelType::Float32, 16, 8, 8);
  s.render.stepMm = 0.0;
  EXPECT_THROW(ReferenceRenderer().render(s), ArgumentError);
}

// Non-finite or degenerate scene values given through the API (scene files reject them while
// parsing) are typed errors in both renderers, never a silently wrong image: a NaN in a clip
// plane would also break the ordering of the visibility cache's keys.
TEST(Reference, NonFiniteSceneValuesAreTypedErrorsInBothRenderers) {
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  const auto base = [] { return synth::singleObjectScene(VoxelType::Int16, 16, 8, 8); };
  struct Case {
    const char* what;
    std::function<void(Scene&)> edit;
  };
  const Case cases[] = {
      {"NaN in the object transform", [&](Scene& s) { s.objects[0].worldFromObject[3][0] = nan; }},
      {"infinite object transform", [&](Scene& s) { s.objects[0].worldFromObject[1][1] = inf; }},
      {"zero clip-plane normal", [&](Scene& s) { s.objects[0].clipPlanes.push_back({dvec3(0.0), 1.0}); }},
      {"NaN clip-plane normal", [&](Scene& s) { s.objects[0].clipPlanes.push_back({dvec3(nan, 0.0, 1.0), 1.0}); }},
      {"infinite clip-plane offset", [&](Scene& s) { s.objects[0].clipPlanes.push_back({dvec3(0.0, 0.0, 1.0), inf}); }},
      {"NaN camera position", [&](Scene& s) { s.camera.position.x = nan; }},
      {"NaN field of view", [&](Scene& s) { s.camera.fovDegrees = nan; }},
      {"NaN opacity unit", [&](Scene& s) { s.render.opacityUnitMm = nan; }},
      {"zero opacity unit", [&](Scene& s) { s.render.opacityUnitMm = 0.0; }},
      {"NaN early termination", [&](Scene& s) { s.render.earlyTermination = std::numeric_limits<float>::quiet_NaN(); }},
      {"a step below a micrometre (a frame that never ends)", [&](Scene& s) { s.render.stepMm = 1e-7; }},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    Scene s = base();
    c.edit(s);
    EXPECT_THROW(ReferenceRenderer().render(s), Error);
    EXPECT_THROW(SegmentedRenderer().render(s), Error);
  }
}

TEST(Reference, FarFromTheOriginAndGrazingRaysStayFinite) {
  // Invariant 6: the same object and camera moved 100 km away render the same image (voxel
  // coordinates are formed in double before they become float), and rays grazing a box face or
  // running inside a face plane give finite pixels.
  Scene s = synth::singleObjectScene(VoxelType::Int16, 32, 32, 32);
  const Image near = ReferenceRenderer().render(s);
  const dmat4 m = translation({1e8, -3e7, 5e7});
  Scene far = s;
  far.objects[0].worldFromObject = m;
  far.camera.position = transformPoint(m, s.camera.position);
  far.camera.target = transformPoint(m, s.camera.target);
  const Image a = ReferenceRenderer().render(far);
  for (const auto& p : a.pixels)
    for (int c = 0; c < 4; ++c) ASSERT_TRUE(std::isfinite(p[c]));
  EXPECT_LT(maxAbsDiff(near, a), 1e-3);
  // Orthographic rays along +y whose origins lie exactly in the box faces x = +-16 mm.
  Scene graze = s;
  graze.objects[0].transfer = synth::constantTransfer({1, 1, 1}, 0.2f);
  graze.camera = synth::orthographicCamera(dvec3(0.0), 32.0, {0, 1, 0}, 100.0);
  graze.render.width = 32;
  graze.render.height = 32;
  const Image g = ReferenceRenderer().render(graze);
  for (const auto& p : g.pixels)
    for (int c = 0; c < 4; ++c) ASSERT_TRUE(std::isfinite(p[c]));
  EXPECT_GT(maxAlpha(g), 0.5);
}

// A feature 1 HU wide on a ramp (value = 97 + 0.1 x per voxel, constant along each ray): adding a
// transfer-function point far outside the data's range must not change the image, in either
// renderer (the table is sized by the function; see TransferTable).
TEST(Reference, AFarTransferPointLeavesANarrowFeatureAlone) {
  auto sceneWith = [](bool farPoint) {
    Scene s;
    s.sources.push_back(synth::makeSource(
        "ramp", synth::makeLinearRamp({64, 8, 8}, dvec3(1.0), glm::dvec4(0.1, 0.0, 0.0, 97.0))));
    VObject o;
    o.id = "ramp";
    o.source = s.sources.back();
    std::vector<TransferPoint> pts = {{-1000.0f, glm::vec3(0.0f), 0.0f},
                                      {100.0f, glm::vec3(1.0f), 0.0f},
                                      {100.5f, glm::vec3(1.0f), 0.9f},
                                      {101.0f, glm::vec3(1.0f), 0.0f}};
    if (farPoint) pts.push_back({4000.0f, glm::vec3(1.0f), 0.0f});
    o.transfer = TransferFunction(pts);
    o.shading = false;
    s.objects.push_back(o);
    s.camera = synth::orthographicCamera(dvec3(0.0), 8.0, {0, 0, 1}, 40.0);
    s.render.width = 128;
    s.render.height = 16;
    s.render.stepMm = 0.5;
    return s;
  };
  const Scene a = sceneWith(false), b = sceneWith(true);
  for (const char* name : {"reference", "segmented"}) {
    const Image ia = makeRenderer(name)->render(a, nullptr), ib = makeRenderer(name)->render(b, nullptr);
    EXPECT_GT(maxAlpha(ia), 0.5) << name << ": the feature is in view";
    // Float rounding of the table coordinate only (the breakpoints fall on entries either way).
    EXPECT_LT(maxAbsDiff(ia, ib), 1e-3) << name;
  }
}
