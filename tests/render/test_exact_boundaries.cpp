// Exact boundaries (RenderSettings::exactBoundaries, exact_boundaries.h): a slab's transmittance
// is the closed form (1 - a)^(L / unit) at every step and wherever the sample grid falls against
// its faces, in both renderers and every kernel of the segmented one; without the option the
// transmittance follows the number of samples (the grid dependence the option removes), so
// images without it stay what they were.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "brute_force.h"
#include "vobj/render/kernels/exact_boundaries.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/renderers/ground_truth.h"
#include "vobj/render/renderers/reference_renderer.h"
#include "vobj/render/renderers/segmented_renderer.h"

using namespace vobj;
using namespace vobj::render;
using vobj::render::test::maxDiff;

namespace {

constexpr double kSpacing = 1.3;  // mm: voxel and step lengths are not round numbers
constexpr int kSlabVoxels = 7;
constexpr double kFront = -kSpacing * kSlabVoxels / 2.0;  // the voxel box's front face (z)
// The box's back is clipped away by the plane z = kFront + kThickness: 6.37 voxels, not a whole
// number of any step below, so the grid falls differently on the front face and on the plane.
constexpr double kThickness = kSpacing * 6.37;

// A slab of constant value along z, from the voxel box's front face to a clip plane, wide in x and
// y, unshaded, constant colour and alpha per opacity unit.
Scene slabScene(float alpha, double stepMm) {
  Scene s;
  s.sources.push_back(
      synth::makeSource("slab", synth::makeSlab({24, 24, kSlabVoxels}, dvec3(kSpacing), 100.0)));
  VObject o;
  o.id = "slab";
  o.source = s.sources.back();
  o.transfer = synth::constantTransfer({0.25f, 0.5f, 1.0f}, alpha);
  o.shading = false;
  o.clipPlanes.push_back({dvec3(0.0, 0.0, 1.0), kFront + kThickness});
  s.objects.push_back(o);
  s.render.width = 3;
  s.render.height = 3;
  s.render.stepMm = stepMm;
  s.render.opacityUnitMm = 1.0;
  s.render.earlyTermination = 1.0f;  // the whole slab: no early stop before it ends
  s.render.threads = 1;
  return s;
}

// Orthographic view along +z whose camera plane lies `frontMm` before the slab's front face: the
// rays enter at t0 = frontMm, so frontMm / step modulo 1 is where the grid falls on the face.
void lookAlongZ(Scene& s, double frontMm) {
  s.camera.projection = Camera::Projection::Orthographic;
  s.camera.position = dvec3(0.4, -0.3, kFront - frontMm);
  s.camera.target = s.camera.position + dvec3(0.0, 0.0, 1.0);
  s.camera.up = dvec3(0.0, 1.0, 0.0);
  s.camera.heightMm = 6.0;
}

// Samples of [t0, t1] on the grid k * step (the renderers' rule without exact boundaries).
int samplesIn(double t0, double t1, double step) {
  return int(std::floor(t1 / step) - std::ceil(t0 / step)) + 1;
}

std::vector<std::pair<std::string, Image>> renderAll(const Scene& s) {
  std::vector<std::pair<std::string, Image>> out;
  ReferenceRenderer ref;
  out.emplace_back("reference", ref.render(s));
  for (const int brick : {8, 16})
    for (const test::KernelVariant& v : test::kKernelVariants) {
      if (!v.runsHere()) continue;
      SegmentedRenderer seg(v.options(brick, 2));
      out.emplace_back(std::string("segmented ") + v.name + " brick " + std::to_string(brick), seg.render(s));
    }
  return out;
}

}  // namespace

TEST(ExactBoundaries, SlabTransmittanceIsTheClosedFormAtEveryStepAndGridOffset) {
  for (const float a : {0.05f, 0.3f, 1.0f})
    for (const double stepVoxels : {2.0, 1.0, 0.5, 0.25}) {
      const double step = stepVoxels * kSpacing;
      Scene s = slabScene(a, step);
      s.render.exactBoundaries = true;
      const double transmit =
          a >= 1.0f ? 0.0 : std::pow(1.0 - double(a), kThickness / s.render.opacityUnitMm);
      for (const double offset : {0.0, 0.1, 0.25, 0.37, 0.5, 0.73, 0.999}) {
        lookAlongZ(s, 20.0 + offset * step);
        for (const auto& [name, img] : renderAll(s)) {
          SCOPED_TRACE(name + ", alpha " + std::to_string(a) + ", step " + std::to_string(stepVoxels) +
                       " voxel, grid offset " + std::to_string(offset));
          for (const glm::vec4& p : img.pixels) {
            ASSERT_NEAR(1.0 - double(p.a), transmit, 1e-4);
            ASSERT_NEAR(double(p.r), 0.25 * (1.0 - transmit), 1e-4);
            ASSERT_NEAR(double(p.b), 1.0 * (1.0 - transmit), 1e-4);
          }
        }
      }
    }
}

