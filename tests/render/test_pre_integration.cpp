// Pre-integrated transfer functions (RenderSettings::preIntegration, pre_integration.h): the
// table against closed forms of the slab integral, a constant volume giving the post-classified
// image exactly, a linear ramp through a feature narrower than a step matching the ground truth
// where post-classification at the same step misses it, and every renderer and kernel giving the
// same image.
#include <gtest/gtest.h>

#include <cmath>

#include "brute_force.h"
#include "vobj/render/kernels/pre_integration.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/renderers/ground_truth.h"
#include "vobj/render/renderers/reference_renderer.h"
#include "vobj/render/renderers/segmented_renderer.h"

using namespace vobj;
using namespace vobj::render;
using vobj::render::test::maxDiff;

namespace {

// Largest absolute difference of premultiplied RGBA between an image and the ground truth.
double maxError(const Image& a, const Image& truth) {
  double m = 0.0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i)
    for (int c = 0; c < 4; ++c) m = std::max(m, std::fabs(double(a.pixels[i][c]) - double(truth.pixels[i][c])));
  return m;
}

std::vector<std::pair<std::string, Image>> renderAll(const Scene& s) {
  std::vector<std::pair<std::string, Image>> out;
  ReferenceRenderer ref;
  out.emplace_back("reference", ref.render(s));
  for (const int brick : {8, 16, 32})
    for (const test::KernelVariant& v : test::kKernelVariants) {
      if (!v.runsHere()) continue;
      SegmentedRenderer seg(v.options(brick, brick == 16 ? 7 : 32));
      out.emplace_back(std::string("segmented ") + v.name + " brick " + std::to_string(brick), seg.render(s));
    }
  return out;
}

// The value runs along z at kRampPerMm; a transfer function with a feature kFeature wide in value
// (alpha 0 -> kPeak -> 0, opacity 0.55 along the ray) is crossed in kFeature / kRampPerMm =
// 0.8 mm, 0.4 of the coarse step: post-classified samples 10 values apart hit it or not by where
// the grid falls.
constexpr double kRampPerMm = 5.0;
constexpr float kFeatureAt = 150.0f, kFeature = 4.0f, kPeak = 0.999f;

TransferFunction featureTransfer() {
  return TransferFunction({{0.0f, {1.0f, 0.6f, 0.2f}, 0.0f},
                           {kFeatureAt, {1.0f, 0.6f, 0.2f}, 0.0f},
                           {kFeatureAt + 0.5f * kFeature, {1.0f, 0.9f, 0.5f}, kPeak},
                           {kFeatureAt + kFeature, {0.2f, 0.4f, 1.0f}, 0.0f},
                           {1000.0f, {0.2f, 0.4f, 1.0f}, 0.0f}});
}

// 16 x 16 x 64 voxels of 1 mm, value 10 * k along z, seen along +z by an orthographic camera whose
// plane lies `offsetMm` before the volume (where the grid falls), unshaded.
Scene rampScene(double stepMm, double offsetMm, bool preIntegration) {
  Scene s;
  s.sources.push_back(synth::makeSource(
      "ramp", synth::makeLinearRamp({16, 16, 64}, dvec3(1.0), glm::dvec4(0.0, 0.0, kRampPerMm, 0.0))));
  VObject o;
  o.id = "ramp";
  o.source = s.sources.back();
  o.transfer = featureTransfer();
  o.shading = false;
  s.objects.push_back(o);
  s.camera.projection = Camera::Projection::Orthographic;
  // centeredWorldFromVoxel: the box spans z in [-32, 32] mm.
  s.camera.position = dvec3(0.13, -0.21, -32.0 - 10.0 - offsetMm);
  s.camera.target = s.camera.position + dvec3(0.0, 0.0, 1.0);
  s.camera.up = dvec3(0.0, 1.0, 0.0);
  s.camera.heightMm = 8.0;
  s.render.width = 4;
  s.render.height = 4;
  s.render.stepMm = stepMm;
  s.render.opacityUnitMm = 1.0;
  s.render.earlyTermination = 1.0f;
  s.render.threads = 1;
  s.render.preIntegration = preIntegration;
  return s;
}

}  // namespace

