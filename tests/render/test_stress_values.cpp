// Numerical stress suite, values (ctest label `stress`): opacity saturation, tiny alpha over very
// long rays and transmittance underflow, early termination at its bounds, NaN and Inf voxels,
// constant, one-voxel-thick and one-voxel volumes, 64 overlapping objects, an empty scene and
// scenes whose objects are all invisible. Each case asserts a correct image (a closed form or the
// double-precision ground truth) on top of stress_support.h's checks: finite, deterministic, both
// renderers agreeing.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>

#include "stress_support.h"

using namespace vobj;
using namespace vobj::render;
using namespace vobj::render::stress;
using vobj::render::test::maxDiff;

namespace {

// A constant volume of dims on the identity grid, seen along +z by an orthographic camera whose
// rays pass at x, y = 0.25 + 0.5 m and whose samples (step 0.5) lie at z = 0.25 + 0.5 m: never on
// a voxel centre or a cell face.
Scene alongZ(Volume v, float alpha) {
  const glm::ivec3 dims = v.dims();
  Scene s = constantObject(std::move(v), alpha, kRgb);
  s.render.width = 2 * dims.x;
  s.render.height = 2 * dims.y;
  // Pixel m's ray at 0.25 + 0.5 m - 0.5 ... across the box [-0.5, n - 0.5].
  s.camera =
      orthographic({dims.x / 2.0 - 0.5, dims.y / 2.0 - 0.5, -20.25}, {0, 0, 1}, {0, 1, 0}, double(dims.y));
  return s;
}
Scene alongZ(glm::ivec3 dims, float alpha, const std::function<double(const dvec3&)>& f) {
  return alongZ(identityVolume(dims, f), alpha);
}

// The sample count of a ray through [t0, t1] on the grid k * step.
int samples(double t0, double t1, double step) {
  return int(std::floor(t1 / step) - std::ceil(t0 / step)) + 1;
}

}  // namespace

TEST(StressValues, OpacitySaturation) {
  // Alpha 1 everywhere: the first sample is opaque, the pixel is exactly the colour and 1, at any
  // termination threshold, with or without exact boundaries, shaded (a constant volume is lit flat,
  // ambient + diffuse = 1) or not.
  for (const float termination : {0.99f, 1.0f, 2.0f})
    for (const bool exact : {true, false})
      for (const bool shading : {false, true}) {
        Scene s = alongZ({8, 8, 8}, 1.0f, [](const dvec3&) { return 100.0; });
        s.render.earlyTermination = termination;
        s.render.exactBoundaries = exact;
        s.objects[0].shading = shading;
        // A second object behind the first: hidden.
        s.objects.push_back(s.objects[0]);
        s.objects[1].transfer = synth::constantTransfer({1.0f, 0.0f, 0.0f}, 1.0f);
        s.objects[1].worldFromObject = translation({0, 0, 4.0});
        const Image img = renderAgreeing(s, "threshold " + std::to_string(termination) +
                                                (exact ? " exact" : "") + (shading ? " shaded" : ""));
        for (const glm::vec4& p : img.pixels) {
          ASSERT_EQ(p.a, 1.0f);
          ASSERT_NEAR(p.r, kRgb.r, 1e-6);
          ASSERT_NEAR(p.g, kRgb.g, 1e-6);
          ASSERT_NEAR(p.b, kRgb.b, 1e-6);
        }
      }
}

