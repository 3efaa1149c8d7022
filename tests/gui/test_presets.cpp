// Histograms and transfer-function presets of the view-model.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "vobj/core/error.h"
#include "vobj/gui/presets.h"
#include "vobj/render/phantoms/synthetic.h"

using namespace vobj;
using namespace vobj::gui;

TEST(Presets, HistogramCountsPhysicalValuesAndSkipsNonFinite) {
  // 10 voxels: stored 0..9 with slope 2, intercept -5 -> values -5, -3, ..., 13; one NaN.
  Volume v({11, 1, 1}, VoxelType::Float32, dmat4(1.0));
  auto vox = v.voxels<float>();
  for (int i = 0; i < 10; ++i) vox[std::size_t(i)] = float(i);
  vox[10] = std::numeric_limits<float>::quiet_NaN();
  v.rescaleSlope = 2.0;
  v.rescaleIntercept = -5.0;
  const Histogram h = computeHistogram(v, 5);
  EXPECT_EQ(h.lo, -5.0);
  EXPECT_EQ(h.hi, 13.0);
  EXPECT_EQ(h.nonFinite, 1u);
  ASSERT_EQ(h.counts.size(), 5u);
  for (auto c : h.counts) EXPECT_EQ(c, 2u);  // bins of width 3.6 hold two values each
  EXPECT_DOUBLE_EQ(h.percentile(0.5), -5.0 + 3 * 3.6);  // 5 of 10 values lie in the first 3 bins
  const auto logs = h.logScaled();
  for (double l : logs) EXPECT_DOUBLE_EQ(l, 1.0);
  EXPECT_THROW(computeHistogram(v, 0), ArgumentError);
}

TEST(Presets, HistogramOfASourceIsComputedOnce) {
  const auto src = render::synth::makeSource("s", render::synth::makeSlab({4, 4, 4}, dvec3(1.0), 3.0));
  const auto builds = src->derivedBuildCount();
  const Histogram& a = histogramOf(*src);
  const Histogram& b = histogramOf(*src);
  EXPECT_EQ(&a, &b);
  EXPECT_EQ(src->derivedBuildCount(), builds + 1);
  EXPECT_EQ(a.counts.back() + a.counts.front(), 64u);  // one value: everything in one bin
}

TEST(Presets, CtPresetsAreInHounsfieldUnits) {
  const Histogram none;
  // Bone is opaque above 300 HU and transparent in soft tissue and air.
  const auto bone = makePreset("CT bone", none);
  EXPECT_EQ(bone.evaluate(40.0f).a, 0.0f);
  EXPECT_GT(bone.evaluate(700.0f).a, 0.3f);
  // Lung shows parenchyma (-900..-400 HU), not soft tissue.
  const auto lung = makePreset("CT lung", none);
  EXPECT_GT(lung.evaluate(-700.0f).a, 0.0f);
  EXPECT_EQ(lung.evaluate(40.0f).a, 0.0f);
  // Vessels: contrast blood (250 HU) visible and red, soft tissue not.
  const auto vessels = makePreset("CT vessels", none);
  EXPECT_GT(vessels.evaluate(250.0f).a, 0.1f);
  EXPECT_GT(vessels.evaluate(250.0f).r, vessels.evaluate(250.0f).b);
  EXPECT_EQ(vessels.evaluate(40.0f).a, 0.0f);
  const auto soft = makePreset("CT soft tissue", none);
  EXPECT_GT(soft.evaluate(40.0f).a, 0.0f);
  EXPECT_EQ(soft.evaluate(-500.0f).a, 0.0f);
  EXPECT_THROW(makePreset("CT unicorn", none), ArgumentError);
}

TEST(Presets, CtFusionContextLetsThePetShowThrough) {
  const Histogram none;
  const auto fusion = makePreset("CT fusion", none);
  // Soft tissue (40 HU) at 0.002 per mm: 200 mm of body transmit 0.998^200 = 67 %.
  const double transmitted = std::pow(1.0 - double(fusion.evaluate(40.0f).a), 200.0);
  EXPECT_NEAR(transmitted, 0.67, 0.01);
  EXPECT_EQ(fusion.evaluate(-800.0f).a, 0.0f);  // lung and air
  EXPECT_GT(fusion.evaluate(700.0f).a, 0.3f);    // bone
}

TEST(Presets, PetPresetsAreInSuvAndFollowTheSuvFactor) {
  const Histogram none;
  const auto suv = makePreset("PET hot iron", none);
  EXPECT_EQ(suv.evaluate(0.4f).a, 0.0f);  // background
  EXPECT_GT(suv.evaluate(8.0f).a, suv.evaluate(2.0f).a);
  // Values in Bq/ml with SUV = value * 0.001: the same colours at 1000 times the values.
  const auto bq = makePreset("PET hot iron", none, 0.001);
  EXPECT_EQ(bq.evaluate(8000.0f), suv.evaluate(8.0f));
  EXPECT_EQ(makePreset("PET rainbow", none, 0.5).evaluate(8.0f), makePreset("PET rainbow", none).evaluate(4.0f));
  EXPECT_THROW(makePreset("PET hot iron", none, 0.0), ArgumentError);
}

TEST(Presets, RelativePresetsSpanTheHistogram) {
  // Values uniform over 0..999: the MR preset starts above the 1st and ends at the 99th percentile.
  Volume v({1000, 1, 1}, VoxelType::Float32, dmat4(1.0));
  for (int i = 0; i < 1000; ++i) v.voxels<float>()[std::size_t(i)] = float(i);
  const Histogram h = computeHistogram(v, 1000);
  const auto mr = makePreset("MR", h);
  EXPECT_NEAR(mr.points().back().value, h.percentile(0.99), 1e-3);
  EXPECT_GT(mr.points().front().value, h.percentile(0.01));
  EXPECT_EQ(mr.evaluate(0.0f).a, 0.0f);
  EXPECT_GT(mr.evaluate(999.0f).a, 0.3f);
}

TEST(Presets, ModalityChoosesTheDefault) {
  EXPECT_EQ(presetsFor("CT").front().name, "CT bone");
  EXPECT_EQ(presetsFor("pt").front().name, "PET hot iron");
  EXPECT_EQ(presetsFor("MR").front().name, "MR");
  EXPECT_EQ(presetsFor("US").front().name, "Ramp");
  Volume pet = render::synth::makeSlab({2, 2, 2}, dvec3(1.0), 5000.0);
  pet.metadata.modality = "PT";
  pet.metadata.suvFactor = 0.001;
  const Histogram h = computeHistogram(pet);
  EXPECT_EQ(defaultTransfer(pet, h).evaluate(5000.0f), makePreset("PET hot iron", h).evaluate(5.0f));
}
