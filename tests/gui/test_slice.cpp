// Slices in patient space: geometry in the radiological convention, trilinear values against an
// exactly linear volume, window/level, values in their units, and the view-model's slice state.
#include <gtest/gtest.h>

#include <cmath>

#include "vobj/core/error.h"
#include "vobj/gui/slice.h"
#include "vobj/gui/view_model.h"
#include "vobj/render/phantoms/synthetic.h"

using namespace vobj;
using namespace vobj::gui;

TEST(Slice, GeometryFollowsTheRadiologicalConvention) {
  const dvec3 lo(-50, -20, -10), hi(50, 20, 10), p(3, 4, 5);
  const SliceGeometry axial = sliceGeometry(SliceAxis::Axial, p, lo, hi, 200, 100);
  // 100 mm across 200 pixels, 40 mm down 100 pixels: square pixels of 0.5 mm.
  EXPECT_EQ(axial.right, dvec3(0.5, 0, 0));  // patient's left (+x) to the right: their right on the left
  EXPECT_EQ(axial.down, dvec3(0, 0.5, 0));   // posterior (+y) down: anterior up
  EXPECT_DOUBLE_EQ(axial.worldAt(0, 0).z, 5.0);  // through the point
  EXPECT_NEAR(axial.worldAt(99.5, 49.5).x, 0.0, 1e-12);  // centred on the box
  const SliceGeometry coronal = sliceGeometry(SliceAxis::Coronal, p, lo, hi, 100, 100);
  EXPECT_GT(coronal.right.x, 0.0);
  EXPECT_LT(coronal.down.z, 0.0);  // superior up
  EXPECT_DOUBLE_EQ(coronal.worldAt(7, 9).y, 4.0);
  const SliceGeometry sagittal = sliceGeometry(SliceAxis::Sagittal, p, lo, hi, 100, 100);
  EXPECT_GT(sagittal.right.y, 0.0);  // anterior (-y) on the left
  EXPECT_DOUBLE_EQ(sagittal.worldAt(7, 9).x, 3.0);
  const glm::dvec2 back = axial.pixelOf(axial.worldAt(12.0, 34.0));
  EXPECT_NEAR(back.x, 12.0, 1e-9);
  EXPECT_NEAR(back.y, 34.0, 1e-9);
  EXPECT_THROW(sliceGeometry(SliceAxis::Axial, p, lo, hi, 0, 10), ArgumentError);
}

TEST(Slice, ValuesAreTrilinearThroughTheObjectsTransform) {
  // value = 2 i + 3 j + 5 k + 7 at voxel (i, j, k); 2 mm voxels; the object moved by (10, 0, 0).
  const glm::dvec4 c(2, 3, 5, 7);
  auto src = render::synth::makeSource("ramp", render::synth::makeLinearRamp({8, 8, 8}, dvec3(2.0), c));
  render::VObject o;
  o.source = src;
  o.worldFromObject = translation({10, 0, 0});
  const dmat4 voxelFromWorld = invertAffine(o.worldFromVoxel());
  const auto expected = [&](const dvec3& w) {
    const dvec3 v = transformPoint(voxelFromWorld, w);
    return c.x * v.x + c.y * v.y + c.z * v.z + c.w;
  };
  const dvec3 inside = transformPoint(o.worldFromVoxel(), dvec3(2.25, 3.5, 4.75));
  EXPECT_NEAR(sampleValue(o, inside), expected(inside), 1e-4);
  EXPECT_TRUE(std::isnan(sampleValue(o, transformPoint(o.worldFromVoxel(), dvec3(-1.0, 3, 3)))));
  // Half a voxel beyond the outer centres the outer value holds (the voxel's own extent).
  EXPECT_NEAR(sampleValue(o, transformPoint(o.worldFromVoxel(), dvec3(-0.4, 3, 3))), 3 * 3 + 5 * 3 + 7, 1e-4);
  const auto [lo, hi] = std::pair{transformPoint(o.worldFromVoxel(), dvec3(-0.5)), transformPoint(o.worldFromVoxel(), dvec3(7.5))};
  const SliceGeometry g = sliceGeometry(SliceAxis::Coronal, inside, lo, hi, 40, 40);
  const auto img = sampleSlice(o, g);
  int compared = 0;
  for (int j = 1; j < 40; j += 3)
    for (int i = 1; i < 40; i += 3) {
      const dvec3 w = g.worldAt(i, j);
      const dvec3 v = transformPoint(voxelFromWorld, w);
      // The outer half voxel holds the outer value (not the linear extrapolation): compare inside.
      if (glm::any(glm::lessThan(v, dvec3(0.0))) || glm::any(glm::greaterThan(v, dvec3(7.0)))) continue;
      EXPECT_NEAR(img[std::size_t(j) * 40 + std::size_t(i)], expected(w), 1e-3) << i << "," << j;
      ++compared;
    }
  EXPECT_GT(compared, 100);
}

TEST(Slice, WindowLevelAndUnits) {
  const WindowLevel wl{400.0, 40.0};
  EXPECT_DOUBLE_EQ(wl.grey(-160.0), 0.0);
  EXPECT_DOUBLE_EQ(wl.grey(240.0), 1.0);
  EXPECT_DOUBLE_EQ(wl.grey(40.0), 0.5);
  EXPECT_DOUBLE_EQ(wl.grey(-1000.0), 0.0);
  EXPECT_EQ(ctWindowPresets().front().name, "Soft tissue");
  Volume ct = render::synth::makeSlab({2, 2, 2}, dvec3(1.0), 0.0);
  ct.metadata.modality = "CT";
  EXPECT_EQ(describeValue(ct, -40.2), "-40 HU");
  Volume pet = ct;
  pet.metadata.modality = "PT";
  pet.metadata.valueUnit = "BQML";
  pet.metadata.suvFactor = 0.001;
  EXPECT_EQ(describeValue(pet, 2000.0), "SUV 2.00 (2000 BQML)");
  EXPECT_EQ(describeValue(pet, std::nan("")), "outside");
}

TEST(Slice, ViewModelKeepsWindowLevelUndoableAndTheCursorAsNavigation) {
  ViewModel vm(render::synth::overlappingPair(0.0));
  const auto [lo, hi] = vm.visibleBounds();
  EXPECT_EQ(vm.cursor(), 0.5 * (lo + hi));  // a new scene centres the cursor
  const auto r = vm.revision();
  vm.setCursor({1, 2, 3});
  EXPECT_EQ(vm.cursor(), dvec3(1, 2, 3));
  EXPECT_EQ(vm.revision(), r);  // the 3D image does not change
  EXPECT_FALSE(vm.canUndo());
  const WindowLevel before = vm.windowLevel();
  vm.setWindowLevel({1500, -600});
  vm.setWindowLevel({1400, -550});  // one drag
  vm.endInteraction();
  vm.setOverlayOpacity(0.8);
  vm.undo();
  EXPECT_EQ(vm.overlayOpacity(), 0.5);
  EXPECT_EQ(vm.windowLevel().window, 1400.0);
  vm.undo();
  EXPECT_EQ(vm.windowLevel().window, before.window);
  EXPECT_EQ(vm.windowLevel().level, before.level);
  EXPECT_THROW(vm.setWindowLevel({0.0, 10.0}), ArgumentError);
  EXPECT_THROW(vm.setOverlayOpacity(1.5), ArgumentError);
  EXPECT_THROW(vm.setCursor({std::nan(""), 0, 0}), ArgumentError);
}