TEST(ExactBoundaries, WithoutThemTheSlabIsAsThickAsItsSamples) {
  // The default: every sample one whole step, so the slab transmits (1 - a)^(N step / unit) with N
  // its samples, which moves with the grid by up to a step of thickness.
  const float a = 0.3f;
  for (const double stepVoxels : {2.0, 1.0, 0.5, 0.25}) {
    const double step = stepVoxels * kSpacing;
    Scene s = slabScene(a, step);
    double worst = 0.0;
    for (const double offset : {0.0, 0.1, 0.25, 0.37, 0.5, 0.73, 0.999}) {
      const double front = 20.0 + offset * step;
      lookAlongZ(s, front);
      const int n = samplesIn(front, front + kThickness, step);
      const double sampled = std::pow(1.0 - double(a), n * step);
      for (const auto& [name, img] : renderAll(s)) {
        SCOPED_TRACE(name + ", step " + std::to_string(stepVoxels) + " voxel, grid offset " +
                     std::to_string(offset));
        for (const glm::vec4& p : img.pixels) ASSERT_NEAR(1.0 - double(p.a), sampled, 2e-5);
      }
      worst = std::max(worst, std::abs(sampled - std::pow(1.0 - double(a), kThickness)));
    }
    // The grid dependence is real at every step (the offsets move the front face across the grid,
    // and the thickness is no whole number of steps).
    EXPECT_GT(worst, 1e-3) << "step " << stepVoxels << " voxel";
  }
}

TEST(ExactBoundaries, ObliqueRaysAndClipPlanesMatchTheGroundTruth) {
  // Perspective rays leave through the slab's sides and an oblique clip plane cuts it: every
  // chord differs, and each pixel's opacity is the closed form of its own chord, which the ground
  // truth integrates exactly (a constant medium).
  for (const double stepVoxels : {2.0, 1.0, 0.5, 0.25}) {
    Scene s = slabScene(0.2f, stepVoxels * kSpacing);
    s.render.exactBoundaries = true;
    s.render.width = 12;
    s.render.height = 10;
    s.objects[0].clipPlanes = {{glm::normalize(dvec3(0.4, -0.2, 1.0)), 1.7}};
    s.camera =
        synth::perspectiveCamera(dvec3(3.0, -2.0, 0.0), 45.0, glm::normalize(dvec3(0.35, 0.2, 1.0)), 50.0);
    s.camera.up = dvec3(0.0, 1.0, 0.0);
    const Image truth = renderGroundTruth(s);
    EXPECT_GT(test::maxAlpha(truth), 0.3f) << "the view must see the slab";
    for (const auto& [name, img] : renderAll(s)) {
      SCOPED_TRACE(name + ", step " + std::to_string(stepVoxels) + " voxel");
      EXPECT_LE(maxDiff(img, truth), 1e-4f);
    }
    EXPECT_LE(maxDiff(test::bruteForce(s), truth), 1e-4f) << "the brute-force loop";
  }
}

TEST(ExactBoundaries, ASliverThinnerThanAStepKeepsItsOpacity) {
  // 0.3 voxels between the front face and a clip plane, sampled every 2 voxels: most grids hold
  // no sample in it (without the option it then vanishes); with it, the nearer sample stands for
  // the sliver's length.
  const double step = 2.0 * kSpacing, thin = 0.3 * kSpacing;
  Scene s = slabScene(0.6f, step);
  s.objects[0].clipPlanes = {{dvec3(0.0, 0.0, 1.0), kFront + thin}};
  int vanished = 0;
  for (const double offset : {0.0, 0.1, 0.25, 0.37, 0.5, 0.73, 0.999}) {
    lookAlongZ(s, 20.0 + offset * step);
    s.render.exactBoundaries = false;
    ReferenceRenderer ref;
    vanished += ref.render(s).pixels[0].a == 0.0f;
    s.render.exactBoundaries = true;
    for (const auto& [name, img] : renderAll(s)) {
      SCOPED_TRACE(name + ", grid offset " + std::to_string(offset));
      for (const glm::vec4& p : img.pixels) ASSERT_NEAR(1.0 - double(p.a), std::pow(0.4, thin), 1e-4);
    }
  }
  EXPECT_GT(vanished, 3) << "without exact boundaries the sliver is missed by most grids";
}