TEST(StressValues, TinyAlphaOverVeryLongRaysAndTransmittanceUnderflow) {
  // A 10 m ray: 500 voxels of 20 mm, one voxel across. Opacities of 1e-6 to 1e-3 per mm: the
  // closed form to 1e-5 at a 1 mm step (10^4 samples per ray).
  for (const float a : {1e-6f, 1e-5f, 1e-4f, 1e-3f}) {
    Scene s = constantObject(synth::makeSlab({1, 1, 500}, dvec3(20.0), 100.0), a, kRgb);
    s.render.width = s.render.height = 2;
    s.render.stepMm = 1.0;
    s.camera = orthographic({0.0, 0.0, -5100.0}, {0, 0, 1}, {0, 1, 0}, 10.0);
    expectClosedForm(renderAgreeing(s, "alpha " + std::to_string(a)), a, 10000.0, kRgb, 1e-5);
  }
  // At 10^5 samples per ray float compositing (acc += (1 - acc.a) s) loses up to ~3e-4 near
  // saturation (docs/robustness.md): the closed form to 1e-3.
  {
    Scene s = constantObject(synth::makeSlab({1, 1, 500}, dvec3(20.0), 100.0), 1e-3f, kRgb);
    s.render.width = s.render.height = 1;
    s.render.stepMm = 0.1;
    s.camera = orthographic({0.0, 0.0, -5100.0}, {0, 0, 1}, {0, 1, 0}, 10.0);
    expectClosedForm(renderAgreeing(s, "10^5 samples"), 1e-3, 10000.0, kRgb, 1e-3);
  }
  // Transmittance underflow: 0.5 per mm over 10 m transmits 2^-10000 (0 in double): alpha exactly
  // 1, the colour exactly rgb, with termination at 1 and never (2).
  for (const float termination : {1.0f, 2.0f}) {
    Scene s = constantObject(synth::makeSlab({1, 1, 500}, dvec3(20.0), 100.0), 0.5f, kRgb);
    s.render.width = s.render.height = 1;
    s.render.stepMm = 1.0;
    s.render.earlyTermination = termination;
    s.camera = orthographic({0.0, 0.0, -5100.0}, {0, 0, 1}, {0, 1, 0}, 10.0);
    const Image img = renderAgreeing(s, "underflow, threshold " + std::to_string(termination));
    ASSERT_EQ(img.pixels[0].a, 1.0f);
    EXPECT_NEAR(img.pixels[0].b, kRgb.b, 1e-6);
    EXPECT_NEAR(groundTruthError(s, img), 0.0, 1e-6);
  }
}

TEST(StressValues, EarlyTerminationAtItsBounds) {
  // A ray stops at the first sample where its opacity reaches the threshold: with n samples of
  // alpha s it holds 1 - (1 - s)^m, m the first count reaching the threshold (or n). From the
  // smallest positive threshold (one sample) to 1 (opaque only) and beyond (never).
  const float a = 0.2f;
  const double step = 0.5, s1 = 1.0 - std::pow(1.0 - double(a), step);
  for (const float termination : {std::numeric_limits<float>::denorm_min(), 1e-30f, 0.5f, 0.9f, 0.99f,
                                  std::nextafter(1.0f, 0.0f), 1.0f, 2.0f, 1e30f}) {
    Scene s = alongZ({8, 8, 12}, a, [](const dvec3&) { return 100.0; });
    s.render.exactBoundaries = false;
    s.render.earlyTermination = termination;
    const Image img = renderAgreeing(s, "threshold " + std::to_string(termination));
    const int n = samples(19.75, 31.75, step);  // the camera plane at z = -20.25; the box [-0.5, 11.5]
    int m = 0;
    double alpha = 0.0;
    while (m < n && !(alpha >= double(termination))) {
      alpha = 1.0 - std::pow(1.0 - s1, ++m);
    }
    // The renderer's float opacity decides where it stops: within one sample of the double count.
    const double next = 1.0 - std::pow(1.0 - s1, std::min(m + 1, n)),
                 prev = 1.0 - std::pow(1.0 - s1, std::max(m - 1, 1));
    for (const glm::vec4& p : img.pixels) {
      const bool here = std::abs(double(p.a) - alpha) <= 1e-5;
      const bool neighbour = std::abs(double(p.a) - next) <= 1e-5 || std::abs(double(p.a) - prev) <= 1e-5;
      ASSERT_TRUE(here || (neighbour && std::abs(alpha - double(termination)) < 1e-5))
          << "threshold " << termination << ": alpha " << p.a << ", expected " << alpha << " (" << m << " of "
          << n << " samples)";
    }
  }
}

