#pragma once
// Qt-free view-model of the viewer (ITK-SNAP's GUI/Model tier): the scene document, where its
// sources come from, the selection, camera bookmarks, undoable edits, dirty tracking and
// save/load through the scene file format. Widgets in gui/qt bind to it; tests drive it directly.
//
// Every edit is a command on the undo stack that stores the document before and after it (the
// objects, sources, settings, bookmarks, camera and slice display). The camera is saved in the
// scene file, so moving it is an edit too: closing after orbiting asks to save, and Undo returns
// to the previous view. An edit is checked before it is stored: a refused value throws
// (ArgumentError / GeometryError with the render/scene/validate.h message) and changes nothing.
// Consecutive edits with the same merge key (one drag of a transfer-function point, of an object,
// of a clip plane, of the camera; a run of wheel zooms) become one undo step until
// endInteraction(), another edit, undo, redo or save.
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "vobj/gui/slice.h"
#include "vobj/render/scene/scene.h"
#include "vobj/render/scene/scene_file.h"

namespace vobj::gui {

// A named camera, for teaching tours and returning to a view (saved as the scene file's "bookmarks").
using render::CameraBookmark;

// The six standard views, named by the patient side the camera looks from (LPS world):
// Anterior looks from the front (-y) towards +y, Superior from above looking down (-z), ...
enum class StandardView { Anterior, Posterior, Left, Right, Superior, Inferior };

// Which transfer function and material of an object an edit is about: the object's own
// (for voxels of no listed region) or one of its regions.
inline constexpr int kObjectTransfer = -1;

// A clip plane's unit normal from two angles in degrees, and back: the azimuth turns in the x-y
// plane from +x towards +y, the elevation tilts from that plane towards +z. (1, 0, 0) is (0, 0),
// (0, 0, 1) is elevation 90 (azimuth 0 there). anglesOfNormal takes any non-zero normal.
dvec3 normalFromAngles(double azimuthDegrees, double elevationDegrees);
glm::dvec2 anglesOfNormal(const dvec3& normal);  // (azimuth, elevation)

class ViewModel {
 public:
  explicit ViewModel(render::Scene scene = {}, std::vector<render::SourceSpec> sources = {});

  const render::Scene& scene() const { return scene_; }
  // Where each source of scene().sources comes from (same order), as the scene file writes it.
  // Sources without one (built in code) cannot be saved: save() then throws ArgumentError.
  const std::vector<render::SourceSpec>& sourceSpecs() const { return specs_; }
  const std::vector<CameraBookmark>& bookmarks() const { return bookmarks_; }
  const render::Animation& animation() const { return animation_; }
  const render::Presentation& presentation() const { return presentation_; }

  // ---- The document -----------------------------------------------------------------------
  // Replaces the document (a new scene); clears the undo history; the document is clean.
  void setScene(render::Scene scene, std::vector<render::SourceSpec> sources = {},
                std::filesystem::path file = {}, std::vector<CameraBookmark> bookmarks = {});
  // Replaces the document with a loaded scene file: its scene, sources, bookmarks, animation and
  // presentation, all of which save() writes back.
  void setScene(render::LoadedScene loaded, std::filesystem::path file);
  // Reads a scene file (render::loadScene with `resolver` for file sources). Throws what the
  // loader throws (SceneError naming the file and JSON pointer); the document is then unchanged.
  void load(const std::filesystem::path& file, const render::SourceResolver& resolver = {});
  // Writes the document as a scene file (atomically; the previous file survives a failure).
  // Source paths are written relative to the file's folder, so a folder moved as a whole still
  // opens. Afterwards filePath() is `file` and the document is clean. Throws IoError /
  // ArgumentError (a source with no file or phantom description) and then changes nothing.
  void save(const std::filesystem::path& file);
  const std::filesystem::path& filePath() const { return file_; }
  // True when the document differs from what was last loaded or saved: undoing back to that
  // state makes it clean again.
  bool dirty() const { return undo_.size() != cleanDepth_; }

  // Increases on every change that alters the image (edits, undo, redo, camera).
  std::uint64_t revision() const { return revision_; }
  void onChanged(std::function<void()> callback) { listeners_.push_back(std::move(callback)); }

  // ---- Selection --------------------------------------------------------------------------
  int objectCount() const { return int(scene_.objects.size()); }
  const render::VObject& object(int index) const;  // throws ArgumentError out of range
  int indexOf(const std::string& objectId) const;  // -1 when no object has that id
  int selected() const { return selected_; }       // -1: none
  void select(int index);                          // throws ArgumentError when out of range