TEST(PreIntegration, ConstantSlabIsThePostClassifiedStep) {
  // sf == sb: the integral of a constant slab, 1 - (1 - a)^(step / unit), colour times that.
  const TransferFunction tf({{0.0f, {0.2f, 0.4f, 0.8f}, 0.0f}, {100.0f, {1.0f, 0.5f, 0.25f}, 0.8f}});
  for (const double step : {0.25, 1.0, 2.5}) {
    const PreIntegrationTable t(tf, -50.0, 150.0, step, 1.0);
    for (const double v : {-20.0, 10.0, 37.5, 99.0, 120.0}) {
      const glm::vec4 e = tf.evaluate(float(v));
      const double alpha = 1.0 - std::pow(1.0 - double(e.a), step);
      const glm::dvec4 got = t.integrate(v, v);
      // The prefix integrals are piecewise linear on cells of 200 / 32768: their slope is the
      // cell's mean extinction, within 4e-5 of the point's for this alpha's slope.
      EXPECT_NEAR(got.a, alpha, 1e-4) << "value " << v << ", step " << step;
      EXPECT_NEAR(got.r, double(e.r) * alpha, 1e-4) << "value " << v << ", step " << step;
      EXPECT_NEAR(got.b, double(e.b) * alpha, 1e-4) << "value " << v << ", step " << step;
    }
  }
}

TEST(PreIntegration, RampThroughAStepIsTheClosedForm) {
  // Alpha 0 up to 100, linear to 0.5 at 101, 0.5 above: a slab from 0 to 200 spends 1 / 200 of
  // its length in the ramp and 99 / 200 at 0.5. The ramp's extinction integral over the value is
  // the integral of -ln(1 - x / 2) over [0, 1] = 1 + ln(1 / 2); so
  // alpha = 1 - exp(-(step / 200) (1 + ln 0.5 + 99 ln 2)).
  const TransferFunction tf({{0.0f, {1.0f, 1.0f, 1.0f}, 0.0f},
                             {100.0f, {1.0f, 1.0f, 1.0f}, 0.0f},
                             {101.0f, {1.0f, 1.0f, 1.0f}, 0.5f},
                             {200.0f, {1.0f, 1.0f, 1.0f}, 0.5f}});
  for (const double step : {0.5, 2.0}) {
    const PreIntegrationTable t(tf, 0.0, 200.0, step, 1.0);
    const double expected = 1.0 - std::exp(-(step / 200.0) * (1.0 + std::log(0.5) + 99.0 * std::log(2.0)));
    for (const auto& [sf, sb] : {std::pair{0.0, 200.0}, std::pair{200.0, 0.0}}) {
      EXPECT_NEAR(t.integrate(sf, sb).a, expected, 1e-6) << "step " << step;
      // The table's entries sample that integral on its warped grid; 0 and 200 are entries.
      EXPECT_NEAR(double(t.lookup(float(sf), float(sb)).a), expected, 1e-5) << "step " << step;
      EXPECT_NEAR(double(t.lookup(float(sf), float(sb)).r), 1.0, 1e-5) << "white stays white";
    }
    // A slab entirely below the ramp is transparent, entirely above it the constant step.
    EXPECT_EQ(t.integrate(10.0, 90.0).a, 0.0);
    EXPECT_NEAR(t.integrate(150.0, 190.0).a, 1.0 - std::pow(0.5, step), 1e-9);
  }
}

TEST(PreIntegration, FrontToBackOrderOfColours) {
  // A slab that is red and nearly opaque at the front and blue at the back shows mostly red: the
  // table composites its sub-slabs front to back, so the order matters and reversing it swaps them.
  const TransferFunction tf({{0.0f, {1.0f, 0.0f, 0.0f}, 0.95f}, {100.0f, {0.0f, 0.0f, 1.0f}, 0.95f}});
  const PreIntegrationTable t(tf, 0.0, 100.0, 2.0, 1.0);
  const glm::vec4 fwd = t.lookup(0.0f, 100.0f), back = t.lookup(100.0f, 0.0f);
  EXPECT_GT(fwd.r, 2.0f * fwd.b);
  EXPECT_GT(back.b, 2.0f * back.r);
  EXPECT_NEAR(fwd.a, back.a, 1e-6f) << "opacity does not depend on the order";
}

