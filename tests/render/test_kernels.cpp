// Shared kernels (kernels/ray.h, reconstruction.h, shading.h; transfer_function.h): exactness on linear data, gradients carried to
// world space, conservative maxAlpha, finite shading, intersect() ranges, Eq. 1 associativity.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "vobj/core/error.h"
#include "vobj/render/kernels/shading.h"
#include "vobj/render/phantoms/synthetic.h"

using namespace vobj;
using namespace vobj::render;

TEST(Kernels, TrilinearIsExactOnLinearFunctions) {
  const glm::dvec4 c{3.0, -2.0, 5.0, 100.0};
  const Volume v = synth::makeLinearRamp({9, 7, 6}, dvec3(1.0), c, VoxelType::Float32);
  const LinearAccessor<float> a(v);
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> ux(0.0f, 8.0f), uy(0.0f, 6.0f), uz(0.0f, 5.0f);
  for (int n = 0; n < 2000; ++n) {
    const glm::vec3 p(ux(rng), uy(rng), uz(rng));
    const double expected = c.x * p.x + c.y * p.y + c.z * p.z + c.w;
    ASSERT_NEAR(trilinear(a, p), expected, 1e-4) << p.x << " " << p.y << " " << p.z;
  }
  // At voxel centres it returns the voxel exactly; outside the grid it clamps to the border.
  EXPECT_EQ(trilinear(a, glm::vec3(2, 3, 4)), float(v.value(2, 3, 4)));
  EXPECT_EQ(trilinear(a, glm::vec3(-0.5f, 3, 4)), float(v.value(0, 3, 4)));
}

TEST(Kernels, TrilinearOfIntegerTypesMatchesFloat) {
  const glm::dvec4 c{2.0, 3.0, 1.0, 7.0};
  const Volume f = synth::makeLinearRamp({6, 6, 6}, dvec3(1.0), c, VoxelType::Float32);
  const Volume u8 = synth::makeLinearRamp({6, 6, 6}, dvec3(1.0), c, VoxelType::UInt8);
  const Volume i16 = synth::makeLinearRamp({6, 6, 6}, dvec3(1.0), c, VoxelType::Int16);
  const Volume u16 = synth::makeLinearRamp({6, 6, 6}, dvec3(1.0), c, VoxelType::UInt16);
  const glm::vec3 p(1.3f, 2.7f, 4.1f);
  const float ref = trilinear(LinearAccessor<float>(f), p);
  EXPECT_EQ(trilinear(LinearAccessor<std::uint8_t>(u8), p), ref);
  EXPECT_EQ(trilinear(LinearAccessor<std::int16_t>(i16), p), ref);
  EXPECT_EQ(trilinear(LinearAccessor<std::uint16_t>(u16), p), ref);
}

TEST(Kernels, GradientOfLinearRampIsExactInVoxelSpace) {
  const glm::dvec4 c{3.0, -2.0, 5.0, 100.0};
  const Volume v = synth::makeLinearRamp({10, 10, 10}, dvec3(1.0), c, VoxelType::Float32);
  const LinearAccessor<float> a(v);
  // Interior points: one voxel either side stays inside the grid.
  for (const glm::vec3 p : {glm::vec3(1.5f, 2.25f, 3.75f), glm::vec3(4, 4, 4), glm::vec3(7.9f, 1.1f, 5.5f)}) {
    const glm::vec3 g = gradient(a, p);
    EXPECT_NEAR(g.x, 3.0, 1e-4);
    EXPECT_NEAR(g.y, -2.0, 1e-4);
    EXPECT_NEAR(g.z, 5.0, 1e-4);
  }
}