  // ---- Undoable edits: objects (each throws ArgumentError for an index out of range) --------
  // Adds a source read from `spec` (its id made unique) and one object showing it with `transfer`
  // (an empty function: the preset of the volume's modality, presets.h). Returns the object's
  // index; the new object is selected. The first object of an empty document is framed by the
  // camera as fitCamera() frames it, in the same undo step.
  int addVolume(std::shared_ptr<const Volume> volume, render::SourceSpec spec,
                render::TransferFunction transfer = {});
  // A copy of the object on the same DataSource (no voxel copied), placed after it, selected.
  int duplicateObject(int index);
  // Removes the object, and its source when no other object uses it (undo restores both).
  void removeObject(int index);
  // Ids are what scene files and bookmarks refer to: non-empty and unique.
  void renameObject(int index, const std::string& id);
  // Moves an object to position `to` of the compositing order.
  void moveObject(int from, int to);
  void setVisible(int index, bool visible);
  void setShading(int index, bool shading);
  // Direct volume rendering or maximum intensity projection within the object (render::Compositing).
  void setCompositing(int index, render::Compositing mode);
  void setWorldFromObject(int index, const dmat4& worldFromObject);
  // The per-axis scale of the object's transform: the scale of core/affine.h's decomposition
  // worldFromObject = T * R * diag(scale) * U (a reflection shows as a negative z).
  dvec3 objectScale(int index) const;
  // Sets that scale, the rotation and shear kept, the centre of the object's voxel box kept where
  // it is in the world. Each component must be finite and non-zero (ArgumentError); a transform
  // the renderer refuses (near singular, not finite) is a GeometryError with render/scene/validate.h's
  // message. Merges with the other transform edits while one drag lasts.
  void setObjectScale(int index, const dvec3& scale);
  void translateObject(int index, const dvec3& deltaWorldMm);  // merges while one drag lasts
  // Any change to one object as one undoable step (validated as the scene file validates it):
  // what the named edits below are made of, and the way to edit fields they do not name.
  void editObject(int index, const std::string& text, const std::function<void(render::VObject&)>& change,
                  const std::string& mergeKey = {});

  // Transfer functions, of the object (region = kObjectTransfer) or of one of its regions.
  const render::TransferFunction& transfer(int index, int region = kObjectTransfer) const;
  void setTransfer(int index, int region, render::TransferFunction tf);
  // Adds a point; returns its index in the sorted function.
  int addTransferPoint(int index, int region, const render::TransferPoint& point);
  // Moves / recolours point `point`; points stay sorted, so the returned index is where the point
  // went (it passes its neighbours when dragged past them). Merges while one drag lasts.
  int setTransferPoint(int index, int region, int point, const render::TransferPoint& value);
  void removeTransferPoint(int index, int region, int point);

  // Regions of a label volume: each with its own transfer function and material.
  int addRegion(int index, int label);  // starts with the object's transfer function and material
  void removeRegion(int index, int region);
  void setMaterial(int index, int region, const render::Material& material);

  // Clip planes (object space, render::ClipPlane).
  int addClipPlane(int index, const render::ClipPlane& plane);
  void setClipPlane(int index, int plane, const render::ClipPlane& value);  // merges while one drag lasts
  // Turns the plane to `normal` (object space, stored normalised) about the centre of the object's
  // voxel box: the plane keeps its signed distance from that centre (a plane through it stays
  // through it), so turning back restores the plane.
  // A normal render/scene/validate.h refuses (zero, not finite) is an ArgumentError with its message.
  // Merges with setClipPlane while one drag lasts.
  void setClipPlaneNormal(int index, int plane, const dvec3& normal);
  void flipClipPlane(int index, int plane);  // keeps the other side
  void removeClipPlane(int index, int plane);

  // ---- Undoable edits: the scene ------------------------------------------------------------
  // Compositing settings: step, opacity unit, early ray termination (image size and threads are
  // the view's). Throws ArgumentError with render::check's message.
  void setRenderSettings(const render::RenderSettings& settings);
  void setStep(double stepMm);
  void setBackground(const glm::vec4& straightRgba);

  // Camera bookmarks (undoable; going to one is one camera edit).
  int addBookmark(const std::string& name);  // the current camera
  void removeBookmark(int bookmark);
  void renameBookmark(int bookmark, const std::string& name);
  void goToBookmark(int bookmark);