TEST(PreIntegration, ConstantVolumeGivesThePostClassifiedImage) {
  // Every front and back value equal: each sample takes the transfer table's entry, so the image
  // is the post-classified one bit for bit, shaded or not, in every renderer.
  for (const bool shading : {false, true}) {
    Scene s = synth::singleObjectScene(VoxelType::Float32, 24, 12, 12);
    s.sources[0] = synth::makeSource("c", synth::makeSlab({24, 24, 24}, dvec3(1.0), 97.3));
    s.objects[0].source = s.sources[0];
    s.objects[0].shading = shading;
    s.render.stepMm = 1.7;
    s.render.threads = 1;
    const auto post = renderAll(s);
    s.render.preIntegration = true;
    const auto pre = renderAll(s);
    ASSERT_EQ(post.size(), pre.size());
    bool visible = false;
    for (const glm::vec4& p : post[0].second.pixels) visible |= p.a > 0.1f;
    ASSERT_TRUE(visible) << "the comparison would be vacuous";
    for (std::size_t i = 0; i < pre.size(); ++i)
      EXPECT_EQ(maxDiff(pre[i].second, post[i].second), 0.0f) << pre[i].first << ", shading " << shading;
  }
}

TEST(PreIntegration, NarrowFeatureOnARampMatchesTheGroundTruthAtACoarseStep) {
  // At a 2 mm step the feature (0.1 mm along the ray) lies between two samples, so the
  // post-classified image misses most of it: its error is the feature's whole opacity (0.55) for
  // most grid offsets. The volume is exactly linear along the rays, so pre-integration's ramp is
  // the truth and its only error is the table's (bilinear interpolation of 256 x 256 entries on
  // the warped axis): 0.0010-0.0013 measured at these offsets, held under 0.005 (1 % of the
  // feature); post-classification's worst offset at least 50 times worse (measured: 400 times).
  const Image truth = renderGroundTruth(rampScene(2.0, 0.0, false));
  double truthAlpha = 0.0;
  for (const glm::vec4& p : truth.pixels) truthAlpha = std::max(truthAlpha, double(p.a));
  ASSERT_GT(truthAlpha, 0.5) << "the feature must be visible in the ground truth";
  double worstPost = 0.0, worstPre = 0.0;
  for (const double offset : {0.0, 0.3, 0.77, 1.1, 1.5, 1.93}) {
    SCOPED_TRACE("grid offset " + std::to_string(offset) + " mm");
    // The ground truth does not depend on the camera plane's distance (no grid): one suffices,
    // but the offset changes t, so compute it for each.
    const Image t = renderGroundTruth(rampScene(2.0, offset, false));
    ReferenceRenderer ref;
    const double post = maxError(ref.render(rampScene(2.0, offset, false)), t);
    const double pre = maxError(ref.render(rampScene(2.0, offset, true)), t);
    EXPECT_LT(pre, 0.005);
    worstPost = std::max(worstPost, post);
    worstPre = std::max(worstPre, pre);
  }
  EXPECT_GT(worstPost, 0.3) << "post-classification misses the feature at some grid offset";
  EXPECT_GT(worstPost, 50.0 * worstPre) << "post-classification must be far worse at this step";
  // At a fine step too the table's error stays that small.
  {
    ReferenceRenderer ref;
    EXPECT_LT(maxError(ref.render(rampScene(0.05, 0.0, true)), truth), 0.01);
  }
}

TEST(PreIntegration, EveryRendererAndKernelGivesTheSameImage) {
  // Shaded, labelled, two objects overlapping (mono and multi segments), empty space skipped with
  // the visibility widened by half a step: the reference and every segmented variant agree to
  // float round-off (the segmented renderer skips only samples the table gives no opacity).
  Scene s = synth::torsoScene({48, 32, 40}, {8.0, 8.0, 8.0}, 40, 40);
  for (const double step : {3.0, 9.0}) {
    s.render.stepMm = step;
    s.render.threads = 2;
    s.render.preIntegration = true;
    const auto all = renderAll(s);
    float alpha = 0.0f;
    for (const glm::vec4& p : all[0].second.pixels) alpha = std::max(alpha, p.a);
    ASSERT_GT(alpha, 0.2f) << "the scene shows nothing";
    for (std::size_t i = 1; i < all.size(); ++i)
      EXPECT_LE(maxDiff(all[i].second, all[0].second), 1e-5f) << all[i].first << ", step " << step;
    // And not the post-classified image: the option changes something.
    s.render.preIntegration = false;
    ReferenceRenderer ref;
    EXPECT_GT(maxDiff(ref.render(s), all[0].second), 1e-3f) << "step " << step;
  }
}
