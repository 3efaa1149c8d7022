// The ground truth integrator against closed-form cases (slab, linear ramp, ball, overlap, clip
// plane) to 1e-6, and the renderers converging to it as the step shrinks.
#include <gtest/gtest.h>

#include <cmath>

#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/renderers/ground_truth.h"
#include "vobj/render/renderers/renderer.h"

using namespace vobj;
using namespace vobj::render;

namespace {

// Optical depth of a piece of length len along which alpha goes linearly from a0 to a1:
// the integral of -ln(1 - alpha) / unit, with w = 1 - alpha linear: int -ln w = w - w ln w.
double linearAlphaDepth(double a0, double a1, double len, double unit) {
  const double w0 = 1.0 - a0, w1 = 1.0 - a1;
  if (std::abs(w0 - w1) < 1e-14) return -std::log(w0) * len / unit;
  const auto prim = [](double w) { return w - w * std::log(w); };
  return len / unit * (prim(w0) - prim(w1)) / (w0 - w1);
}

// Scene of one volume in voxel = world coordinates (identity grid), unshaded.
Scene oneObject(Volume v, TransferFunction tf) {
  Scene s;
  s.sources.push_back(synth::makeSource("v", std::move(v)));
  VObject o;
  o.id = "v";
  o.source = s.sources.back();
  o.transfer = std::move(tf);
  o.shading = false;
  s.objects.push_back(o);
  s.render.opacityUnitMm = 1.0;
  return s;
}

Ray ray(dvec3 origin, dvec3 dir) {
  return {origin, glm::normalize(dir)};
}

}  // namespace

TEST(GroundTruth, SlabTransmitsPowerOfThicknessWherEverItsFacesLie) {
  // 8 voxels of 1 mm along z: the box spans z in [-0.5, 7.5], 8 mm, whatever the ray's origin.
  for (const double unit : {1.0, 2.5})
    for (const float a : {0.05f, 0.2f, 0.9f, 1.0f}) {
      Scene s = oneObject(synth::makeVolume({6, 6, 8}, dmat4(1.0), VoxelType::Float32, [](const dvec3&) { return 100.0; }),
                          synth::constantTransfer({0.2f, 0.6f, 1.0f}, a));
      s.render.opacityUnitMm = unit;
      for (const double z0 : {-3.0, -1.234567, -0.5000001}) {
        const glm::dvec4 c = groundTruthRay(s, ray({2.3, 2.7, z0}, {0, 0, 1}));
        const double alpha = a >= 1.0f ? 1.0 : 1.0 - std::pow(1.0 - double(a), 8.0 / unit);
        EXPECT_NEAR(c.a, alpha, 1e-6) << a << " " << unit;
        EXPECT_NEAR(c.r, 0.2 * alpha, 1e-6);
        EXPECT_NEAR(c.b, 1.0 * alpha, 1e-6);
      }
    }
}

TEST(GroundTruth, ObliqueRayThroughSlabSeesTheLongerChord) {
  Scene s = oneObject(synth::makeVolume({64, 64, 4}, dmat4(1.0), VoxelType::Float32, [](const dvec3&) { return 1.0; }),
                      synth::constantTransfer(glm::vec3(1.0f), 0.1f));
  const dvec3 dir = glm::normalize(dvec3(0.3, 0.4, 1.0));
  const glm::dvec4 c = groundTruthRay(s, ray(dvec3(30.0, 30.0, 1.5) - 10.0 * dir, dir));
  const double chord = 4.0 / dir.z;
  EXPECT_NEAR(c.a, 1.0 - std::pow(0.9, chord), 1e-6);
}

TEST(GroundTruth, LinearRampMatchesTheClosedForm) {
  // value = 10 i along x, alpha linear in value from 0.05 at i = 2 to 0.6 at i = 30: clip planes
  // keep the ray inside [2, 30] so the clamped border cells play no part.
  const int n = 40;
  Volume v = synth::makeVolume({n, 3, 3}, dmat4(1.0), VoxelType::Float32, [](const dvec3& p) { return 10.0 * p.x; });
  TransferFunction tf({{20.0f, glm::vec3(0.5f), 0.05f}, {300.0f, glm::vec3(0.5f), 0.6f}});
  Scene s = oneObject(std::move(v), tf);
  s.objects[0].clipPlanes = {{dvec3(-1, 0, 0), -2.0}, {dvec3(1, 0, 0), 30.0}};
  for (const double unit : {1.0, 4.0}) {
    s.render.opacityUnitMm = unit;
    for (const double dirX : {1.0, -1.0}) {
      const glm::dvec4 c = groundTruthRay(s, ray({dirX > 0 ? -5.0 : 50.0, 1.0, 1.0}, {dirX, 0, 0}));
      const double t = std::exp(-linearAlphaDepth(0.05, 0.6, 28.0, unit));
      EXPECT_NEAR(c.a, 1.0 - t, 1e-6) << unit;
      EXPECT_NEAR(c.g, 0.5 * (1.0 - t), 1e-6);
    }
  }
}