TEST(ExactBoundaries, TheCameraInsideAnObjectIntegratesFromItsPlane) {
  // The camera plane inside the slab: the ray starts at t = 0, so the slab in front of it counts
  // from there: (1 - a)^(back face - 0).
  for (const double stepVoxels : {2.0, 0.5}) {
    const double step = stepVoxels * kSpacing;
    Scene s = slabScene(0.3f, step);
    s.render.exactBoundaries = true;
    lookAlongZ(s, -2.345);  // the camera plane 2.345 mm behind the front face
    const double transmit = std::pow(0.7, kThickness - 2.345);
    for (const auto& [name, img] : renderAll(s)) {
      SCOPED_TRACE(name + ", step " + std::to_string(stepVoxels));
      for (const glm::vec4& p : img.pixels) ASSERT_NEAR(1.0 - double(p.a), transmit, 1e-4);
    }
  }
}

TEST(ExactBoundaries, StepLengthsAddUpToTheInterval) {
  // intersect()'s step lengths: first + last + (interior samples) = (t1 - t0) / step, each end
  // between 0 and 1.5 steps; one sample: the whole interval.
  Scene s = slabScene(0.5f, 1.0);
  const std::vector<PreparedObject> objs = prepareObjects(s);
  ASSERT_EQ(objs.size(), 1u);
  int between = 0;
  for (const double step : {0.3, 1.0, 2.7, 12.0})
    for (const double front : {0.5, 5.0, 5.05, 5.5, 5.95}) {  // 0.5 at step 12: between samples 0 and 1
      const Ray ray{dvec3(0.0, 0.0, kFront - front), dvec3(0.0, 0.0, 1.0)};
      BoundarySteps steps;
      const ObjectRay r = intersect(objs[0], ray, step, steps);
      ASSERT_FALSE(r.empty()) << step << " " << front;
      const double interior = double(std::max<std::int64_t>(r.kLast - r.kFirst - 1, 0));
      const double total =
          r.kFirst == r.kLast ? double(steps.first) : double(steps.first) + double(steps.last) + interior;
      EXPECT_NEAR(total * step, kThickness, 1e-5) << step << " " << front;
      EXPECT_GT(steps.first, 0.0f);
      EXPECT_LE(steps.first, 1.5f);
      EXPECT_GT(steps.last, 0.0f);
      EXPECT_LE(steps.last, 1.5f);
      // The same samples as without the option, except for an interval between two samples.
      const ObjectRay plain = intersect(objs[0], ray, step);
      if (plain.empty()) {
        ++between;
        EXPECT_EQ(r.kFirst, r.kLast) << step << " " << front;
        EXPECT_EQ(r.kFirst, std::llround((front + kThickness / 2.0) / step)) << "the nearer sample";
      } else {
        EXPECT_EQ(plain.kFirst, r.kFirst);
        EXPECT_EQ(plain.kLast, r.kLast);
      }
    }
  EXPECT_EQ(between, 1) << "step 12 from 0.5 mm: the one interval between two samples";
}

TEST(ExactBoundaries, ShortenStepCorrectsOpacityAndColourForTheLength) {
  glm::vec4 c(0.1f, 0.2f, 0.3f, 0.4f);  // rgb (0.25, 0.5, 0.75) at alpha 0.4
  ASSERT_TRUE(shortenStep(c, 0.5f));
  const double a = 1.0 - std::sqrt(0.6);
  EXPECT_NEAR(c.a, a, 1e-6);
  EXPECT_NEAR(c.r, 0.25 * a, 1e-6);
  EXPECT_NEAR(c.b, 0.75 * a, 1e-6);
  glm::vec4 opaque(0.5f, 0.5f, 0.5f, 1.0f);
  ASSERT_TRUE(shortenStep(opaque, 0.01f));
  EXPECT_EQ(opaque.a, 1.0f);
  glm::vec4 none(0.1f, 0.1f, 0.1f, 0.2f);
  EXPECT_FALSE(shortenStep(none, 0.0f)) << "a zero-length interval contributes nothing";
}

