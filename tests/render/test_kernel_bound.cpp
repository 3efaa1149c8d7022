// measureKernelBound() (`vobj bench bound`): the packet kernel's per-sample work with no
// traversal. Its numbers are only meaningful if every call really shades its working lanes, the
// streaming case visits every brick with its 1024 rays, and the colour stays finite: asserted
// here by counts, never by time.
#include <gtest/gtest.h>

#include "vobj/core/error.h"
#include "vobj/render/kernels/kernel_bound.h"
#include "vobj/render/renderers/segmented_renderer.h"

using namespace vobj;
using namespace vobj::render;

TEST(KernelBound, EveryWorkingLaneShadesAtEveryCall) {
  const int lanes = SegmentedRenderer::packetLanesAvailable();
  if (lanes == 0) GTEST_SKIP() << "no packet kernel on this CPU";
  for (const int work : {lanes, lanes / 2, 1}) {
    SCOPED_TRACE(work);
    KernelBoundCase c;
    c.workLanes = work;
    c.steps = 3000;
    c.runs = 2;
    const KernelBoundResult r = measureKernelBound(c);
    EXPECT_EQ(r.lanes, lanes);
    EXPECT_EQ(r.kernel, SegmentedRenderer::packetKernelName());
    EXPECT_EQ(r.steps, 3000u);
    EXPECT_EQ(r.shadedSamples, 3000u * unsigned(work));
    EXPECT_EQ(r.recordSamples, r.shadedSamples);  // every sample from the records, none gathered
    EXPECT_TRUE(r.finite);
    EXPECT_GT(r.seconds, 0.0);
  }
  KernelBoundCase all;  // workLanes 0: every lane
  all.steps = 500;
  all.runs = 1;
  EXPECT_EQ(measureKernelBound(all).shadedSamples, 500u * unsigned(lanes));
}

TEST(KernelBound, StreamingVisitsEveryBrickWithItsRays) {
  const int lanes = SegmentedRenderer::packetLanesAvailable();
  if (lanes == 0) GTEST_SKIP() << "no packet kernel on this CPU";
  KernelBoundCase c;
  c.streaming = true;
  c.bricksX = 3;
  c.bricksY = 2;
  c.bricksZ = 1;
  c.runs = 1;
  for (const bool prefetch : {true, false}) {
    c.prefetch = prefetch;
    const KernelBoundResult r = measureKernelBound(c);
    // 6 bricks, 1024 rays each, `lanes` at a time, 31 samples per ray: one call per sample.
    const std::uint64_t calls = 6u * (1024u / unsigned(lanes)) * 31u;
    EXPECT_EQ(r.steps, calls);
    EXPECT_EQ(r.shadedSamples, calls * unsigned(lanes));
    EXPECT_EQ(r.recordSamples, r.shadedSamples);  // the last brick's rays stay interior too
    EXPECT_DOUBLE_EQ(r.recordMiB, 6.0 * 32 * 32 * 32 * 8 / (1 << 20));
    EXPECT_TRUE(r.finite);
  }
}

TEST(KernelBound, BadCasesAreArgumentErrors) {
  const int lanes = SegmentedRenderer::packetLanesAvailable();
  if (lanes == 0) GTEST_SKIP() << "no packet kernel on this CPU";
  KernelBoundCase c;
  c.steps = 10;
  c.workLanes = lanes + 1;
  EXPECT_THROW(measureKernelBound(c), ArgumentError);
  c.workLanes = -1;
  EXPECT_THROW(measureKernelBound(c), ArgumentError);
  c.workLanes = 0;
  c.streaming = true;
  c.bricksX = 0;
  EXPECT_THROW(measureKernelBound(c), ArgumentError);
  c.bricksX = 64;
  c.bricksY = 64;
  c.bricksZ = 2;  // 8192 bricks, 2 GiB
  EXPECT_THROW(measureKernelBound(c), ArgumentError);
}