TEST(StressValues, NanAndInfVoxels) {
  // A constant float volume with one NaN, one +Inf and one -Inf voxel. A trilinear value that
  // reads NaN is NaN, and so is one where an infinite corner is interpolated from (Inf + (x -
  // Inf) f = Inf - Inf): both classify as the transfer function's first point (transparent here);
  // +Inf reached only as the far corner on every axis is +Inf, the last point (opaque as the
  // rest). The ground truth reconstructs and classifies the same way in double; with the samples
  // off the cell faces each cell of a ray holds a whole number of samples, so the image is the
  // ground truth's to 1e-4.
  const float inf = std::numeric_limits<float>::infinity();
  Volume v = identityVolume({12, 12, 16}, [](const dvec3&) { return 100.0; });
  auto vox = v.voxels<float>();
  const auto at = [&](int i, int j, int k) -> float& { return vox[std::size_t(i + 12 * (j + 12 * k))]; };
  at(5, 5, 8) = std::numeric_limits<float>::quiet_NaN();
  at(8, 3, 4) = inf;
  at(3, 8, 12) = -inf;
  Scene s = alongZ(std::move(v), 0.2f);
  s.objects[0].transfer = synth::rampTransfer(40.0f, 50.0f, kRgb, 0.2f);
  const Image img = renderAgreeing(s, "NaN and Inf, unshaded");
  EXPECT_LE(groundTruthError(s, img), 1e-4f);
  // Each non-finite voxel makes a hole in the 4 x 4 rays whose cells read it.
  const double full = 1.0 - std::pow(0.8, 16.0);
  int holes = 0;
  for (const glm::vec4& p : img.pixels) holes += double(p.a) < full - 1e-3;
  EXPECT_EQ(holes, 3 * 16);
  // Shaded, the gradients there are NaN or infinite: finite pixels of the same opacity.
  s.objects[0].shading = true;
  const Image shaded = renderAgreeing(s, "NaN and Inf, shaded");
  for (std::size_t i = 0; i < img.pixels.size(); ++i) ASSERT_NEAR(shaded.pixels[i].a, img.pixels[i].a, 1e-6);
}

TEST(StressValues, ConstantVolumesOfEveryVoxelType) {
  // No gradient anywhere: lit flat (ambient + diffuse = 1), so shaded or not the colour is rgb
  // times the opacity of each ray's chord; perspective rays through the sides as well.
  for (const VoxelType t : {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16, VoxelType::Float32}) {
    Scene s = constantObject(identityVolume(
                                 {10, 12, 9}, [](const dvec3&) { return 100.0; }, t),
                             0.25f, kRgb);
    s.objects[0].shading = true;
    s.camera =
        synth::perspectiveCamera(dvec3(4.5, 5.5, 4.0), 30.0, glm::normalize(dvec3(0.3, 1.0, -0.4)), 40.0);
    s.render.width = 12;
    s.render.height = 10;
    const Image img = renderAgreeing(s, toString(t));
    EXPECT_GT(test::maxAlpha(img), 0.5f);
    EXPECT_LE(groundTruthError(s, img), 1e-4f) << toString(t);
  }
}

TEST(StressValues, OneVoxelThickAndOneVoxelVolumes) {
  // One voxel thick along each axis (a ramp across the other two: shaded, one normal), and a
  // single voxel 3 mm wide: each ray's chord through the box, as the ground truth integrates it.
  for (const glm::ivec3 dims : {glm::ivec3(16, 16, 1), glm::ivec3(1, 16, 16), glm::ivec3(16, 1, 16)}) {
    const int axis = dims.x == 1 ? 1 : 0;
    glm::dvec4 c(0.0);
    c[axis] = 5.0;
    Scene s = constantObject(synth::makeLinearRamp(dims, dvec3(0.7), c), 0.4f, kRgb);
    s.objects[0].shading = true;
    for (const dvec3& view :
         {dvec3(0, 0, 1), dvec3(1, 0, 0), dvec3(0, 1, 0), glm::normalize(dvec3(0.5, 0.6, 0.7))}) {
      s.camera = synth::perspectiveCamera(dvec3(0.0), 30.0, view, 35.0);
      if (std::abs(view.z) > 0.9) s.camera.up = {0, 1, 0};
      const std::string what = "dims " + std::to_string(dims.x) + "x" + std::to_string(dims.y) + "x" +
                               std::to_string(dims.z) + " view " + std::to_string(view.x) + " " +
                               std::to_string(view.y) + " " + std::to_string(view.z);
      const Image img = renderAgreeing(s, what);
      EXPECT_LE(groundTruthError(s, img), 1e-4f) << what;
    }
  }
  Scene one = constantObject(synth::makeSlab({1, 1, 1}, dvec3(3.0), 100.0), 0.5f, kRgb);
  one.objects[0].shading = true;
  one.camera = synth::perspectiveCamera(dvec3(0.0), 12.0, glm::normalize(dvec3(0.2, 1.0, 0.3)), 25.0);
  one.render.width = one.render.height = 12;
  const Image img = renderAgreeing(one, "one voxel");
  EXPECT_GT(test::maxAlpha(img), 0.5f);
  EXPECT_LE(groundTruthError(one, img), 1e-4f);
  one.camera = orthographic({0.1, 0.2, -10.0}, {0, 0, 1}, {0, 1, 0}, 2.0);  // inside the voxel's face
  expectClosedForm(renderAgreeing(one, "one voxel, along z"), 0.5, 3.0, kRgb);
}

