// Which Highway target VOBJ_SIMD selects for the packet kernels. ctest runs this binary once per
// value (tests/render/CMakeLists.txt: test_simd_target.VOBJ_SIMD=avx512, =avx2, =scalar), and
// each run checks the target it asked for against what the CPU has, as Highway itself detects it
// (hwy::SupportedTargets()), then renders with it: on a CPU with AVX-512 the suite thereby proves
// that the AVX-512 kernels, not a fallback, ran in its VOBJ_SIMD=avx512 tests.
#include <gtest/gtest.h>

#include <hwy/targets.h>

#include <cstdlib>
#include <sstream>
#include <string>

#include "brute_force.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/renderers/render_stats.h"
#include "vobj/render/renderers/segmented_renderer.h"

using namespace vobj;
using namespace vobj::render;

namespace {

std::string asked() {
  const char* env = std::getenv("VOBJ_SIMD");
  return env ? env : "";
}

// The targets the build compiled the packet kernels for (CMake's VOBJ_SIMD_TARGETS, comma separated).
bool compiled(const std::string& simd) {
  std::stringstream list(VOBJ_TEST_SIMD_TARGETS);
  for (std::string s; std::getline(list, s, ',');)
    if (s == simd) return true;
  return false;
}

bool cpuHas(std::int64_t target) {
  return (hwy::SupportedTargets() & target) != 0;
}

double counterOf(const RenderStats& st, const std::string& name) {
  for (const auto& [k, v] : st.counters)
    if (k == name) return v;
  ADD_FAILURE() << "no counter " << name;
  return 0.0;
}

// A render with the packet kernels ran them `lanes` lanes wide (0: not at all) and gives the
// scalar kernel's image (tolerance as in test_segmented.cpp: 0 without FMA contraction).
void expectRenderWithLanes(int lanes) {
#ifdef __FMA__
  constexpr float tolerance = 1e-6f;
#else
  constexpr float tolerance = 0.0f;
#endif
  const Scene s = synth::singleObjectScene(VoxelType::Int16, 32, 40, 40);
  SegmentedOptions o;
  SegmentedRenderer packet(o);
  o.simd = false;
  SegmentedRenderer scalar(o);
  RenderStats sp, ss;
  const Image a = packet.render(s, &sp);
  const Image b = scalar.render(s, &ss);
  EXPECT_GT(test::maxAlpha(b), 0.05f) << "the scene shows nothing: the comparison would be vacuous";
  EXPECT_LE(test::maxDiff(a, b), tolerance);
  if (lanes == 0) {
    EXPECT_EQ(counterOf(sp, "packet_brick_passes"), 0.0);
    return;
  }
  EXPECT_GT(counterOf(sp, "packet_brick_passes"), 0.0) << "the packet kernels did not run";
  EXPECT_EQ(counterOf(sp, "packet_lanes"), double(lanes));
  EXPECT_EQ(counterOf(ss, "packet_brick_passes"), 0.0);
}

// Why a test of VOBJ_SIMD=value skips in a run with another value.
std::string notAsked(const std::string& value) {
  return "checks VOBJ_SIMD=" + value + " (ctest runs it as test_simd_target.VOBJ_SIMD=" + value +
         "); VOBJ_SIMD is '" + asked() + "'";
}

}  // namespace

TEST(SimdTarget, Avx512SelectsTheAvx512Target) {
  if (asked() != "avx512") GTEST_SKIP() << notAsked("avx512");
  if (!cpuHas(HWY_AVX3))
    GTEST_SKIP() << "this CPU has no AVX-512 (Highway finds no AVX3 target): VOBJ_SIMD=avx512 runs "
                 << SegmentedRenderer::packetKernelName()
                 << " here, and the AVX-512 kernels are tested only on a CPU that has AVX-512";
  // Highway's AVX-512 target is AVX3 (AVX3_DL, the newer one, lies above what avx512 allows).
  EXPECT_EQ(SegmentedRenderer::packetKernelName(), "avx3-packet");
  // Two vectors of 16 floats.
  EXPECT_EQ(SegmentedRenderer::packetLanesAvailable(), 32);
  expectRenderWithLanes(32);
}

TEST(SimdTarget, Avx512WithoutAvx512FallsBackToTheBestTargetBelow) {
  if (asked() != "avx512") GTEST_SKIP() << notAsked("avx512");
  if (cpuHas(HWY_AVX3)) GTEST_SKIP() << "this CPU has AVX-512: Avx512SelectsTheAvx512Target checks it";
  if (cpuHas(HWY_AVX2) && compiled("avx2")) {
    EXPECT_EQ(SegmentedRenderer::packetKernelName(), "avx2-packet");
    EXPECT_EQ(SegmentedRenderer::packetLanesAvailable(), 16);
    expectRenderWithLanes(16);
  } else if (cpuHas(HWY_SSE4) && compiled("sse4")) {
    EXPECT_EQ(SegmentedRenderer::packetKernelName(), "sse4-packet");
    EXPECT_EQ(SegmentedRenderer::packetLanesAvailable(), 8);
    expectRenderWithLanes(8);
  } else {
    EXPECT_EQ(SegmentedRenderer::packetKernelName(), "scalar");
    expectRenderWithLanes(0);
  }
}

TEST(SimdTarget, Avx2SelectsTheAvx2Target) {
  if (asked() != "avx2") GTEST_SKIP() << notAsked("avx2");
  if (!cpuHas(HWY_AVX2)) GTEST_SKIP() << "this CPU has no AVX2 (Highway finds no AVX2 target)";
  EXPECT_EQ(SegmentedRenderer::packetKernelName(), "avx2-packet");
  EXPECT_EQ(SegmentedRenderer::packetLanesAvailable(), 16);  // two vectors of 8 floats
  expectRenderWithLanes(16);
}

TEST(SimdTarget, ScalarRunsNoPacketKernel) {
  if (asked() != "scalar") GTEST_SKIP() << notAsked("scalar");
  EXPECT_EQ(SegmentedRenderer::packetKernelName(), "scalar");
  EXPECT_EQ(SegmentedRenderer::packetLanesAvailable(), 0);
  EXPECT_FALSE(SegmentedRenderer::packetKernelAvailable());
  expectRenderWithLanes(0);
}