TEST(GroundTruth, LinearRampWithChangingColourMatchesAnIndependentQuadrature) {
  const int n = 40;
  Volume v = synth::makeVolume({n, 3, 3}, dmat4(1.0), VoxelType::Float32, [](const dvec3& p) { return 10.0 * p.x; });
  TransferFunction tf({{20.0f, glm::vec3(1.0f, 0.0f, 0.0f), 0.05f}, {300.0f, glm::vec3(0.0f, 0.0f, 1.0f), 0.3f}});
  Scene s = oneObject(std::move(v), tf);
  s.objects[0].clipPlanes = {{dvec3(-1, 0, 0), -2.0}, {dvec3(1, 0, 0), 30.0}};
  const glm::dvec4 c = groundTruthRay(s, ray({-5.0, 1.0, 1.0}, {1, 0, 0}));
  // Midpoint rule with 2e5 steps of x in [2, 30] (the ray goes +x: the red end is in front).
  const int steps = 200000;
  const double h = 28.0 / steps;
  double depth = 0.0, red = 0.0, blue = 0.0;
  for (int i = 0; i < steps; ++i) {
    const double f = (i + 0.5) / steps;  // fraction from value 20 to 300
    const double alpha = 0.05 + 0.25 * f, sigma = -std::log1p(-alpha);
    const double tMid = std::exp(-(depth + 0.5 * sigma * h));
    red += (1.0 - f) * sigma * tMid * h;
    blue += f * sigma * tMid * h;
    depth += sigma * h;
  }
  EXPECT_NEAR(c.a, 1.0 - std::exp(-depth), 1e-6);
  EXPECT_NEAR(c.r, red, 1e-6);
  EXPECT_NEAR(c.b, blue, 1e-6);
}

TEST(GroundTruth, BallOfASquaredDistanceFieldMatchesItsExactChord) {
  // value = |p - centre|^2 sampled at the voxels; along a grid line the trilinear reconstruction
  // is the piecewise-linear interpolant of x^2 + const, cell by cell. The transfer function is
  // opaque-ish inside r^2 = 60 and fades to 0 at 61: each cell's alpha is piecewise linear in x,
  // so the expected optical depth is a sum of closed forms.
  const int n = 33;
  const dvec3 centre(16.0);
  Volume v = synth::makeVolume({n, n, n}, dmat4(1.0), VoxelType::Float32,
                               [&](const dvec3& p) { return glm::dot(p - centre, p - centre); });
  const float a = 0.3f;
  TransferFunction tf({{0.0f, glm::vec3(1.0f), a}, {60.0f, glm::vec3(1.0f), a}, {61.0f, glm::vec3(1.0f), 0.0f}});
  Scene s = oneObject(std::move(v), tf);
  const auto alphaOf = [&](double value) {
    if (value <= 60.0) return double(a);
    if (value >= 61.0) return 0.0;
    return double(a) * (61.0 - value);
  };
  for (const glm::ivec2 off : {glm::ivec2(0, 0), glm::ivec2(3, 1), glm::ivec2(5, 5), glm::ivec2(7, 0)}) {
    const double rest = double(off.x * off.x + off.y * off.y);
    double depth = 0.0;
    for (int i = 0; i + 1 < n; ++i) {
      const double v0 = (i - 16.0) * (i - 16.0) + rest, v1 = (i + 1 - 16.0) * (i + 1 - 16.0) + rest;
      // Split the cell where the linear value crosses 60 and 61.
      std::vector<double> xs = {0.0, 1.0};
      for (const double bp : {60.0, 61.0})
        if ((v0 - bp) * (v1 - bp) < 0.0) xs.push_back((bp - v0) / (v1 - v0));
      std::sort(xs.begin(), xs.end());
      for (std::size_t k = 0; k + 1 < xs.size(); ++k)
        depth += linearAlphaDepth(alphaOf(v0 + (v1 - v0) * xs[k]), alphaOf(v0 + (v1 - v0) * xs[k + 1]),
                                  xs[k + 1] - xs[k], 1.0);
    }
    const glm::dvec4 c = groundTruthRay(s, ray({-3.0, 16.0 + off.x, 16.0 + off.y}, {1, 0, 0}));
    EXPECT_NEAR(c.a, 1.0 - std::exp(-depth), 1e-6) << off.x << "," << off.y;
  }
}