TEST(StressValues, SixtyFourOverlappingObjects) {
  // 64 objects on one source, each shifted a little and clipped at its own depth: along +z each
  // ray crosses all of them, object i over a chord L_i, and the pixel transmits
  // prod (1 - a)^(L_i) = (1 - a)^(sum L_i) whatever the compositing order (one colour).
  Scene s = alongZ({10, 10, 10}, 0.01f, [](const dvec3&) { return 100.0; });
  s.render.width = s.render.height = 6;
  s.camera = orthographic({4.5, 4.5, -20.0}, {0, 0, 1}, {0, 1, 0}, 3.0);
  const VObject base = s.objects[0];
  s.objects.clear();
  double total = 0.0;
  for (int i = 0; i < 64; ++i) {
    VObject o = base;
    o.id = "o" + std::to_string(i);
    const dvec3 shift(0.03 * (i % 5), -0.02 * (i % 7), 0.137 * i);
    o.worldFromObject = translation(shift);
    const double clip = 3.0 + 0.091 * i;  // object space z <= clip: the chord from -0.5 to clip
    o.clipPlanes = {{dvec3(0, 0, 1), clip}};
    total += clip + 0.5;
    s.objects.push_back(o);
  }
  const Image img = renderAgreeing(s, "64 objects", {8});
  expectClosedForm(img, 0.01, total, kRgb);
  // In perspective, rays cross different sets of objects; the ground truth integrates each.
  s.camera = synth::perspectiveCamera(dvec3(4.5, 4.5, 8.0), 30.0, glm::normalize(dvec3(0.3, 0.2, 1.0)), 45.0);
  s.camera.up = {0, 1, 0};
  s.render.width = s.render.height = 8;
  const Image persp = renderAgreeing(s, "64 objects, perspective", {8});
  EXPECT_GT(test::maxAlpha(persp), 0.3f);
  EXPECT_LE(groundTruthError(s, persp), 1e-4f);
}

TEST(StressValues, EmptySceneAndScenesWhoseObjectsAreAllInvisible) {
  const auto expectEmpty = [](const Scene& s, const std::string& what) {
    const Image img = renderAgreeing(s, what);
    for (const glm::vec4& p : img.pixels) ASSERT_EQ(p, glm::vec4(0.0f)) << what;
    for (const std::string& name : rendererNames()) {
      RenderStats st;
      makeRenderer(name)->render(s, &st);
      EXPECT_EQ(st.samples, 0u) << what << ", " << name;
    }
  };
  Scene empty;
  empty.render.width = 7;
  empty.render.height = 5;
  expectEmpty(empty, "no sources, no objects");
  Scene base = alongZ({8, 8, 8}, 0.5f, [](const dvec3&) { return 100.0; });
  base.objects.push_back(base.objects[0]);
  Scene sourcesOnly = base;
  sourcesOnly.objects.clear();
  expectEmpty(sourcesOnly, "sources, no objects");
  Scene hidden = base;
  for (VObject& o : hidden.objects) o.visible = false;
  expectEmpty(hidden, "every object hidden");
  Scene transparent = base;
  for (VObject& o : transparent.objects) o.transfer = synth::constantTransfer(kRgb, 0.0f);
  expectEmpty(transparent, "every transfer function transparent");
  Scene noTransfer = base;
  for (VObject& o : noTransfer.objects) o.transfer = TransferFunction{};
  expectEmpty(noTransfer, "every transfer function empty");
  Scene clipped = base;
  for (VObject& o : clipped.objects) o.clipPlanes = {{dvec3(0, 0, 1), -100.0}};
  expectEmpty(clipped, "every object clipped away");
  Scene away = base;
  for (VObject& o : away.objects) o.worldFromObject = translation({500.0, 0.0, 0.0});
  expectEmpty(away, "every object outside the view");
}