  // ---- Slice views ----------------------------------------------------------------------------
  // The crosshair the slice views and the 3D view share (world mm); moving it is navigation (not
  // saved, not undone).
  const dvec3& cursor() const { return cursor_; }
  void setCursor(const dvec3& world);
  // Window/level of the slices' greyscale and the opacity of a PET overlay: undoable (one step
  // per drag), saved as the scene file's "slices" (render::SliceDisplay; the defaults when a file
  // has none).
  const WindowLevel& windowLevel() const { return windowLevel_; }
  void setWindowLevel(const WindowLevel& wl);  // throws ArgumentError for a window <= 0 or NaN
  double overlayOpacity() const { return overlayOpacity_; }
  void setOverlayOpacity(double opacity);  // in [0, 1]

  // ---- Undo -----------------------------------------------------------------------------------
  bool canUndo() const { return !undo_.empty(); }
  bool canRedo() const { return !redo_.empty(); }
  std::string undoText() const { return undo_.empty() ? "" : undo_.back().text; }
  std::string redoText() const { return redo_.empty() ? "" : redo_.back().text; }
  void undo();
  void redo();
  // Ends the current drag: the next edit starts a new undo step even with the same merge key.
  void endInteraction() { mergeOpen_ = false; }

  // ---- Camera (undoable edits of the document) ------------------------------------------------
  // Orbit turns the camera about its target: yaw about the up vector, pitch about the camera's
  // right vector. Orbit, zoom and pan each merge while one drag (or run of wheel steps) lasts.
  // Throws GeometryError (render::validate) for a camera it refuses.
  void setCamera(const render::Camera& camera, const std::string& undoText = {});
  void orbit(double yawDegrees, double pitchDegrees);
  void zoom(double factor);               // distance to the target divided by factor (> 0)
  void pan(double rightMm, double upMm);  // moves position and target together
  // Frames every visible object: target at the centre of their world bounding box, distance such
  // that its bounding sphere fills the view.
  void fitCamera();
  // Looks at the visible objects from one side of the patient, framed as fitCamera() frames.
  void standardView(StandardView view);

  // World-space axis-aligned bounds of the visible objects' voxel boxes (min, max); both zero
  // when nothing is visible.
  std::pair<dvec3, dvec3> visibleBounds() const;

 private:
  // Everything an edit may change and undo restores.
  struct State {
    std::vector<std::shared_ptr<render::DataSource>> sources;
    std::vector<render::SourceSpec> specs;
    std::vector<render::VObject> objects;
    std::vector<render::Light> lights;
    glm::vec4 background{0.0f};
    render::RenderSettings render;
    render::Camera camera;
    std::vector<CameraBookmark> bookmarks;
    // Saved with the scene: they follow renamed, moved and removed objects and bookmarks.
    render::Animation animation;
    render::Presentation presentation;
    int selected = -1;
    WindowLevel windowLevel;
    double overlayOpacity = 0.5;
  };
  struct Command {
    std::string text;
    State before, after;
    std::string mergeKey;
  };
  State state() const;
  void restore(const State& s);
  // Applies `change` to a copy of the state, validates it and records it as one command.
  void edit(const std::string& text, const std::function<void(State&)>& change, const std::string& mergeKey = {});
  void changed();
  void checkIndex(int index) const;
  std::string uniqueObjectId(const std::string& base, int ignore = -1) const;
  std::string uniqueSourceId(const std::string& base) const;
  void frame(const std::string& text, const dvec3& viewDir, const dvec3& up);
  void moveCamera(const std::string& text, const std::function<void(render::Camera&)>& change,
                  const std::string& mergeKey);

  render::Scene scene_;
  std::vector<render::SourceSpec> specs_;
  std::vector<CameraBookmark> bookmarks_;
  dvec3 cursor_{0.0};
  WindowLevel windowLevel_;
  double overlayOpacity_ = 0.5;
  render::Animation animation_;        // the loaded file's key-frame animation, written back by save()
  render::Presentation presentation_;  // the loaded file's presentation (its tracks follow the edits)
  std::filesystem::path file_;
  int selected_ = -1;
  std::vector<Command> undo_, redo_;
  // undo_.size() of the clean document; SIZE_MAX once that state can no longer be reached.
  std::size_t cleanDepth_ = 0;
  bool mergeOpen_ = false;
  std::uint64_t revision_ = 0;
  std::vector<std::function<void()>> listeners_;
};

}  // namespace vobj::gui
