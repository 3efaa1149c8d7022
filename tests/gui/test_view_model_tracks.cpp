// Edits of objects and bookmarks carry the scene file's animation, bookmark states and presentation
// with them: a renamed object keeps its tracks and bookmark states, a removed one takes them along,
// a moved one's tracks follow its index, a renamed or removed bookmark its presentation steps. Every
// edit is undoable, and what is saved loads again and animates what it did.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "vobj/core/error.h"
#include "vobj/gui/view_model.h"
#include "vobj/render/scene/scene_file.h"

using namespace vobj;
using namespace vobj::gui;
namespace fs = std::filesystem;

namespace {

fs::path tempFolder(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("vobj_gui_tracks_" + name);
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

// Two balls; "b" moves 30 mm along x in one second and fades, and the "close" bookmark hides "a"
// and halves "b"; a presentation shows "wide" then "close".
fs::path writeScene(const fs::path& dir) {
  const fs::path file = dir / "scene.json";
  std::ofstream(file) << R"({
    "version": 1,
    "sources": [{"id": "ball", "phantom": {"generator": "ball", "dims": [8, 8, 8]}}],
    "objects": [
      {"id": "a", "source": "ball", "transfer": [[50, 1, 0, 0, 0], [150, 1, 0, 0, 0.2]]},
      {"id": "b", "source": "ball", "transfer": [[50, 0, 1, 0, 0], [150, 0, 1, 0, 0.2]]}
    ],
    "camera": {"position": [0, -300, 0], "target": [0, 0, 0]},
    "bookmarks": [
      {"name": "wide", "camera": {"position": [0, -400, 0], "target": [0, 0, 0]}},
      {"name": "close", "camera": {"position": [0, -100, 0], "target": [0, 0, 0]},
       "objects": {"a": {"visible": false}, "b": {"opacity": 0.5}}}
    ],
    "presentation": {"steps": [{"bookmark": "wide"}, {"bookmark": "close", "transition": 1, "hold": 1}]},
    "animation": {"tracks": [
      {"object": "b", "property": "transform", "keys": [{"time": 0, "value": {}}, {"time": 1, "value": {"translate": [30, 0, 0]}}]},
      {"object": "b", "property": "opacity", "keys": [{"time": 0, "value": 1}, {"time": 1, "value": 0.5}]},
      {"object": "a", "property": "visible", "keys": [{"time": 0, "value": true}]}
    ]}
  })";
  return file;
}

nlohmann::json tracksOf(const ViewModel& vm) {
  return nlohmann::json::parse(vm.animation().text)["tracks"];
}

// The x translation the animation gives object `index` at t = 1 s.
double movedX(const ViewModel& vm, int index) {
  const render::Scene s = render::sceneAt(vm.scene(), vm.animation(), 1.0);
  return s.objects[std::size_t(index)].worldFromObject[3][0];
}

// Saved and loaded again (the file must load: no track or state names a missing object).
ViewModel reloaded(ViewModel& vm, const fs::path& file) {
  vm.save(file);
  ViewModel again;
  again.load(file);
  return again;
}

}  // namespace

TEST(ViewModelTracks, RenamedObjectKeepsItsTracksAndBookmarkStates) {
  const fs::path dir = tempFolder("rename");
  ViewModel vm;
  vm.load(writeScene(dir));
  ASSERT_EQ(tracksOf(vm)[0]["object"], "b");
  vm.renameObject(1, "kidney");
  EXPECT_EQ(tracksOf(vm)[0]["object"], "kidney");
  EXPECT_EQ(tracksOf(vm)[1]["object"], "kidney");
  EXPECT_EQ(tracksOf(vm)[2]["object"], "a");
  EXPECT_EQ(vm.bookmarks()[1].objects[1].object, "kidney");
  const ViewModel again = reloaded(vm, dir / "renamed.json");
  EXPECT_EQ(again.object(1).id, "kidney");
  EXPECT_EQ(movedX(again, 1), 30.0);  // the track still moves it
  EXPECT_EQ(again.bookmarks()[1].objects.size(), 2u);
  // Undo gives the old name back to the object, its tracks and its bookmark state.
  vm.undo();
  EXPECT_EQ(vm.object(1).id, "b");
  EXPECT_EQ(tracksOf(vm)[0]["object"], "b");
  EXPECT_EQ(vm.bookmarks()[1].objects[1].object, "b");
  EXPECT_EQ(movedX(reloaded(vm, dir / "undone.json"), 1), 30.0);
  vm.redo();
  EXPECT_EQ(tracksOf(vm)[1]["object"], "kidney");
}

