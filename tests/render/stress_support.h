#pragma once
// What every case of the numerical stress suite (test_stress_*.cpp, ctest label `stress`) checks
// besides its own expectation: every pixel finite, the same bits for 1 and 3 threads and for a
// second render, and the segmented renderer (every kernel, two brick sizes) within 1e-4 of the
// reference, the tolerance of the renderers' other comparisons (float round-off of the same
// samples). Plus the scenes the cases share: a constant slab, closed forms, the ground truth.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>

#include "brute_force.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/renderers/ground_truth.h"
#include "vobj/render/renderers/reference_renderer.h"
#include "vobj/render/renderers/segmented_renderer.h"

namespace vobj::render::stress {

// The colour of the suite's objects: distinct channels, so a channel mix-up shows.
inline constexpr glm::vec3 kRgb{0.25f, 0.5f, 1.0f};

inline bool allFinite(const Image& img) {
  for (const glm::vec4& p : img.pixels)
    if (!std::isfinite(p.r) || !std::isfinite(p.g) || !std::isfinite(p.b) || !std::isfinite(p.a))
      return false;
  return true;
}

inline bool sameBits(const Image& a, const Image& b) {
  return a.width == b.width && a.height == b.height &&
         std::memcmp(a.pixels.data(), b.pixels.data(), a.pixels.size() * sizeof(glm::vec4)) == 0;
}

// Renders `scene` with every renderer and returns the reference's image after checking what the
// header says. `bricks`: the segmented renderer's brick sizes.
inline Image renderAgreeing(Scene scene, const std::string& what,
                            std::initializer_list<int> bricks = {8, 32}) {
  SCOPED_TRACE(what);
  scene.render.threads = 1;
  const Image ref = ReferenceRenderer().render(scene);
  EXPECT_TRUE(allFinite(ref)) << "reference: a non-finite pixel";
  EXPECT_TRUE(sameBits(ReferenceRenderer().render(scene), ref)) << "reference: a second render differs";
  scene.render.threads = 3;
  EXPECT_TRUE(sameBits(ReferenceRenderer().render(scene), ref)) << "reference: 3 threads differ from 1";
  for (const int brick : bricks)
    for (const test::KernelVariant& v : test::kKernelVariants) {
      if (!v.runsHere()) continue;
      SCOPED_TRACE(std::string("segmented ") + v.name + ", brick " + std::to_string(brick));
      SegmentedRenderer seg(v.options(brick, 8));
      scene.render.threads = 1;
      const Image one = seg.render(scene);
      EXPECT_TRUE(allFinite(one)) << "a non-finite pixel";
      EXPECT_LE(test::maxDiff(one, ref), 1e-4f) << "differs from the reference";
      EXPECT_TRUE(sameBits(seg.render(scene), one)) << "a second render differs";
      scene.render.threads = 3;
      EXPECT_TRUE(sameBits(seg.render(scene), one)) << "3 threads differ from 1";
    }
  return ref;
}

// Largest difference of any channel to the ground truth of the same scene.
inline float groundTruthError(const Scene& scene, const Image& img) {
  return test::maxDiff(img, renderGroundTruth(scene));
}

// One object on one source, unshaded, constant colour and alpha: a constant medium, whose
// transmittance along a chord L is (1 - alpha)^(L / unit) and whose colour is rgb times its
// opacity, which the ground truth integrates exactly.
inline Scene constantObject(Volume volume, float alpha, glm::vec3 rgb = kRgb) {
  Scene s;
  s.sources.push_back(synth::makeSource("v", std::move(volume)));
  VObject o;
  o.id = "v";
  o.source = s.sources.back();
  o.transfer = synth::constantTransfer(rgb, alpha);
  o.shading = false;
  s.objects.push_back(o);
  s.render.width = 8;
  s.render.height = 8;
  s.render.stepMm = 0.5;
  s.render.opacityUnitMm = 1.0;
  s.render.earlyTermination = 1.0f;  // the whole chord counts
  s.render.exactBoundaries = true;   // the closed forms hold at any grid position
  return s;
}

// A volume on the identity grid (voxel coordinates are world millimetres) holding f(i, j, k).
inline Volume identityVolume(glm::ivec3 dims, const std::function<double(const dvec3&)>& f,
                             VoxelType type = VoxelType::Float32) {
  return synth::makeVolume(dims, dmat4(1.0), type, f);
}

// An orthographic camera looking along `dir` from `position`, with image up `up`.
inline Camera orthographic(dvec3 position, dvec3 dir, dvec3 up, double heightMm) {
  Camera c;
  c.projection = Camera::Projection::Orthographic;
  c.position = position;
  c.target = position + dir;
  c.up = up;
  c.heightMm = heightMm;
  return c;
}

// Every pixel within `tol` of alpha = 1 - (1 - a)^(L / unit) and rgb * alpha.
inline void expectClosedForm(const Image& img, double a, double lengthOverUnit, glm::vec3 rgb,
                             double tol = 1e-4) {
  const double alpha = a >= 1.0 ? 1.0 : 1.0 - std::pow(1.0 - a, lengthOverUnit);
  for (const glm::vec4& p : img.pixels) {
    ASSERT_NEAR(double(p.a), alpha, tol);
    ASSERT_NEAR(double(p.r), double(rgb.r) * alpha, tol);
    ASSERT_NEAR(double(p.b), double(rgb.b) * alpha, tol);
  }
}

}  // namespace vobj::render::stress