TEST(GroundTruth, OverlapAddsExtinctionsAndEmissions) {
  Scene s = oneObject(synth::makeVolume({8, 8, 8}, dmat4(1.0), VoxelType::Float32, [](const dvec3&) { return 1.0; }),
                      synth::constantTransfer({1.0f, 0.0f, 0.0f}, 0.2f));
  VObject second = s.objects[0];
  second.id = "second";
  second.transfer = synth::constantTransfer({0.0f, 0.0f, 1.0f}, 0.5f);
  s.objects.push_back(second);
  const glm::dvec4 c = groundTruthRay(s, ray({3.5, 3.5, -2.0}, {0, 0, 1}));
  const double s1 = -std::log(0.8), s2 = -std::log(0.5), t = std::exp(-(s1 + s2) * 8.0);
  EXPECT_NEAR(c.a, 1.0 - t, 1e-6);
  EXPECT_NEAR(c.r, s1 / (s1 + s2) * (1.0 - t), 1e-6);
  EXPECT_NEAR(c.b, s2 / (s1 + s2) * (1.0 - t), 1e-6);
}

TEST(GroundTruth, FlatShadingOfAConstantVolume) {
  Scene s = oneObject(synth::makeVolume({8, 8, 8}, dmat4(1.0), VoxelType::Float32, [](const dvec3&) { return 1.0; }),
                      synth::constantTransfer({0.5f, 0.5f, 0.5f}, 0.2f));
  s.objects[0].shading = true;
  const Material m = s.objects[0].material;
  const glm::dvec4 c = groundTruthRay(s, ray({3.5, 3.5, -2.0}, {0, 0, 1}));
  // Zero gradient: ambient plus full diffuse from the one headlight (kernels/shading.h shade()).
  const double alpha = 1.0 - std::pow(0.8, 8.0);
  EXPECT_NEAR(c.r, 0.5 * (m.ambient + m.diffuse) * alpha, 1e-6);
}

TEST(GroundTruth, RenderersConvergeToItAsTheStepShrinks) {
  // The shaded torso phantom: both renderers' error against the ground truth falls with the step
  // (a sampled march converges to the integral it approximates), and at a quarter voxel it is
  // small. The bound is loose on purpose: it checks that truth and renderers model the same thing,
  // not how accurate a given step is (that is `vobj bench accuracy`).
  Scene s = synth::torsoScene({48, 32, 40}, {8.0, 8.0, 8.0}, 24, 24);
  s.render.earlyTermination = 2.0f;  // the truth has no early termination
  s.render.threads = 2;
  GroundTruthStats st;
  const Image truth = renderGroundTruth(s, {}, &st);
  EXPECT_GT(st.pieces, 0u);
  double maxA = 0.0;
  for (const auto& p : truth.pixels) maxA = std::max(maxA, double(p.a));
  EXPECT_GT(maxA, 0.3) << "the phantom is in view";
  for (const char* name : {"reference", "segmented"}) {
    double previous = 1e9;
    for (const double step : {8.0, 2.0, 0.5}) {
      s.render.stepMm = step;
      const Image img = makeRenderer(name)->render(s, nullptr);
      double sum = 0.0;
      for (std::size_t i = 0; i < img.pixels.size(); ++i)
        for (int c = 0; c < 4; ++c) sum += std::pow(double(img.pixels[i][c] - truth.pixels[i][c]), 2.0);
      const double rmse = std::sqrt(sum / double(4 * img.pixels.size()));
      EXPECT_LT(rmse, previous) << name << " step " << step;
      previous = rmse;
    }
    EXPECT_LT(previous, 0.02) << name << " at a sixteenth of a voxel";
  }
}