TEST(ViewModelTracks, RemovedObjectTakesItsTracksAndStatesAlong) {
  const fs::path dir = tempFolder("remove");
  ViewModel vm;
  vm.load(writeScene(dir));
  vm.removeObject(0);  // "a": its visibility track and the "close" bookmark's state of it go
  ASSERT_EQ(tracksOf(vm).size(), 2u);
  EXPECT_EQ(movedX(vm, 0), 30.0);  // "b" is object 0 now, and its tracks follow
  ASSERT_EQ(vm.bookmarks()[1].objects.size(), 1u);
  EXPECT_EQ(vm.bookmarks()[1].objects[0].object, "b");
  const ViewModel again = reloaded(vm, dir / "removed.json");
  EXPECT_EQ(again.objectCount(), 1);
  EXPECT_EQ(movedX(again, 0), 30.0);
  vm.undo();
  EXPECT_EQ(tracksOf(vm).size(), 3u);
  EXPECT_EQ(movedX(vm, 1), 30.0);
  EXPECT_EQ(vm.bookmarks()[1].objects.size(), 2u);
}

TEST(ViewModelTracks, MovedObjectsTracksFollowItsIndex) {
  const fs::path dir = tempFolder("move");
  ViewModel vm;
  vm.load(writeScene(dir));
  vm.moveObject(1, 0);
  EXPECT_EQ(vm.object(0).id, "b");
  EXPECT_EQ(movedX(vm, 0), 30.0);
  EXPECT_EQ(movedX(vm, 1), 0.0);
  EXPECT_TRUE(render::sceneAt(vm.scene(), vm.animation(), 0.0).objects[1].visible);  // "a"'s track
  vm.undo();
  EXPECT_EQ(movedX(vm, 1), 30.0);
}

TEST(ViewModelTracks, PresentationFollowsItsBookmarks) {
  const fs::path dir = tempFolder("bookmarks");
  ViewModel vm;
  vm.load(writeScene(dir));
  ASSERT_EQ(vm.presentation().steps.size(), 2u);
  vm.renameBookmark(1, "detail");
  EXPECT_EQ(vm.presentation().steps[1].bookmark, "detail");
  // The presentation still shows it: at the end of the tour the camera is the bookmark's.
  const render::Presentation& p = vm.presentation();
  EXPECT_EQ(render::presentationAt(vm.scene(), p, p.length()).camera.position, dvec3(0, -100, 0));
  ViewModel again = reloaded(vm, dir / "renamed.json");
  EXPECT_EQ(again.presentation().steps[1].bookmark, "detail");
  // A name the presentation could not tell apart from another bookmark's is refused.
  EXPECT_THROW(vm.renameBookmark(0, "detail"), ArgumentError);
  EXPECT_EQ(vm.bookmarks()[0].name, "wide");
  vm.removeBookmark(1);
  ASSERT_EQ(vm.presentation().steps.size(), 1u);
  EXPECT_EQ(vm.presentation().steps[0].bookmark, "wide");
  EXPECT_EQ(reloaded(vm, dir / "removed.json").presentation().steps.size(), 1u);
  vm.undo();
  EXPECT_EQ(vm.presentation().steps.size(), 2u);
  // Renaming an object renames it in the presentation's tracks too: "a" hidden at "close".
  vm.renameObject(0, "lung");
  EXPECT_FALSE(
      render::presentationAt(vm.scene(), vm.presentation(), vm.presentation().length()).objects[0].visible);
}
