// The view-model's document: every edit undoable and redoable, dirty tracking, drags merged into
// one undo step, and save/load through the scene file format reproducing the document.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>

#include "vobj/core/error.h"
#include "vobj/gui/presets.h"
#include "vobj/gui/view_model.h"
#include "vobj/render/phantoms/synthetic.h"

using namespace vobj;
using namespace vobj::gui;
using render::TransferPoint;

namespace {
namespace fs = std::filesystem;

render::synth::PhantomSpec phantom(const std::string& generator, int n) {
  render::synth::PhantomSpec p;
  p.generator = generator;
  p.dims = glm::ivec3(n, n, n);
  p.spacing = dvec3(2.0);
  return p;
}

// A document a scene file can hold: a labelled torso CT and a ball, both phantom sources.
ViewModel phantomDocument() {
  render::Scene s;
  std::vector<render::SourceSpec> specs;
  {
    render::SourceSpec spec;
    spec.id = "torso";
    spec.phantom = phantom("torso_ct", 24);
    spec.labelPhantom = phantom("torso_labels", 24);
    s.sources.push_back(render::synth::makeSource("torso", render::synth::makePhantom(*spec.phantom),
                                                  render::synth::makePhantom(*spec.labelPhantom)));
    specs.push_back(spec);
  }
  {
    render::SourceSpec spec;
    spec.id = "ball";
    spec.phantom = phantom("ball", 16);
    s.sources.push_back(render::synth::makeSource("ball", render::synth::makePhantom(*spec.phantom)));
    specs.push_back(spec);
  }
  render::VObject ct;
  ct.id = "ct";
  ct.source = s.sources[0];
  ct.transfer = render::synth::ctTransfer();
  s.objects.push_back(ct);
  render::VObject ball;
  ball.id = "ball";
  ball.source = s.sources[1];
  ball.transfer = render::synth::rampTransfer(50.0f, 150.0f, {0, 0, 1}, 0.4f);
  ball.worldFromObject = translation({40.0, 0.0, 0.0});
  s.objects.push_back(ball);
  s.camera = render::synth::framingCamera(dvec3(0.0), 80.0);
  return ViewModel(std::move(s), specs);
}

fs::path tempFolder(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("vobj_gui_vm_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

void expectSameTransfer(const render::TransferFunction& a, const render::TransferFunction& b) {
  ASSERT_EQ(a.points().size(), b.points().size());
  for (std::size_t i = 0; i < a.points().size(); ++i) {
    EXPECT_EQ(a.points()[i].value, b.points()[i].value);
    EXPECT_EQ(a.points()[i].rgb, b.points()[i].rgb);
    EXPECT_EQ(a.points()[i].alpha, b.points()[i].alpha);
  }
}
void expectSameMaterial(const render::Material& a, const render::Material& b) {
  EXPECT_EQ(a.ambient, b.ambient);
  EXPECT_EQ(a.diffuse, b.diffuse);
  EXPECT_EQ(a.specular, b.specular);
  EXPECT_EQ(a.shininess, b.shininess);
  EXPECT_EQ(a.emissive, b.emissive);
}
// Everything a scene file stores of the document.
void expectSameDocument(const ViewModel& a, const ViewModel& b) {
  ASSERT_EQ(a.objectCount(), b.objectCount());
  for (int i = 0; i < a.objectCount(); ++i) {
    SCOPED_TRACE(a.object(i).id);
    const auto &x = a.object(i), &y = b.object(i);
    EXPECT_EQ(x.id, y.id);
    EXPECT_EQ(x.source->id(), y.source->id());
    EXPECT_EQ(x.visible, y.visible);
    EXPECT_EQ(x.shading, y.shading);
    EXPECT_EQ(x.compositing, y.compositing);
    EXPECT_EQ(x.worldFromObject, y.worldFromObject);
    expectSameTransfer(x.transfer, y.transfer);
    expectSameMaterial(x.material, y.material);
    ASSERT_EQ(x.regions.size(), y.regions.size());
    for (std::size_t r = 0; r < x.regions.size(); ++r) {
      EXPECT_EQ(x.regions[r].label, y.regions[r].label);
      expectSameTransfer(x.regions[r].transfer, y.regions[r].transfer);
      expectSameMaterial(x.regions[r].material, y.regions[r].material);
    }
    ASSERT_EQ(x.clipPlanes.size(), y.clipPlanes.size());
    for (std::size_t c = 0; c < x.clipPlanes.size(); ++c) {
      EXPECT_EQ(x.clipPlanes[c].normal, y.clipPlanes[c].normal);
      EXPECT_EQ(x.clipPlanes[c].offset, y.clipPlanes[c].offset);
    }
  }
  // Objects sharing a source in one document share it in the other.
  for (int i = 0; i < a.objectCount(); ++i)
    for (int j = 0; j < a.objectCount(); ++j)
      EXPECT_EQ(a.object(i).source == a.object(j).source, b.object(i).source == b.object(j).source);
  EXPECT_EQ(a.scene().render.stepMm, b.scene().render.stepMm);
  EXPECT_EQ(a.scene().render.opacityUnitMm, b.scene().render.opacityUnitMm);
  EXPECT_EQ(a.scene().render.earlyTermination, b.scene().render.earlyTermination);
  EXPECT_EQ(a.scene().background, b.scene().background);
  EXPECT_EQ(a.scene().camera.position, b.scene().camera.position);
  EXPECT_EQ(a.scene().camera.target, b.scene().camera.target);
  ASSERT_EQ(a.bookmarks().size(), b.bookmarks().size());
  for (std::size_t i = 0; i < a.bookmarks().size(); ++i) {
    EXPECT_EQ(a.bookmarks()[i].name, b.bookmarks()[i].name);
    EXPECT_EQ(a.bookmarks()[i].camera.position, b.bookmarks()[i].camera.position);
    EXPECT_EQ(a.bookmarks()[i].camera.target, b.bookmarks()[i].camera.target);
  }
  EXPECT_EQ(a.windowLevel().window, b.windowLevel().window);
  EXPECT_EQ(a.windowLevel().level, b.windowLevel().level);
  EXPECT_EQ(a.overlayOpacity(), b.overlayOpacity());
}

// Applies `edit`, checks `after` holds, undoes (checks `before` holds and the document is as it
// was), redoes (checks `after` again).
void roundTrip(ViewModel& vm, const std::function<void()>& edit, const std::function<void()>& before,
               const std::function<void()>& after) {
  before();
  edit();
  EXPECT_TRUE(vm.dirty());
  after();
  vm.undo();
  before();
  vm.redo();
  after();
}
}  // namespace

TEST(ViewModelEdits, AddVolumeGetsUniqueIdsAndTheModalityPreset) {
  ViewModel vm = phantomDocument();
  auto vol = std::make_shared<Volume>(render::synth::makeSlab({4, 4, 4}, dvec3(1.0), 100.0));
  vol->metadata.modality = "CT";
  render::SourceSpec spec;
  spec.id = "ball";  // taken by a source and an object: both get a new id
  spec.path = "slab.nii";
  spec.resolved = "slab.nii";
  roundTrip(
      vm, [&] { EXPECT_EQ(vm.addVolume(vol, spec), 2); },
      [&] {
        EXPECT_EQ(vm.objectCount(), 2);
        EXPECT_EQ(vm.scene().sources.size(), 2u);
      },
      [&] {
        ASSERT_EQ(vm.objectCount(), 3);
        EXPECT_EQ(vm.object(2).id, "ball-2");
        EXPECT_EQ(vm.object(2).source->id(), "ball-2");
        EXPECT_EQ(vm.sourceSpecs().back().id, "ball-2");
        EXPECT_TRUE(vm.sourceSpecs().back().resolved.is_absolute());
        EXPECT_EQ(vm.selected(), 2);
        // A CT without a chosen function gets the first CT preset (in HU: bone).
        expectSameTransfer(vm.object(2).transfer, makePreset("CT bone", histogramOf(*vm.object(2).source)));
      });
  EXPECT_THROW(vm.addVolume(nullptr, spec), ArgumentError);
}

// Opening a study into an empty viewer shows it: the first volume is framed in its own Add step,
// so one Undo leaves the empty document with its camera as it was.
TEST(ViewModelEdits, TheFirstVolumeIsFramedInItsAddStep) {
  ViewModel vm;
  const render::Camera before = vm.scene().camera;
  Volume v = render::synth::makeSlab({10, 10, 10}, dvec3(2.0), 100.0);
  v.setWorldFromVoxel(translation({300.0, -200.0, 50.0}) * scaling(dvec3(2.0)));
  render::SourceSpec spec;
  spec.id = "far";
  spec.path = "far.nii";
  vm.addVolume(std::make_shared<Volume>(v), spec);
  EXPECT_EQ(vm.undoText(), "Add far");
  const auto [lo, hi] = vm.visibleBounds();
  EXPECT_NEAR(glm::length(vm.scene().camera.target - 0.5 * (lo + hi)), 0.0, 1e-9);
  const dvec3 dir = glm::normalize(vm.scene().camera.target - vm.scene().camera.position);
  EXPECT_NEAR(glm::length(dir - glm::normalize(before.target - before.position)), 0.0, 1e-12);  // same direction
  // A second volume does not move the camera.
  const render::Camera framed = vm.scene().camera;
  spec.id = "near";
  vm.addVolume(std::make_shared<Volume>(render::synth::makeSlab({4, 4, 4}, dvec3(1.0), 7.0)), spec);
  EXPECT_EQ(vm.scene().camera.position, framed.position);
  vm.undo();
  vm.undo();
  EXPECT_EQ(vm.objectCount(), 0);
  EXPECT_EQ(vm.scene().camera.position, before.position);
  EXPECT_FALSE(vm.canUndo());
}

TEST(ViewModelEdits, DuplicateSharesTheSourceAndRemoveKeepsItWhileUsed) {
  ViewModel vm = phantomDocument();
  const auto* source = vm.object(1).source.get();
  roundTrip(
      vm, [&] { EXPECT_EQ(vm.duplicateObject(1), 2); }, [&] { EXPECT_EQ(vm.objectCount(), 2); },
      [&] {
        ASSERT_EQ(vm.objectCount(), 3);
        EXPECT_EQ(vm.object(2).id, "ball-2");
        EXPECT_EQ(vm.object(2).source.get(), source);  // no voxel copied
        EXPECT_EQ(vm.scene().sources.size(), 2u);
        EXPECT_EQ(vm.selected(), 2);
      });
  // Removing one user of the ball keeps the source; removing the other removes it; undo restores.
  vm.removeObject(1);
  EXPECT_EQ(vm.scene().sources.size(), 2u);
  EXPECT_EQ(vm.object(1).id, "ball-2");
  roundTrip(
      vm, [&] { vm.removeObject(1); },
      [&] {
        ASSERT_EQ(vm.objectCount(), 2);
        EXPECT_EQ(vm.object(1).source.get(), source);
        EXPECT_EQ(vm.scene().sources.size(), 2u);
        EXPECT_EQ(vm.sourceSpecs().size(), 2u);
      },
      [&] {
        EXPECT_EQ(vm.objectCount(), 1);
        ASSERT_EQ(vm.scene().sources.size(), 1u);
        EXPECT_EQ(vm.sourceSpecs().size(), 1u);
        EXPECT_EQ(vm.sourceSpecs()[0].id, "torso");
      });
  EXPECT_THROW(vm.removeObject(5), ArgumentError);
}

TEST(ViewModelEdits, RenameRefusesEmptyAndTakenNames) {
  ViewModel vm = phantomDocument();
  roundTrip(
      vm, [&] { vm.renameObject(0, "chest"); }, [&] { EXPECT_EQ(vm.object(0).id, "ct"); },
      [&] {
        EXPECT_EQ(vm.object(0).id, "chest");
        EXPECT_EQ(vm.indexOf("chest"), 0);
      });
  EXPECT_THROW(vm.renameObject(0, "ball"), ArgumentError);
  EXPECT_THROW(vm.renameObject(0, ""), ArgumentError);
  EXPECT_EQ(vm.object(0).id, "chest");
  EXPECT_EQ(vm.undoText(), "Rename ct to chest");
}

TEST(ViewModelEdits, ReorderChangesTheCompositingOrderAndFollowsTheSelection) {
  ViewModel vm = phantomDocument();
  vm.select(0);
  roundTrip(
      vm, [&] { vm.moveObject(0, 1); },
      [&] {
        EXPECT_EQ(vm.object(0).id, "ct");
        EXPECT_EQ(vm.selected(), 0);
      },
      [&] {
        EXPECT_EQ(vm.object(0).id, "ball");
        EXPECT_EQ(vm.object(1).id, "ct");
        EXPECT_EQ(vm.selected(), 1);
      });
}

TEST(ViewModelEdits, VisibilityAndShading) {
  ViewModel vm = phantomDocument();
  roundTrip(
      vm, [&] { vm.setShading(1, false); }, [&] { EXPECT_TRUE(vm.object(1).shading); },
      [&] { EXPECT_FALSE(vm.object(1).shading); });
  roundTrip(
      vm, [&] { vm.setVisible(0, false); }, [&] { EXPECT_TRUE(vm.object(0).visible); },
      [&] { EXPECT_FALSE(vm.object(0).visible); });
}

TEST(ViewModelEdits, CompositingMode) {
  ViewModel vm = phantomDocument();
  roundTrip(
      vm, [&] { vm.setCompositing(1, render::Compositing::Mip); },
      [&] { EXPECT_EQ(vm.object(1).compositing, render::Compositing::Dvr); },
      [&] { EXPECT_EQ(vm.object(1).compositing, render::Compositing::Mip); });
  EXPECT_EQ(vm.undoText(), "MIP for ball");
}

TEST(ViewModelEdits, TransferPointsAddMoveRemove) {
  ViewModel vm = phantomDocument();
  const auto before = vm.transfer(1).points();  // ramp: (50, a 0), (150, a 0.4)
  ASSERT_EQ(before.size(), 2u);
  int added = -1;
  roundTrip(
      vm, [&] { added = vm.addTransferPoint(1, kObjectTransfer, {100.0f, {1, 0, 0}, 0.9f}); },
      [&] { EXPECT_EQ(vm.transfer(1).points().size(), 2u); },
      [&] {
        ASSERT_EQ(vm.transfer(1).points().size(), 3u);
        EXPECT_EQ(added, 1);
        EXPECT_EQ(vm.transfer(1).evaluate(100.0f), glm::vec4(1, 0, 0, 0.9f));
      });
  // Dragging the new point past the last one: it moves to the end, and the whole drag is one step.
  int at = vm.setTransferPoint(1, kObjectTransfer, 1, {120.0f, {1, 0, 0}, 0.9f});
  EXPECT_EQ(at, 1);
  at = vm.setTransferPoint(1, kObjectTransfer, at, {170.0f, {1, 0, 0}, 0.9f});
  EXPECT_EQ(at, 2);
  at = vm.setTransferPoint(1, kObjectTransfer, at, {180.0f, {0, 1, 0}, 0.7f});
  EXPECT_EQ(at, 2);
  EXPECT_EQ(vm.transfer(1).points()[2].value, 180.0f);
  vm.endInteraction();
  vm.undo();  // the whole drag at once
  EXPECT_EQ(vm.transfer(1).points()[1].value, 100.0f);
  vm.redo();
  roundTrip(
      vm, [&] { vm.removeTransferPoint(1, kObjectTransfer, 2); },
      [&] { EXPECT_EQ(vm.transfer(1).points().size(), 3u); },
      [&] {
        ASSERT_EQ(vm.transfer(1).points().size(), 2u);
        EXPECT_EQ(vm.transfer(1).points()[1].value, 150.0f);
      });
  EXPECT_THROW(vm.setTransferPoint(1, kObjectTransfer, 7, {}), ArgumentError);
  EXPECT_THROW(vm.addTransferPoint(1, kObjectTransfer, {0.0f, {1, 1, 1}, 1.5f}), ArgumentError);
  EXPECT_EQ(vm.transfer(1).points().size(), 2u);  // a refused edit changes nothing
  roundTrip(
      vm, [&] { vm.setTransfer(1, kObjectTransfer, render::synth::constantTransfer({1, 1, 1}, 0.1f)); },
      [&] { EXPECT_EQ(vm.transfer(1).points().size(), 2u); },
      [&] { EXPECT_EQ(vm.transfer(1).evaluate(-1e6f), glm::vec4(1, 1, 1, 0.1f)); });
}

TEST(ViewModelEdits, RegionsHaveTheirOwnTransferAndMaterial) {
  ViewModel vm = phantomDocument();
  EXPECT_THROW(vm.addRegion(1, 3), ArgumentError);  // the ball has no labels
  int r = -1;
  roundTrip(
      vm, [&] { r = vm.addRegion(0, 3); }, [&] { EXPECT_TRUE(vm.object(0).regions.empty()); },
      [&] {
        ASSERT_EQ(vm.object(0).regions.size(), 1u);
        EXPECT_EQ(vm.object(0).regions[0].label, 3);
        expectSameTransfer(vm.object(0).regions[0].transfer, vm.object(0).transfer);  // starts as the object's
      });
  EXPECT_EQ(r, 0);
  EXPECT_THROW(vm.addRegion(0, 3), ArgumentError);  // one region per label
  roundTrip(
      vm, [&] { vm.addTransferPoint(0, 0, {-500.0f, {0, 1, 0}, 0.5f}); },
      [&] { EXPECT_EQ(vm.transfer(0, 0).points().size(), vm.transfer(0).points().size()); },
      [&] {
        EXPECT_EQ(vm.transfer(0, 0).points().size(), vm.transfer(0).points().size() + 1);
      });
  render::Material m;
  m.specular = 0.9f;
  m.emissive = {0.1f, 0.0f, 0.0f};
  roundTrip(
      vm, [&] { vm.setMaterial(0, 0, m); }, [&] { EXPECT_EQ(vm.object(0).regions[0].material.specular, 0.2f); },
      [&] {
        expectSameMaterial(vm.object(0).regions[0].material, m);
        EXPECT_EQ(vm.object(0).material.specular, 0.2f);  // the object's own is untouched
      });
  roundTrip(
      vm, [&] { vm.setMaterial(0, kObjectTransfer, m); }, [&] { EXPECT_EQ(vm.object(0).material.specular, 0.2f); },
      [&] { EXPECT_EQ(vm.object(0).material.specular, 0.9f); });
  m.diffuse = -1.0f;
  EXPECT_THROW(vm.setMaterial(0, 0, m), ArgumentError);
  EXPECT_THROW(vm.setMaterial(0, 4, {}), ArgumentError);
  roundTrip(
      vm, [&] { vm.removeRegion(0, 0); }, [&] { EXPECT_EQ(vm.object(0).regions.size(), 1u); },
      [&] { EXPECT_TRUE(vm.object(0).regions.empty()); });
}

TEST(ViewModelEdits, ClipPlanesAddMoveFlipRemove) {
  ViewModel vm = phantomDocument();
  int p = -1;
  roundTrip(
      vm, [&] { p = vm.addClipPlane(0, {{0, 0, 1}, 5.0}); }, [&] { EXPECT_TRUE(vm.object(0).clipPlanes.empty()); },
      [&] { ASSERT_EQ(vm.object(0).clipPlanes.size(), 1u); });
  EXPECT_EQ(p, 0);
  // A drag of the plane: one undo step.
  for (double z = 6.0; z <= 10.0; z += 1.0) vm.setClipPlane(0, 0, {{0, 0, 1}, z});
  vm.endInteraction();
  EXPECT_EQ(vm.object(0).clipPlanes[0].offset, 10.0);
  vm.undo();
  EXPECT_EQ(vm.object(0).clipPlanes[0].offset, 5.0);
  vm.redo();
  roundTrip(
      vm, [&] { vm.flipClipPlane(0, 0); }, [&] { EXPECT_EQ(vm.object(0).clipPlanes[0].normal, dvec3(0, 0, 1)); },
      [&] {
        // The kept half-space {n.x <= d} becomes {-n.x <= -d}: the other side of the same plane.
        EXPECT_EQ(vm.object(0).clipPlanes[0].normal, dvec3(0, 0, -1));
        EXPECT_EQ(vm.object(0).clipPlanes[0].offset, -10.0);
      });
  EXPECT_THROW(vm.setClipPlane(0, 0, {{0, 0, 0}, 1.0}), ArgumentError);  // render::check's rule
  EXPECT_THROW(vm.setClipPlane(0, 3, {}), ArgumentError);
  roundTrip(
      vm, [&] { vm.removeClipPlane(0, 0); }, [&] { EXPECT_EQ(vm.object(0).clipPlanes.size(), 1u); },
      [&] { EXPECT_TRUE(vm.object(0).clipPlanes.empty()); });
}

TEST(ViewModelEdits, TransformDragsMergeAndSingularTransformsAreRefused) {
  ViewModel vm = phantomDocument();
  for (int i = 0; i < 5; ++i) vm.translateObject(0, {1.0, 0.0, 0.0});
  vm.endInteraction();
  vm.translateObject(0, {0.0, 2.0, 0.0});  // a second drag
  EXPECT_EQ(transformPoint(vm.object(0).worldFromObject, dvec3(0.0)), dvec3(5.0, 2.0, 0.0));
  vm.undo();
  EXPECT_EQ(transformPoint(vm.object(0).worldFromObject, dvec3(0.0)), dvec3(5.0, 0.0, 0.0));
  vm.undo();
  EXPECT_EQ(transformPoint(vm.object(0).worldFromObject, dvec3(0.0)), dvec3(0.0));
  EXPECT_FALSE(vm.canUndo());
  EXPECT_THROW(vm.setWorldFromObject(0, scaling({1.0, 0.0, 1.0})), GeometryError);
  EXPECT_FALSE(vm.canUndo());
}

TEST(ViewModelEdits, CompositingSettingsAndBackground) {
  ViewModel vm = phantomDocument();
  render::RenderSettings s = vm.scene().render;
  s.stepMm = 0.25;
  s.opacityUnitMm = 2.0;
  s.earlyTermination = 0.9f;
  s.width = 7;  // the view's size is not a document setting
  roundTrip(
      vm, [&] { vm.setRenderSettings(s); }, [&] { EXPECT_EQ(vm.scene().render.stepMm, 0.5); },
      [&] {
        EXPECT_EQ(vm.scene().render.stepMm, 0.25);
        EXPECT_EQ(vm.scene().render.opacityUnitMm, 2.0);
        EXPECT_EQ(vm.scene().render.earlyTermination, 0.9f);
        EXPECT_NE(vm.scene().render.width, 7);
      });
  s.opacityUnitMm = -1.0;
  EXPECT_THROW(vm.setRenderSettings(s), ArgumentError);
  roundTrip(
      vm, [&] { vm.setBackground({1, 1, 1, 1}); }, [&] { EXPECT_EQ(vm.scene().background, glm::vec4(0, 0, 0, 1)); },
      [&] { EXPECT_EQ(vm.scene().background, glm::vec4(1, 1, 1, 1)); });
  EXPECT_THROW(vm.setBackground({2, 0, 0, 1}), ArgumentError);
}

TEST(ViewModelEdits, CameraBookmarksAndCameraMovesAreEdits) {
  ViewModel vm = phantomDocument();
  const render::Camera front = vm.scene().camera;
  roundTrip(
      vm, [&] { EXPECT_EQ(vm.addBookmark("front"), 0); }, [&] { EXPECT_TRUE(vm.bookmarks().empty()); },
      [&] {
        ASSERT_EQ(vm.bookmarks().size(), 1u);
        EXPECT_EQ(vm.bookmarks()[0].camera.position, front.position);
      });
  // A standard view is one camera edit: undo returns to the view before it.
  roundTrip(
      vm, [&] { vm.standardView(StandardView::Left); },
      [&] { EXPECT_EQ(vm.scene().camera.position, front.position); },
      [&] {
        const dvec3 dir = glm::normalize(vm.scene().camera.target - vm.scene().camera.position);
        EXPECT_NEAR(dir.x, -1.0, 1e-12);  // from the patient's left (+x) towards the right
      });
  EXPECT_EQ(vm.undoText(), "View from the left");
  vm.addBookmark("left");
  roundTrip(
      vm, [&] { vm.renameBookmark(1, "lateral"); }, [&] { EXPECT_EQ(vm.bookmarks()[1].name, "left"); },
      [&] { EXPECT_EQ(vm.bookmarks()[1].name, "lateral"); });
  vm.goToBookmark(0);
  EXPECT_EQ(vm.scene().camera.position, front.position);
  EXPECT_EQ(vm.undoText(), "Go to front");
  roundTrip(
      vm, [&] { vm.removeBookmark(0); }, [&] { EXPECT_EQ(vm.bookmarks().size(), 2u); },
      [&] {
        ASSERT_EQ(vm.bookmarks().size(), 1u);
        EXPECT_EQ(vm.bookmarks()[0].name, "lateral");
      });
  EXPECT_THROW(vm.goToBookmark(3), ArgumentError);
  EXPECT_THROW(vm.addBookmark(""), ArgumentError);
}

TEST(ViewModelEdits, StandardViewsLookFromEachSideOfThePatient) {
  ViewModel vm = phantomDocument();
  const auto [lo, hi] = vm.visibleBounds();
  const dvec3 centre = 0.5 * (lo + hi);
  const struct {
    StandardView v;
    dvec3 dir;
  } cases[] = {{StandardView::Anterior, {0, 1, 0}}, {StandardView::Posterior, {0, -1, 0}},
               {StandardView::Left, {-1, 0, 0}},    {StandardView::Right, {1, 0, 0}},
               {StandardView::Superior, {0, 0, -1}}, {StandardView::Inferior, {0, 0, 1}}};
  for (const auto& c : cases) {
    vm.standardView(c.v);
    const auto& cam = vm.scene().camera;
    const dvec3 d = glm::normalize(cam.target - cam.position);
    EXPECT_NEAR(glm::length(d - c.dir), 0.0, 1e-12);
    EXPECT_NEAR(glm::length(cam.target - centre), 0.0, 1e-9);
    EXPECT_NEAR(glm::dot(cam.up, d), 0.0, 1e-12);
  }
}

TEST(ViewModelEdits, DirtyTracksTheSavedStateThroughUndoAndRedo) {
  const fs::path dir = tempFolder("dirty");
  ViewModel vm = phantomDocument();
  EXPECT_FALSE(vm.dirty());
  vm.setVisible(0, false);
  EXPECT_TRUE(vm.dirty());
  vm.undo();
  EXPECT_FALSE(vm.dirty());
  vm.redo();
  vm.save(dir / "a.json");
  EXPECT_FALSE(vm.dirty());
  EXPECT_EQ(vm.filePath(), dir / "a.json");
  // A drag right after saving starts a new step: undoing it returns to the saved state.
  vm.translateObject(1, {1, 0, 0});
  vm.translateObject(1, {1, 0, 0});
  EXPECT_TRUE(vm.dirty());
  vm.undo();
  EXPECT_FALSE(vm.dirty());
  vm.undo();
  EXPECT_TRUE(vm.dirty());
  // A new edit here drops the redo branch that held the saved state: dirty until saved again.
  vm.renameObject(0, "x");
  vm.undo();
  EXPECT_TRUE(vm.dirty());
  vm.save(dir / "a.json");
  EXPECT_FALSE(vm.dirty());
}

TEST(ViewModelEdits, CameraDragsAreOneUndoStepEachAndMakeTheDocumentDirty) {
  const fs::path dir = tempFolder("camera");
  ViewModel vm = phantomDocument();
  vm.save(dir / "scene.json");
  const render::Camera saved = vm.scene().camera;
  const double distance = glm::length(saved.position - saved.target);
  // One orbit drag of 30 mouse moves: one undo step, and the scene file's camera has changed.
  for (int i = 0; i < 30; ++i) vm.orbit(3.0, 0.0);
  vm.endInteraction();
  EXPECT_TRUE(vm.dirty());
  EXPECT_EQ(vm.undoText(), "Orbit");
  EXPECT_NEAR(glm::length(vm.scene().camera.position - vm.scene().camera.target), distance, 1e-9);
  const render::Camera orbited = vm.scene().camera;
  // A run of wheel steps, then a pan drag: two more steps.
  vm.zoom(1.1);
  vm.zoom(1.1);
  vm.pan(5.0, 0.0);
  vm.pan(5.0, 0.0);
  vm.endInteraction();
  EXPECT_NEAR(glm::length(vm.scene().camera.position - vm.scene().camera.target), distance / 1.21, 1e-9);
  EXPECT_EQ(vm.undoText(), "Pan");
  vm.undo();
  EXPECT_EQ(vm.undoText(), "Zoom");
  EXPECT_NEAR(glm::length(vm.scene().camera.target - orbited.target), 0.0, 1e-12);
  vm.undo();
  EXPECT_EQ(vm.scene().camera.position, orbited.position);
  vm.undo();  // the whole orbit drag
  EXPECT_EQ(vm.scene().camera.position, saved.position);
  EXPECT_FALSE(vm.dirty());  // back at the saved view
  EXPECT_FALSE(vm.canUndo());
  vm.redo();
  EXPECT_EQ(vm.scene().camera.position, orbited.position);
  EXPECT_TRUE(vm.dirty());
  // Saving keeps the orbited view; reopening shows it.
  vm.save(dir / "scene.json");
  ViewModel loaded;
  loaded.load(dir / "scene.json");
  EXPECT_EQ(loaded.scene().camera.position, orbited.position);
  // An edit of an object does not move the camera back when it is undone.
  vm.orbit(10.0, 0.0);
  vm.endInteraction();
  const render::Camera last = vm.scene().camera;
  vm.setVisible(0, false);
  vm.undo();
  EXPECT_EQ(vm.scene().camera.position, last.position);
  EXPECT_THROW(vm.zoom(0.0), ArgumentError);
  EXPECT_EQ(vm.scene().camera.position, last.position);
}

TEST(ViewModelEdits, SliceWindowLevelAndOverlayOpacityAreSavedWithTheScene) {
  const fs::path dir = tempFolder("slices");
  ViewModel vm = phantomDocument();
  vm.setWindowLevel({1500.0, -600.0});  // lung
  vm.setOverlayOpacity(0.25);
  vm.save(dir / "scene.json");
  ViewModel loaded;
  loaded.load(dir / "scene.json");
  EXPECT_EQ(loaded.windowLevel().window, 1500.0);
  EXPECT_EQ(loaded.windowLevel().level, -600.0);
  EXPECT_EQ(loaded.overlayOpacity(), 0.25);
  EXPECT_FALSE(loaded.dirty());
  // The saved values are the document's: changing and undoing them returns to the clean state.
  loaded.setWindowLevel({80.0, 40.0});
  EXPECT_TRUE(loaded.dirty());
  loaded.undo();
  EXPECT_FALSE(loaded.dirty());
  EXPECT_EQ(loaded.windowLevel().window, 1500.0);
  // A scene file without "slices" opens with the defaults, whatever the document before showed.
  const render::SliceDisplay defaults;
  ViewModel plain = phantomDocument();
  plain.save(dir / "plain.json");
  loaded.load(dir / "plain.json");
  EXPECT_EQ(loaded.windowLevel().window, defaults.window);
  EXPECT_EQ(loaded.windowLevel().level, defaults.level);
  EXPECT_EQ(loaded.overlayOpacity(), defaults.overlayOpacity);
  // Refused values in a file are errors at their JSON pointer; the document stays as it was.
  const auto writeWith = [&](const std::string& slices) {
    std::string text = render::sceneToJson(plain.scene(), plain.sourceSpecs());
    text.insert(text.rfind('}'), ",\n  \"slices\": " + slices + "\n");
    const fs::path p = dir / "bad.json";
    std::ofstream(p) << text;
    return p;
  };
  loaded.load(writeWith(R"({"window": 350, "overlay_opacity": 1})"));
  EXPECT_EQ(loaded.windowLevel().window, 350.0);
  EXPECT_EQ(loaded.windowLevel().level, defaults.level);
  EXPECT_EQ(loaded.overlayOpacity(), 1.0);
  const struct {
    const char* slices;
    const char* pointer;
  } bad[] = {{R"({"window": 0})", "/slices/window"},
             {R"({"overlay_opacity": 1.5})", "/slices/overlay_opacity"},
             {R"({"level": "high"})", "/slices/level"},
             {R"({"gamma": 2})", "/slices"}};
  for (const auto& b : bad) {
    SCOPED_TRACE(b.slices);
    try {
      loaded.load(writeWith(b.slices));
      ADD_FAILURE() << "loaded";
    } catch (const SceneError& e) {
      EXPECT_NE(e.context().jsonPointer.find(b.pointer), std::string::npos) << e.what();
    }
    EXPECT_EQ(loaded.windowLevel().window, 350.0);
  }
}

TEST(ViewModelEdits, ClipPlanesTurnAboutTheDataCentreAndRefuseBadNormals) {
  ViewModel vm = phantomDocument();
  // The ball (16 voxels of 2 mm at the origin of its grid): its voxel box centre in object space.
  const Volume& v = vm.object(1).source->volume();
  const dvec3 centre = transformPoint(v.worldFromVoxel(), (dvec3(v.dims()) - 1.0) * 0.5);
  // A plane 3 mm beyond the centre along x, its normal written 2 long (offset in those units).
  vm.addClipPlane(1, {{2.0, 0.0, 0.0}, 2.0 * (centre.x + 3.0)});
  // Signed distance of the centre from a plane (negative: on the side the normal points away from).
  const auto distance = [&](const render::ClipPlane& c) {
    return (glm::dot(c.normal, centre) - c.offset) / glm::length(c.normal);
  };
  EXPECT_NEAR(distance(vm.object(1).clipPlanes[0]), -3.0, 1e-12);
  roundTrip(
      vm, [&] { vm.setClipPlaneNormal(1, 0, {0.0, 0.0, 5.0}); },
      [&] { EXPECT_EQ(vm.object(1).clipPlanes[0].normal, dvec3(2.0, 0.0, 0.0)); },
      [&] {
        const render::ClipPlane& c = vm.object(1).clipPlanes[0];
        EXPECT_EQ(c.normal, dvec3(0.0, 0.0, 1.0));  // stored normalised
        EXPECT_NEAR(distance(c), -3.0, 1e-12);  // 3 mm beyond the centre, now along z
      });
  // Turning by angles in one drag: one undo step, 3 mm from the centre all along.
  vm.endInteraction();
  for (double az = 10.0; az <= 60.0; az += 10.0) vm.setClipPlaneNormal(1, 0, normalFromAngles(az, 30.0));
  vm.endInteraction();
  EXPECT_EQ(vm.undoText(), "Turn clip plane of ball");
  const render::ClipPlane& c = vm.object(1).clipPlanes[0];
  EXPECT_NEAR(distance(c), -3.0, 1e-9);
  const glm::dvec2 angles = anglesOfNormal(c.normal);
  EXPECT_NEAR(angles.x, 60.0, 1e-9);
  EXPECT_NEAR(angles.y, 30.0, 1e-9);
  // Turned back to +x it is the plane it was.
  vm.setClipPlaneNormal(1, 0, {1.0, 0.0, 0.0});
  EXPECT_EQ(vm.object(1).clipPlanes[0].normal, dvec3(1.0, 0.0, 0.0));
  EXPECT_NEAR(vm.object(1).clipPlanes[0].offset, centre.x + 3.0, 1e-9);
  vm.undo();
  vm.undo();  // the drag, as one step
  EXPECT_EQ(vm.object(1).clipPlanes[0].normal, dvec3(0.0, 0.0, 1.0));
  // Refused with render/scene/validate.h's message; nothing changes, nothing is recorded.
  const std::string undo = vm.undoText();
  for (const dvec3& bad : {dvec3(0.0), dvec3(std::nan(""), 0.0, 1.0), dvec3(1e-300, 0.0, 0.0)}) {
    try {
      vm.setClipPlaneNormal(1, 0, bad);
      ADD_FAILURE() << "accepted";
    } catch (const ArgumentError& e) {
      EXPECT_NE(std::string(e.what()).find("normal of a clip plane must be a finite, non-zero vector"), std::string::npos)
          << e.what();
    }
  }
  EXPECT_EQ(vm.object(1).clipPlanes[0].normal, dvec3(0.0, 0.0, 1.0));
  EXPECT_EQ(vm.undoText(), undo);
  EXPECT_THROW(vm.setClipPlaneNormal(1, 3, {1, 0, 0}), ArgumentError);
  // The angle conversions: the axes, and a round trip.
  EXPECT_NEAR(glm::length(normalFromAngles(0.0, 0.0) - dvec3(1, 0, 0)), 0.0, 1e-15);
  EXPECT_NEAR(glm::length(normalFromAngles(90.0, 0.0) - dvec3(0, 1, 0)), 0.0, 1e-15);
  EXPECT_NEAR(glm::length(normalFromAngles(0.0, 90.0) - dvec3(0, 0, 1)), 0.0, 1e-15);
  EXPECT_NEAR(anglesOfNormal({0, 0, -3}).y, -90.0, 1e-12);
  EXPECT_NEAR(anglesOfNormal({-1, -1, 0}).x, -135.0, 1e-12);
}

TEST(ViewModelEdits, ScaleKeepsTheObjectsCentreAndRefusesZeroAndSingularScales) {
  ViewModel vm = phantomDocument();
  const dmat4 turned = translation({40.0, 0.0, 0.0}) * rotation({0, 0, 1}, 30.0);
  vm.setWorldFromObject(1, turned);
  vm.endInteraction();
  const Volume& v = vm.object(1).source->volume();
  const dvec3 centre = transformPoint(v.worldFromVoxel(), (dvec3(v.dims()) - 1.0) * 0.5);
  const dvec3 worldCentre = transformPoint(turned, centre);
  EXPECT_NEAR(glm::length(vm.objectScale(1) - dvec3(1.0)), 0.0, 1e-12);
  roundTrip(
      vm, [&] { vm.setObjectScale(1, {2.0, 1.0, 0.5}); },
      [&] { EXPECT_EQ(vm.object(1).worldFromObject, turned); },
      [&] {
        const dmat4& m = vm.object(1).worldFromObject;
        EXPECT_NEAR(glm::length(vm.objectScale(1) - dvec3(2.0, 1.0, 0.5)), 0.0, 1e-12);
        // The rotation is kept: object x goes to world (cos 30, sin 30, 0), twice as long.
        EXPECT_NEAR(glm::length(transformVector(m, {1, 0, 0}) - 2.0 * dvec3(std::sqrt(3.0) / 2.0, 0.5, 0.0)), 0.0,
                    1e-12);
        EXPECT_NEAR(glm::length(transformVector(m, {0, 0, 1}) - dvec3(0, 0, 0.5)), 0.0, 1e-12);
        // The data's centre has not moved.
        EXPECT_NEAR(glm::length(transformPoint(m, centre) - worldCentre), 0.0, 1e-9);
      });
  // Several values while one spin lasts: one undo step.
  vm.endInteraction();
  vm.setObjectScale(1, {2.5, 1.0, 0.5});
  vm.setObjectScale(1, {3.0, 1.0, 0.5});
  vm.endInteraction();
  vm.undo();
  EXPECT_NEAR(vm.objectScale(1).x, 2.0, 1e-12);
  // Zero and non-finite scales are refused by name; a scale so small that the transform is
  // singular is the renderer's GeometryError. Nothing changes.
  const dmat4 kept = vm.object(1).worldFromObject;
  const std::string undo = vm.undoText();
  EXPECT_THROW(vm.setObjectScale(1, {0.0, 1.0, 1.0}), ArgumentError);
  EXPECT_THROW(vm.setObjectScale(1, {1.0, std::numeric_limits<double>::infinity(), 1.0}), ArgumentError);
  try {
    vm.setObjectScale(1, {1e-120, 1e-120, 1e-120});
    ADD_FAILURE() << "accepted a singular transform";
  } catch (const GeometryError& e) {
    EXPECT_NE(std::string(e.what()).find("object 'ball': transform is singular"), std::string::npos) << e.what();
  }
  EXPECT_EQ(vm.object(1).worldFromObject, kept);
  EXPECT_EQ(vm.undoText(), undo);
  // A negative scale mirrors the object; the decomposition shows the reflection on z.
  vm.setObjectScale(1, {-1.0, 1.0, 1.0});
  EXPECT_LT(glm::determinant(dmat3(vm.object(1).worldFromObject)), 0.0);
  EXPECT_LT(vm.objectScale(1).z, 0.0);
}

TEST(ViewModelEdits, SaveAndLoadReproduceEveryEdit) {
  const fs::path dir = tempFolder("roundtrip");
  ViewModel vm = phantomDocument();
  vm.duplicateObject(1);
  vm.renameObject(2, "ghost");
  vm.moveObject(2, 0);
  vm.setVisible(1, false);
  vm.setShading(2, false);
  vm.setCompositing(1, render::Compositing::Mip);
  vm.addTransferPoint(2, kObjectTransfer, {90.0f, {0.25f, 0.5f, 0.75f}, 0.125f});
  vm.addRegion(1, 2);
  vm.addTransferPoint(1, 0, {33.0f, {0, 1, 0}, 0.5f});
  render::Material m;
  m.shininess = 8.0f;
  vm.setMaterial(1, 0, m);
  vm.addClipPlane(1, {{0.0, 1.0, 0.0}, 3.5});
  vm.addClipPlane(0, {{1.0, 1.0, 0.0}, -2.0});
  vm.flipClipPlane(0, 0);
  vm.setWorldFromObject(0, translation({1.5, -2.0, 3.0}) * rotation({0, 0, 1}, 30.0));
  vm.setObjectScale(0, {1.5, 1.0, 0.75});
  vm.setClipPlaneNormal(1, 0, normalFromAngles(20.0, 35.0));
  render::RenderSettings s = vm.scene().render;
  s.stepMm = 0.75;
  s.earlyTermination = 0.95f;
  vm.setRenderSettings(s);
  vm.setBackground({0.1f, 0.2f, 0.3f, 1.0f});
  vm.orbit(30.0, 10.0);
  vm.addBookmark("tilted");
  vm.standardView(StandardView::Superior);
  vm.addBookmark("from above");
  vm.setWindowLevel({2000.0, 300.0});
  vm.setOverlayOpacity(0.7);

  vm.save(dir / "scene.json");
  ViewModel loaded;
  loaded.load(dir / "scene.json");
  EXPECT_FALSE(loaded.dirty());
  EXPECT_FALSE(loaded.canUndo());
  EXPECT_EQ(loaded.filePath(), dir / "scene.json");
  expectSameDocument(vm, loaded);
  // The loaded document saves again to the same text.
  loaded.save(dir / "again.json");
  ViewModel twice;
  twice.load(dir / "again.json");
  expectSameDocument(vm, twice);
}

TEST(ViewModelEdits, FileSourcesAreSavedRelativeToTheSceneFile) {
  const fs::path dir = tempFolder("relative");
  fs::create_directories(dir / "data");
  fs::create_directories(dir / "scenes");
  ViewModel vm;
  render::SourceSpec spec;
  spec.id = "ct";
  spec.path = (dir / "data" / "ct.nii").string();
  spec.resolved = dir / "data" / "ct.nii";
  vm.addVolume(std::make_shared<Volume>(render::synth::makeSlab({4, 4, 4}, dvec3(1.0), 7.0)), spec);
  vm.save(dir / "scenes" / "s.json");
  EXPECT_EQ(vm.sourceSpecs()[0].path, "../data/ct.nii");
  // The resolver sees the file the saved scene names, resolved against the scene's folder.
  std::vector<fs::path> asked;
  const render::SourceResolver resolver = [&](const render::SourceSpec& s) {
    asked.push_back(s.resolved);
    return std::make_shared<const Volume>(render::synth::makeSlab({4, 4, 4}, dvec3(1.0), 7.0));
  };
  ViewModel loaded;
  loaded.load(dir / "scenes" / "s.json", resolver);
  ASSERT_EQ(asked.size(), 1u);
  EXPECT_EQ(fs::weakly_canonical(asked[0]), fs::weakly_canonical(dir / "data" / "ct.nii"));
  expectSameDocument(vm, loaded);
}

TEST(ViewModelEdits, FailedLoadAndSaveChangeNothing) {
  const fs::path dir = tempFolder("failures");
  ViewModel vm = phantomDocument();
  vm.setVisible(0, false);
  EXPECT_THROW(vm.load(dir / "missing.json"), Error);
  EXPECT_EQ(vm.objectCount(), 2);
  EXPECT_TRUE(vm.canUndo());
  // A source built in code has no file or phantom to write: refused by name, still dirty.
  vm.setScene(render::synth::overlappingPair(0.0));
  vm.setVisible(0, false);
  try {
    vm.save(dir / "x.json");
    ADD_FAILURE() << "saved a source with no description";
  } catch (const ArgumentError& e) {
    EXPECT_NE(std::string(e.what()).find("source '"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(vm.dirty());
  EXPECT_FALSE(fs::exists(dir / "x.json"));
}