TEST(Kernels, GradientIsCarriedToWorldSpaceUnderAnisotropicSpacingAndRotation) {
  // A physical field f(x) = dot(w, x) + 50 sampled on an anisotropic, rotated grid, and the object
  // moved by a rotation + non-uniform scale: the world gradient must be that of
  // f(objectFromWorld x), i.e. inverse-transpose(worldFromObject linear) * w.
  const dvec3 w{0.7, -1.3, 2.1};
  const dmat4 worldFromVoxel =
      translation({-10, 4, 7}) * rotation({1, 2, 0.5}, 37.0) * scaling({0.6, 1.4, 2.5});
  Volume v = synth::makeVolume({12, 12, 12}, worldFromVoxel, VoxelType::Float32,
                               [&](const dvec3& x) { return glm::dot(w, x) + 50.0; });
  Scene s;
  s.sources.push_back(std::make_shared<DataSource>("f", std::make_shared<const Volume>(std::move(v))));
  VObject o;
  o.id = "f";
  o.source = s.sources[0];
  o.transfer = synth::constantTransfer({1, 1, 1}, 0.5f);
  o.worldFromObject = rotation({0, 0, 1}, -25.0) * scaling({2.0, 1.0, 0.5});
  s.objects.push_back(o);
  const auto prepared = prepareObjects(s);
  ASSERT_EQ(prepared.size(), 1u);
  const LinearAccessor<float> a(s.sources[0]->volume());
  const glm::vec3 gWorld = prepared[0].gradientToWorld * gradient(a, glm::vec3(5.5f, 6.0f, 4.5f));
  const dvec3 expected = normalMatrix(o.worldFromObject) * w;
  EXPECT_NEAR(gWorld.x, expected.x, 1e-4 * glm::length(expected));
  EXPECT_NEAR(gWorld.y, expected.y, 1e-4 * glm::length(expected));
  EXPECT_NEAR(gWorld.z, expected.z, 1e-4 * glm::length(expected));
  // Cross-check by finite differences of f in world space along each axis.
  const dmat4 objectFromWorld = invertAffine(o.worldFromObject);
  const dvec3 x0 = transformPoint(o.worldFromObject, transformPoint(worldFromVoxel, {5.5, 6.0, 4.5}));
  for (int axis = 0; axis < 3; ++axis) {
    dvec3 e(0.0);
    e[axis] = 1e-3;
    const double fd = (glm::dot(w, transformPoint(objectFromWorld, x0 + e)) -
                       glm::dot(w, transformPoint(objectFromWorld, x0 - e))) /
                      2e-3;
    EXPECT_NEAR(gWorld[axis], fd, 1e-3);
  }
}

TEST(Kernels, MaxAlphaIsNeverBelowAnyLookupInRange) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  for (int trial = 0; trial < 40; ++trial) {
    std::vector<TransferPoint> pts;
    const int n = 1 + trial % 6;
    for (int i = 0; i < n; ++i)
      pts.push_back({-500.0f + 1000.0f * u(rng), glm::vec3(u(rng)), u(rng) < 0.3f ? 0.0f : u(rng)});
    const TransferFunction tf(pts);
    const TransferTable table(tf, 0.5 + 2.0 * u(rng), 1.0, trial % 2 ? 64 : TransferTable::sizedByFunction);
    for (int r = 0; r < 50; ++r) {
      float lo = -700.0f + 1400.0f * u(rng), hi = -700.0f + 1400.0f * u(rng);
      if (r % 10 == 0) hi = lo;  // degenerate range
      if (lo > hi) std::swap(lo, hi);
      const float m = table.maxAlpha(lo, hi);
      for (int k = 0; k <= 400; ++k) {
        const float v = k == 400 ? hi : lo + (hi - lo) * float(k) / 400.0f;
        ASSERT_LE(table.lookup(v).a, m)
            << "trial " << trial << " range [" << lo << ", " << hi << "] value " << v;
      }
      for (const float v : {lo, hi, std::nextafter(lo, hi), std::nextafter(hi, lo)})
        if (v >= lo && v <= hi) {
          ASSERT_LE(table.lookup(v).a, m);
        }
    }
  }
}

TEST(Kernels, TransferTableCorrectsOpacityForTheStep) {
  const TransferFunction tf({{0.0f, glm::vec3(1.0f), 0.3f}, {100.0f, glm::vec3(1.0f), 0.3f}});
  for (const double step : {0.1, 0.5, 1.0, 2.0, 4.0}) {
    const TransferTable t(tf, step, 2.0);
    EXPECT_NEAR(t.lookup(50.0f).a, 1.0 - std::pow(0.7, step / 2.0), 1e-6) << step;
  }
  const TransferTable t(tf, 1.0, 1.0);
  EXPECT_TRUE(std::isfinite(t.lookup(std::nanf("")).a));
  EXPECT_TRUE(std::isfinite(t.lookup(INFINITY).a));
  EXPECT_TRUE(std::isfinite(t.lookup(-INFINITY).a));
}

