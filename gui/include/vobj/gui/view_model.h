#pragma once
// Qt-free view-model of the viewer (ITK-SNAP's GUI/Model tier): the scene being shown, the
// selection, undoable edits and the camera. Widgets in gui/qt bind to it; tests drive it directly.
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "vobj/render/scene.h"

namespace vobj::gui {

class ViewModel {
 public:
  explicit ViewModel(render::Scene scene = {});

  const render::Scene& scene() const { return scene_; }
  // Replaces the scene (e.g. File > Open); clears the undo history.
  void setScene(render::Scene scene);
  // Increases on every change that alters the image.
  std::uint64_t revision() const { return revision_; }
  void onChanged(std::function<void()> callback) { listeners_.push_back(std::move(callback)); }

  int objectCount() const { return int(scene_.objects.size()); }
  int selected() const { return selected_; }  // -1: none
  void select(int index);                      // throws ArgumentError when out of range

  // Undoable edits. Each throws ArgumentError for an index out of range.
  void setVisible(int index, bool visible);
  void setWorldFromObject(int index, const dmat4& worldFromObject);
  void translateObject(int index, const dvec3& deltaWorldMm);
  bool canUndo() const { return !undo_.empty(); }
  bool canRedo() const { return !redo_.empty(); }
  std::string undoText() const { return undo_.empty() ? "" : undo_.back().text; }
  void undo();
  void redo();

  // Camera navigation (not recorded for undo, like every viewer's). Orbit turns the camera about
  // its target: yaw about the up vector, pitch about the camera's right vector.
  void orbit(double yawDegrees, double pitchDegrees);
  void zoom(double factor);                  // distance to the target divided by factor (> 0)
  void pan(double rightMm, double upMm);     // moves position and target together
  // Frames every visible object: target at the centre of their world bounding box, distance such
  // that its bounding sphere fills the view.
  void fitCamera();

  void setStep(double stepMm);  // throws ArgumentError with render::checkStepMm's message

  // World-space axis-aligned bounds of the visible objects' voxel boxes (min, max); both zero
  // when nothing is visible.
  std::pair<dvec3, dvec3> visibleBounds() const;

 private:
  struct Edit {
    std::string text;
    std::function<void(render::Scene&)> apply, revert;
  };
  void push(Edit e);
  void changed();
  void checkIndex(int index) const;

  render::Scene scene_;
  int selected_ = -1;
  std::vector<Edit> undo_, redo_;
  std::uint64_t revision_ = 0;
  std::vector<std::function<void()>> listeners_;
};

}  // namespace vobj::gui
