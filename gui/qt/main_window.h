#pragma once
// Main window: the 3D view, the object list (visibility, selection), renderer and step controls,
// undo/redo, open scene, save image.
#include <QMainWindow>
#include <functional>
#include <memory>

#include "render_view.h"
#include "vobj/gui/view_model.h"

class QImage;
class QListWidget;
class QComboBox;
class QDoubleSpinBox;
class QLabel;

namespace vobj::gui {

// Loads a scene file; supplied by the application (it knows the file readers).
using SceneLoader = std::function<render::LoadedScene(const std::string& path)>;

// Writes image to path in the format its suffix names (PNG when none) through
// writeFileAtomically; throws IoError naming path when it cannot be written.
void saveImageFile(const QImage& image, const QString& path);

class MainWindow : public QMainWindow {
  Q_OBJECT
 public:
  MainWindow(ViewModel& model, SceneLoader loader, QWidget* parent = nullptr);
  RenderView& view() { return *view_; }
  QListWidget& objectList() { return *objects_; }
  bool openScene(const QString& path);  // false (and a message in the status bar) on error
  // Saves the document as a scene file; false (and the error in the status bar) when it fails.
  bool saveScene(const QString& path);

 private:
  void rebuildObjectList();
  void syncObjectList();
  void updateTitle();
  ViewModel& model_;
  SceneLoader loader_;
  RenderView* view_ = nullptr;
  QListWidget* objects_ = nullptr;
  QComboBox* renderer_ = nullptr;
  QDoubleSpinBox* step_ = nullptr;
  QLabel* stats_ = nullptr;
  QAction* undo_ = nullptr;
  QAction* redo_ = nullptr;
  bool syncing_ = false;
};

}  // namespace vobj::gui