TEST(Kernels, ShadingOfZeroOrNonFiniteGradientIsFinite) {
  Scene s;
  s.lights = {Light{}, Light{Light::Type::Directional, dvec3(0, 0, -1), glm::vec3(1.0f), 1.0f}};
  const FrameLights lights = FrameLights::from(s);
  Material m;
  m.shininess = 0.0f;  // pow(0, 0) territory
  const glm::vec3 rgb(0.5f, 0.25f, 1.0f);
  for (const glm::vec3 g : {glm::vec3(0.0f), glm::vec3(1e-30f), glm::vec3(std::nanf(""), 0, 0),
                            glm::vec3(INFINITY, 0, 0), glm::vec3(0, 1, 0), glm::vec3(0, -1, 0)}) {
    const glm::vec3 c = shade(rgb, m, g, glm::vec3(0, -1, 0), lights);
    for (int i = 0; i < 3; ++i) ASSERT_TRUE(std::isfinite(c[i])) << g.x << " " << g.y << " " << g.z;
  }
  // Zero gradient: fully lit diffuse, no specular (documented in kernels/shading.h).
  Material plain;
  const glm::vec3 flat = shade(rgb, plain, glm::vec3(0.0f), glm::vec3(0, -1, 0), lights);
  const glm::vec3 expected = rgb * (plain.ambient + plain.diffuse * 2.0f);
  EXPECT_NEAR(flat.r, expected.r, 1e-6);
  EXPECT_NEAR(flat.b, expected.b, 1e-6);
}

TEST(Kernels, IntersectRangeHoldsExactlyTheSamplesInsideBoxAndClipRegion) {
  Scene s = synth::singleObjectScene(VoxelType::Float32, 20, 16, 16);
  s.objects[0].worldFromObject = rotation({1, 1, 0}, 33.0) * scaling({1.0, 1.7, 0.8});
  s.objects[0].clipPlanes = {{dvec3(1, 0.5, 0), 3.0}, {dvec3(0, 0, -1), 4.0}};
  const double step = 0.37;
  const auto prepared = prepareObjects(s);
  const PreparedObject& o = prepared[0];
  const RayGenerator rg(s.camera, 16, 16);
  const auto inside = [&](const ObjectRay& r, std::int64_t k) {
    const dvec3 p = dvec3(r.origin) + dvec3(r.direction) * sampleT(k, step);
    for (int a = 0; a < 3; ++a)
      if (p[a] < -0.5 - 1e-4 || p[a] > o.dims[a] - 0.5 + 1e-4) return false;
    for (const glm::dvec4& pl : o.voxelClipPlanes)
      if (glm::dot(dvec3(pl), p) > pl.w + 1e-4 * glm::length(dvec3(pl))) return false;
    return true;
  };
  int hits = 0;
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x) {
      const ObjectRay r = intersect(o, rg.ray(x, y), step);
      if (r.empty()) continue;
      ++hits;
      for (std::int64_t k = r.kFirst; k <= r.kLast; ++k)
        ASSERT_TRUE(inside(r, k)) << x << "," << y << " k " << k;
      // The neighbours outside the range are outside (with a margin for round-off at the faces).
      const auto strictlyOutside = [&](std::int64_t k) {
        const dvec3 p = dvec3(r.origin) + dvec3(r.direction) * sampleT(k, step);
        bool out = false;
        for (int a = 0; a < 3; ++a) out = out || p[a] < -0.5 + 1e-3 || p[a] > o.dims[a] - 0.5 - 1e-3;
        for (const glm::dvec4& pl : o.voxelClipPlanes)
          out = out || glm::dot(dvec3(pl), p) > pl.w - 1e-3 * glm::length(dvec3(pl));
        return out;
      };
      ASSERT_TRUE(strictlyOutside(r.kFirst - 1));
      ASSERT_TRUE(strictlyOutside(r.kLast + 1));
      // samplePosition is the same formula in float.
      const glm::vec3 p = samplePosition(r, r.kFirst, step);
      const dvec3 q = dvec3(r.origin) + dvec3(r.direction) * sampleT(r.kFirst, step);
      ASSERT_NEAR(glm::length(dvec3(p) - q), 0.0, 1e-3);
    }
  EXPECT_GT(hits, 20);
}

