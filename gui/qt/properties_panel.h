#pragma once
// Properties of the selected object: transfer function (editor, presets by modality and unit),
// regions of a label volume, Blinn-Phong material, shading, clip planes (offset and normal angles),
// transform (translation, per-axis scale, turns). Every change goes through the view-model as an
// undoable edit; a refused value shows its message under the panel.
#include <QWidget>
#include <functional>

#include "vobj/gui/view_model.h"

class QComboBox;
class QDoubleSpinBox;
class QCheckBox;
class QListWidget;
class QLabel;
class QSpinBox;

namespace vobj::gui {

class TransferEditor;

class PropertiesPanel : public QWidget {
  Q_OBJECT
 public:
  explicit PropertiesPanel(ViewModel& model, QWidget* parent = nullptr);
  TransferEditor& transferEditor() { return *editor_; }
  QListWidget& clipList() { return *clips_; }
  QDoubleSpinBox& clipOffset() { return *clipOffset_; }
  // The selected plane's normal as two angles (normalFromAngles in view_model.h), in degrees.
  QDoubleSpinBox& clipAzimuth() { return *clipAzimuth_; }
  QDoubleSpinBox& clipElevation() { return *clipElevation_; }
  QDoubleSpinBox& translate(int axis) { return *translate_[axis]; }
  QDoubleSpinBox& scale(int axis) { return *scale_[axis]; }  // ViewModel::objectScale
  // The last refused edit of the panel (a zero scale, a singular transform), empty after a good one.
  QLabel& errorLabel() { return *error_; }
  QDoubleSpinBox& material(int which) { return *material_[which]; }  // ambient, diffuse, specular, shininess
  // Applies the named preset (presets.h) to the edited function.
  void applyPreset(const QString& name);
  // Adds a clip plane through the object's centre, normal along patient axis 0 (x), 1 (y) or 2 (z).
  void addClipPlane(int axis);
  // Turns the selected object by `degrees` about world axis 0 (x), 1 (y) or 2 (z) through the
  // centre of its voxel box (one undoable edit).
  void rotate(int axis, double degrees);
  // Re-reads the model (after any change).
  void sync();

 private:
  int region() const;
  // Runs an edit; a refused value shows its message under the panel and the fields re-read the model.
  void tryEdit(const std::function<void()>& edit);
  ViewModel& model_;
  QLabel* title_ = nullptr;
  QComboBox* region_ = nullptr;
  QSpinBox* newLabel_ = nullptr;
  TransferEditor* editor_ = nullptr;
  QComboBox* preset_ = nullptr;
  QDoubleSpinBox* material_[4] = {};
  QCheckBox* shading_ = nullptr;
  QComboBox* compositing_ = nullptr;
  QListWidget* clips_ = nullptr;
  QDoubleSpinBox* clipOffset_ = nullptr;
  QDoubleSpinBox* clipAzimuth_ = nullptr;
  QDoubleSpinBox* clipElevation_ = nullptr;
  QDoubleSpinBox* translate_[3] = {};
  QDoubleSpinBox* scale_[3] = {};
  QLabel* error_ = nullptr;
  bool syncing_ = false;
  int shownObject_ = -2;
};

}  // namespace vobj::gui
