#pragma once
// Main window: the 3D view, the objects panel (visibility, names, order, duplicate, remove, the
// source each uses), the properties of the selected object, renderer and step controls, opening
// studies and scenes (menu, command line, drag and drop) with background loading, undo/redo,
// save, export, and the scene's presentation played full screen.
#include <QFutureWatcher>
#include <QMainWindow>
#include <atomic>
#include <functional>
#include <memory>

#include "render_view.h"
#include "study_loader.h"
#include "vobj/gui/view_model.h"

class QImage;
class QListWidget;
class QComboBox;
class QDoubleSpinBox;
class QLabel;
class QProgressBar;
class QToolButton;
class QMenu;
class QSlider;

namespace vobj::gui {

class PresentationWindow;
class PropertiesPanel;
class SliceView;

// Loads a scene file; supplied by the application (it knows the file readers).
using SceneLoader = std::function<render::LoadedScene(const std::string& path)>;

// Writes image to path in the format its suffix names (PNG when none) through
// writeFileAtomically; throws IoError naming path when it cannot be written.
void saveImageFile(const QImage& image, const QString& path);

class MainWindow : public QMainWindow {
  Q_OBJECT
 public:
  MainWindow(ViewModel& model, SceneLoader loader, QWidget* parent = nullptr);
  ~MainWindow() override;
  RenderView& view() { return *view_; }
  QListWidget& objectList() { return *objects_; }
  PropertiesPanel& properties() { return *properties_; }
  StudyLoader& loader() { return *studies_; }
  QLabel& sourceLabel() { return *source_; }
  SliceView& slice(int axis) { return *slices_[axis]; }  // 0 axial, 1 coronal, 2 sagittal
  QComboBox& windowPresets() { return *windowPreset_; }
  // The slider under slice view `axis`: the plane's position across the visible objects' bounds
  // (0 at the low end of the axis, 1000 at the high end).
  QSlider& sliceSlider(int axis) { return *sliceSliders_[axis]; }
  QSlider& overlayOpacity() { return *overlay_; }
  // True while a slice view's image lags the document (its plane is being sampled).
  bool slicesBusy() const;
  bool openScene(const QString& path);  // false (and a message in the status bar) on error
  // Saves the document as a scene file; false (and the error in the status bar) when it fails.
  bool saveScene(const QString& path);
  // Opens what the user named: a scene file (.json) replaces the document; DICOM files, folders,
  // DICOMDIRs and NIfTI files are scanned in the background and their series added as objects.
  // With `ask` the series browser lets the user choose; without, every series of more than one
  // slice is loaded (the command line, tests).
  void openPaths(const QStringList& paths, bool ask = true);
  // Registers object `moving` onto object `fixed` in a worker (registration/: rigid, Mattes mutual
  // information across modalities, mean squares within one), with progress and Cancel; the result
  // becomes the moving object's transform as one undoable edit. Emits registered().
  void registerObject(int moving, int fixed);
  bool registering() const { return registration_.isRunning(); }
  // Scene files and studies opened or saved, most recent first (at most 10; kept in QSettings).
  QStringList recentFiles() const;
  // Errors of the last open (one line each: what, kind, message).
  const QStringList& loadErrors() const { return loadErrors_; }
  // Plays the document's presentation from its start in a window of its own (View > Play
  // presentation, F5), full screen unless told otherwise; false (and a message) when the scene
  // has none. The window closes with Escape; presentationWindow() is the last one played (null
  // before the first).
  bool playPresentation(bool fullScreen = true);
  PresentationWindow* presentationWindow() const { return presentation_.get(); }

 signals:
  // An openPaths() of studies has ended: everything chosen was loaded or failed, or the user
  // chose nothing, or loading was cancelled.
  void opened();
  // A registration ended: ok with the transform applied, or the typed error / cancellation.
  void registered(bool ok, const QString& message);

 protected:
  void dragEnterEvent(QDragEnterEvent* e) override;
  void dropEvent(QDropEvent* e) override;
  void closeEvent(QCloseEvent* e) override;

 private:
  void rebuildObjectList();
  void syncObjectList();
  void updateTitle();
  void buildMenus();
  void remember(const QStringList& paths);
  void rebuildRecentMenu();
  void showMessage(const QString& text);
  ViewModel& model_;
  SceneLoader loader_;
  RenderView* view_ = nullptr;
  QListWidget* objects_ = nullptr;
  QLabel* source_ = nullptr;
  PropertiesPanel* properties_ = nullptr;
  QComboBox* renderer_ = nullptr;
  QDoubleSpinBox* step_ = nullptr;
  QLabel* stats_ = nullptr;
  QProgressBar* progress_ = nullptr;
  QToolButton* cancel_ = nullptr;
  QAction* undo_ = nullptr;
  QAction* redo_ = nullptr;
  QMenu* bookmarks_ = nullptr;
  QMenu* recent_ = nullptr;
  SliceView* slices_[3] = {};
  QComboBox* windowPreset_ = nullptr;
  QSlider* sliceSliders_[3] = {};
  QSlider* overlay_ = nullptr;
  void syncSlices();
  QLabel* hover_ = nullptr;
  StudyLoader* studies_ = nullptr;
  QStringList loadErrors_;
  QMenu* registerMenu_ = nullptr;
  QFutureWatcher<void> registration_;
  std::atomic<bool> cancelRegistration_{false};
  QAction* play_ = nullptr;
  std::unique_ptr<PresentationWindow> presentation_;
  bool askOnScan_ = true;
  bool syncing_ = false;
};

}  // namespace vobj::gui