TEST(Kernels, CompositeOverIsAssociative) {
  // Segments composited separately and then combined equal one front-to-back pass (invariant 2).
  const std::vector<glm::vec4> samples = {{0.1f, 0.05f, 0.0f, 0.2f},
                                          {0.3f, 0.1f, 0.2f, 0.5f},
                                          {0.0f, 0.2f, 0.1f, 0.25f},
                                          {0.4f, 0.4f, 0.4f, 0.6f}};
  glm::vec4 all(0.0f), front(0.0f), back(0.0f);
  for (const auto& s : samples) compositeOver(all, s);
  compositeOver(front, samples[0]);
  compositeOver(front, samples[1]);
  compositeOver(back, samples[2]);
  compositeOver(back, samples[3]);
  compositeOver(front, back);
  for (int c = 0; c < 4; ++c) EXPECT_NEAR(front[c], all[c], 1e-6);
}

namespace {
// What a table entry should hold at value v: the function, opacity corrected for the step.
glm::vec4 correctedEvaluate(const TransferFunction& tf, float v, double ratio) {
  glm::vec4 e = tf.evaluate(v);
  e.a = float(1.0 - std::pow(1.0 - double(e.a), ratio));
  return e;
}
TransferFunction narrowFeature(bool farPoint) {
  // A feature 1 HU wide at 100..101 (the case of the issue: a point far outside the data's range
  // must change nothing, as docs/scene-format.md promises).
  std::vector<TransferPoint> pts = {{-1000.0f, glm::vec3(0.0f), 0.0f},
                                    {100.0f, glm::vec3(1.0f, 0.5f, 0.0f), 0.0f},
                                    {100.5f, glm::vec3(1.0f), 0.9f},
                                    {101.0f, glm::vec3(0.0f, 0.5f, 1.0f), 0.0f},
                                    {1000.0f, glm::vec3(0.0f), 0.0f}};
  if (farPoint) pts.push_back({4000.0f, glm::vec3(1.0f), 0.0f});
  return TransferFunction(pts);
}
}  // namespace

TEST(Kernels, TransferTableIsExactAtBreakpointsOnACommonGrid) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 30; ++trial) {
    // Integer HU or tenths of an SUV: the points people write.
    const float unit = trial % 2 ? 1.0f : 0.1f;
    std::vector<TransferPoint> pts;
    const int n = 2 + trial % 7;
    for (int i = 0; i < n; ++i)
      pts.push_back({unit * float(std::uniform_int_distribution<int>(-3000, 3000)(rng)),
                     glm::vec3(std::uniform_real_distribution<float>(0.0f, 1.0f)(rng)),
                     std::uniform_real_distribution<float>(0.0f, 1.0f)(rng)});
    const TransferFunction tf(pts);
    const TransferTable table(tf, 0.5, 1.0);
    ASSERT_GE(table.size(), TransferTable::minSize);
    ASSERT_LE(table.size(), TransferTable::maxSize);
    for (const TransferPoint& p : tf.points()) {
      const glm::vec4 want = correctedEvaluate(tf, p.value, 0.5);
      const glm::vec4 got = table.lookup(p.value);
      // Float rounding of the table coordinate (up to 2^18 entries: a few thousandths of an
      // entry) times the steepest change between two entries is all that remains.
      for (int c = 0; c < 4; ++c) ASSERT_NEAR(got[c], want[c], 1e-3) << "trial " << trial << " value " << p.value;
    }
  }
}

