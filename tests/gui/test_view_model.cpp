#include <gtest/gtest.h>

#include <memory>

#include "vobj/core/error.h"
#include "vobj/gui/view_model.h"

using namespace vobj;
using namespace vobj::gui;

namespace {
render::Scene twoBoxes() {
  // Two 10x10x10 grids of 2 mm voxels: box 0 spans [-1, 19] mm, box 1 the same moved by +100 mm in x.
  auto vol = std::make_shared<Volume>(glm::ivec3(10), VoxelType::UInt8, scaling(dvec3(2.0)));
  auto src = std::make_shared<render::DataSource>("s", vol);
  render::Scene s;
  s.sources.push_back(src);
  for (int i = 0; i < 2; ++i) {
    render::VObject o;
    o.id = "box" + std::to_string(i);
    o.source = src;
    o.worldFromObject = translation(dvec3(100.0 * i, 0.0, 0.0));
    s.objects.push_back(o);
  }
  s.camera.position = {9.0, -300.0, 9.0};
  s.camera.target = {9.0, 9.0, 9.0};
  return s;
}
}  // namespace

TEST(ViewModel, VisibilityEditsUndoAndRedo) {
  ViewModel vm(twoBoxes());
  int notified = 0;
  vm.onChanged([&] { ++notified; });
  const auto r0 = vm.revision();
  vm.setVisible(1, false);
  EXPECT_FALSE(vm.scene().objects[1].visible);
  EXPECT_TRUE(vm.canUndo());
  EXPECT_EQ(vm.undoText(), "Hide box1");
  vm.undo();
  EXPECT_TRUE(vm.scene().objects[1].visible);
  EXPECT_TRUE(vm.canRedo());
  vm.redo();
  EXPECT_FALSE(vm.scene().objects[1].visible);
  EXPECT_EQ(notified, 3);
  EXPECT_GT(vm.revision(), r0);
  vm.setVisible(1, false);  // no change: nothing recorded
  vm.undo();
  EXPECT_FALSE(vm.canUndo());
  EXPECT_THROW(vm.setVisible(2, true), ArgumentError);
}

TEST(ViewModel, NewEditClearsRedo) {
  ViewModel vm(twoBoxes());
  vm.translateObject(0, {5.0, 0.0, 0.0});
  vm.undo();
  EXPECT_TRUE(vm.canRedo());
  vm.setVisible(0, false);
  EXPECT_FALSE(vm.canRedo());
}

TEST(ViewModel, TranslateComposesInWorldAndRefusesSingularTransforms) {
  ViewModel vm(twoBoxes());
  vm.translateObject(1, {0.0, 0.0, -7.0});
  const dvec3 origin = transformPoint(vm.scene().objects[1].worldFromObject, dvec3(0.0));
  EXPECT_DOUBLE_EQ(origin.x, 100.0);
  EXPECT_DOUBLE_EQ(origin.z, -7.0);
  EXPECT_THROW(vm.setWorldFromObject(0, scaling({1.0, 0.0, 1.0})), GeometryError);
  EXPECT_EQ(vm.undoText(), "Move box1");
}

TEST(ViewModel, OrbitKeepsDistanceToTargetAndNeverFlipsOverThePole) {
  ViewModel vm(twoBoxes());
  const auto& c = vm.scene().camera;
  const double d0 = glm::length(c.position - c.target);
  vm.orbit(90.0, 0.0);
  EXPECT_NEAR(glm::length(c.position - c.target), d0, 1e-9);
  // Yaw 90 degrees about +z from -y: the camera now looks from +x or -x, at the target's height.
  EXPECT_NEAR(std::abs(c.position.x - c.target.x), d0, 1e-9);
  EXPECT_NEAR(c.position.z, c.target.z, 1e-9);
  for (int i = 0; i < 20; ++i) vm.orbit(0.0, 10.0);  // 200 degrees of pitch requested
  const dvec3 dir = glm::normalize(c.position - c.target);
  EXPECT_LT(std::abs(glm::dot(dir, glm::normalize(c.up))), 0.996);
  EXPECT_NEAR(glm::length(c.position - c.target), d0, 1e-9);
}

TEST(ViewModel, FitFramesVisibleBounds) {
  ViewModel vm(twoBoxes());
  auto [lo, hi] = vm.visibleBounds();
  EXPECT_DOUBLE_EQ(lo.x, -1.0);
  EXPECT_DOUBLE_EQ(hi.x, 119.0);
  EXPECT_DOUBLE_EQ(hi.z, 19.0);
  vm.setVisible(1, false);
  std::tie(lo, hi) = vm.visibleBounds();
  EXPECT_DOUBLE_EQ(hi.x, 19.0);
  vm.fitCamera();
  const auto& c = vm.scene().camera;
  EXPECT_NEAR(c.target.x, 9.0, 1e-12);
  // Bounding sphere radius sqrt(3)*10 fills the vertical field of view.
  const double radius = std::sqrt(3.0) * 10.0;
  EXPECT_NEAR(glm::length(c.position - c.target), radius / std::sin(glm::radians(c.fovDegrees) / 2), 1e-9);
}

TEST(ViewModel, ZoomAndStepValidation) {
  ViewModel vm(twoBoxes());
  const auto& c = vm.scene().camera;
  const double d0 = glm::length(c.position - c.target);
  vm.zoom(2.0);
  EXPECT_NEAR(glm::length(c.position - c.target), d0 / 2.0, 1e-9);
  EXPECT_THROW(vm.zoom(0.0), ArgumentError);
  EXPECT_THROW(vm.setStep(-1.0), ArgumentError);
  vm.setStep(0.25);
  EXPECT_DOUBLE_EQ(vm.scene().render.stepMm, 0.25);
}