TEST(ExactBoundaries, WithPreIntegrationTheSlabIsStillTheClosedForm) {
  // Pre-integration takes a step's front and back values half a step either side of the sample;
  // on a constant slab both are the slab's value (the box clamps to its edge), so the table gives
  // the post-classified step and the end samples' shortening makes the thickness exact, as
  // without pre-integration. Fails if the pre-integrated path skips the shortening.
  for (const double stepVoxels : {2.0, 0.5}) {
    const double step = stepVoxels * kSpacing;
    Scene s = slabScene(0.3f, step);
    s.render.exactBoundaries = true;
    s.render.preIntegration = true;
    const double transmit = std::pow(0.7, kThickness);
    for (const double offset : {0.0, 0.37, 0.73}) {
      lookAlongZ(s, 20.0 + offset * step);
      for (const auto& [name, img] : renderAll(s)) {
        SCOPED_TRACE(name + ", step " + std::to_string(stepVoxels) + " voxel, grid offset " +
                     std::to_string(offset));
        for (const glm::vec4& p : img.pixels) ASSERT_NEAR(1.0 - double(p.a), transmit, 1e-4);
      }
    }
  }
}

TEST(ExactBoundaries, WithPreIntegrationOnARampTheEndSamplesStayClose) {
  // A value ramp along z cut by a clip plane between samples: an end sample's ramp runs from half
  // a step before it to half a step after, past the boundary, while it stands only for the part
  // inside; its opacity is shortened as if the value were constant over that part. So the
  // combination is approximate at the two end samples, by the opacity change over the half step
  // they reach past the boundary. Against the exact integral (the ground truth), at a 2-voxel
  // step on a transfer function whose opacity nearly doubles across the slab: measured up to
  // 0.0029 over the grid offsets, held under 0.006 (twice that), while the grid dependence that
  // exact boundaries remove stays removed (without them: up to 0.034, so at least 5x worse).
  Scene s;
  s.sources.push_back(synth::makeSource(
      "ramp", synth::makeLinearRamp({16, 16, 24}, dvec3(kSpacing), glm::dvec4(0.0, 0.0, 10.0, 100.0))));
  VObject o;
  o.id = "ramp";
  o.source = s.sources.back();
  o.transfer = TransferFunction({{0.0f, {1.0f, 0.5f, 0.25f}, 0.05f}, {400.0f, {0.25f, 0.5f, 1.0f}, 0.2f}});
  o.shading = false;
  o.clipPlanes.push_back({dvec3(0.0, 0.0, 1.0), 0.37 * kSpacing});
  s.objects.push_back(o);
  s.render.width = 3;
  s.render.height = 3;
  s.render.opacityUnitMm = 1.0;
  s.render.earlyTermination = 1.0f;
  s.render.threads = 1;
  s.render.preIntegration = true;
  const double step = 2.0 * kSpacing;
  s.render.stepMm = step;
  const double front = -kSpacing * 24 / 2.0;
  double worstExact = 0.0, worstPlain = 0.0;
  for (const double offset : {0.0, 0.1, 0.25, 0.37, 0.5, 0.73, 0.999}) {
    s.camera.projection = Camera::Projection::Orthographic;
    s.camera.position = dvec3(0.4, -0.3, front - 20.0 - offset * step);
    s.camera.target = s.camera.position + dvec3(0.0, 0.0, 1.0);
    s.camera.up = dvec3(0.0, 1.0, 0.0);
    s.camera.heightMm = 6.0;
    const Image truth = renderGroundTruth(s);
    ASSERT_GT(truth.pixels[4].a, 0.5f) << "the ramp must be visible";
    s.render.exactBoundaries = true;
    for (const auto& [name, img] : renderAll(s)) {
      SCOPED_TRACE(name + ", grid offset " + std::to_string(offset));
      worstExact = std::max(worstExact, double(maxDiff(img, truth)));
      EXPECT_LE(maxDiff(img, truth), 6e-3f);
    }
    s.render.exactBoundaries = false;
    ReferenceRenderer ref;
    worstPlain = std::max(worstPlain, double(maxDiff(ref.render(s), truth)));
  }
  EXPECT_GT(worstPlain, 5.0 * worstExact) << "exact boundaries must still remove the grid dependence";
  std::printf("pre-integrated ramp, worst error: exact boundaries %.5f, without %.5f\n", worstExact,
              worstPlain);
}