TEST(Kernels, APointFarOutsideTheDataChangesNoLookup) {
  const TransferFunction near = narrowFeature(false), far = narrowFeature(true);
  const TransferTable a(near, 1.0, 1.0), b(far, 1.0, 1.0);
  double worst = 0.0, worstExact = 0.0;
  for (float v = 98.0f; v <= 103.0f; v += 0.01f) {
    const glm::vec4 x = a.lookup(v), y = b.lookup(v), e = correctedEvaluate(far, v, 1.0);
    for (int c = 0; c < 4; ++c) {
      worst = std::max(worst, double(std::abs(x[c] - y[c])));
      worstExact = std::max(worstExact, double(std::abs(y[c] - e[c])));
    }
  }
  // Both tables put 100, 100.5 and 101 on entries: the lookups differ by float rounding of the
  // entry coordinate only. Against the exact corrected function, the linear interpolation of the
  // corrected opacity between entries (0.5 HU / entries per HU apart) is the only error.
  EXPECT_LT(worst, 1e-3);
  EXPECT_LT(worstExact, 2e-2);
  EXPECT_NEAR(b.lookup(100.5f).a, 0.9f, 1e-4);
}

TEST(Kernels, TransferTableOffGridResolvesTheNarrowestSegment) {
  // Points on no common grid: the narrowest segment still spans at least 8 entries.
  const TransferFunction tf({{-1000.0f, glm::vec3(0.0f), 0.0f},
                             {3.14159f, glm::vec3(1.0f), 0.0f},
                             {3.14159f + 0.7071f, glm::vec3(1.0f), 0.8f},
                             {3.14159f + 1.4142f, glm::vec3(1.0f), 0.0f},
                             {2718.28f, glm::vec3(0.0f), 0.0f}});
  const int n = TransferTable::sizeFor(tf);
  const double span = 2718.28 + 1000.0, narrowest = 0.7071;
  EXPECT_GE(double(n - 1), std::min(8.0 * span / narrowest, double(TransferTable::maxSize - 1)));
  const TransferTable t(tf, 1.0, 1.0);
  EXPECT_EQ(t.size(), n);
  EXPECT_NEAR(t.lookup(3.14159f + 0.7071f).a, 0.8f, 0.8f / 8.0f + 1e-3);
}

TEST(Kernels, TransferTableSizeStaysInBoundsForAnyPoints) {
  // Spans far below and above every candidate grid, duplicate values, one point.
  for (const std::vector<float>& values : std::vector<std::vector<float>>{
           {0.0f, 1e-4f}, {0.0f, 0.3f, 0.3f, 0.9f}, {-1e6f, 1e6f}, {5.0f}, {1.0f, 1.0f}, {0.0f, 1e-3f, 2e6f}}) {
    std::vector<TransferPoint> pts;
    for (const float v : values) pts.push_back({v, glm::vec3(1.0f), 0.5f});
    const TransferFunction tf(pts);
    const int n = TransferTable::sizeFor(tf);
    EXPECT_GE(n, TransferTable::minSize);
    EXPECT_LE(n, TransferTable::maxSize);
    const TransferTable t(tf, 1.0, 1.0);
    EXPECT_NEAR(t.lookup(values.back()).a, 0.5f, 1e-4);
  }
}

// The cell both table lookups take (TransferTable::lookup, PreIntegrationTable::coordinate): a
// table of 5 entries from 10 with spacing 0.5 (scale 2), entries at 10, 10.5, ..., 12.
TEST(Kernels, TableCellClampsToTheTableAndKeepsTheNextEntry) {
  const auto cell = [](float v) { return tableCell(v, 10.0f, 2.0f, 5); };
  EXPECT_EQ(cell(10.0f).index, 0);
  EXPECT_EQ(cell(10.0f).fraction, 0.0f);
  EXPECT_EQ(cell(10.75f).index, 1);
  EXPECT_EQ(cell(10.75f).fraction, 0.5f);
  // Below the first entry, NaN and -inf: entry 0; the last entry and beyond: the last cell at
  // fraction 1, so that index + 1 is always an entry.
  for (const float v : {9.0f, -INFINITY, NAN}) {
    EXPECT_EQ(cell(v).index, 0) << v;
    EXPECT_EQ(cell(v).fraction, 0.0f) << v;
  }
  for (const float v : {12.0f, 13.0f, INFINITY}) {
    EXPECT_EQ(cell(v).index, 3) << v;
    EXPECT_EQ(cell(v).fraction, 1.0f) << v;
  }
}
