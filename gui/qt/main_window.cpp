#include "main_window.h"

#include "presentation_window.h"

#include <QAction>
#include <QApplication>
#include <QCloseEvent>
#include <QComboBox>
#include <QDockWidget>
#include <QDoubleSpinBox>
#include <QDragEnterEvent>
#include <QDropEvent>
#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QHBoxLayout>
#include <QInputDialog>
#include <QLabel>
#include <QListWidget>
#include <QMenuBar>
#include <QMessageBox>
#include <QMimeData>
#include <QProgressBar>
#include <QPushButton>
#include <QScrollArea>
#include <QScrollBar>
#include <QSettings>
#include <QStatusBar>
#include <QToolButton>
#include <QVBoxLayout>
#include <cmath>

#include "properties_panel.h"
#include "slice_view.h"
#include <QSlider>
#include "series_browser.h"
#include "vobj/core/atomic_file.h"
#include "vobj/core/error.h"
#include "vobj/registration/register.h"
#include "vobj/render/renderers/renderer.h"
#include <QtConcurrent/QtConcurrent>

namespace vobj::gui {

void saveImageFile(const QImage& image, const QString& path) {
  const QByteArray suffix = QFileInfo(path).suffix().toLatin1();
  const std::string target = path.toStdString();
  writeFileAtomically(target, [&](const std::filesystem::path& tmp) {
    if (!image.save(QString::fromStdString(tmp.string()), suffix.isEmpty() ? "PNG" : suffix.constData()))
      throw IoError("cannot write image", ErrorContext{target});
  });
}

MainWindow::MainWindow(ViewModel& model, SceneLoader loader, QWidget* parent)
    : QMainWindow(parent), model_(model), loader_(std::move(loader)) {
  setAcceptDrops(true);
  view_ = new RenderView(model_, this);
  setCentralWidget(view_);
  studies_ = new StudyLoader(this);

  // Objects panel: compositing order top to bottom; check to show, double-click to rename.
  auto* panel = new QWidget;
  auto* layout = new QVBoxLayout(panel);
  objects_ = new QListWidget;
  objects_->setObjectName("objects");
  layout->addWidget(new QLabel("V-Objects (check to show, double-click to rename)"));
  layout->addWidget(objects_);
  auto* buttons = new QHBoxLayout;
  const auto button = [&](const QString& text, const QString& tip, auto slot) {
    auto* b = new QPushButton(text);
    b->setToolTip(tip);
    connect(b, &QPushButton::clicked, this, slot);
    buttons->addWidget(b);
  };
  button("Duplicate", "A copy on the same data (Ctrl+D)", [this] {
    if (model_.selected() >= 0) model_.duplicateObject(model_.selected());
  });
  button("Remove", "Remove the object (Del)", [this] {
    if (model_.selected() >= 0) model_.removeObject(model_.selected());
  });
  button("Up", "Earlier in the compositing order", [this] {
    if (model_.selected() > 0) model_.moveObject(model_.selected(), model_.selected() - 1);
  });
  button("Down", "Later in the compositing order", [this] {
    const int s = model_.selected();
    if (s >= 0 && s + 1 < model_.objectCount()) model_.moveObject(s, s + 1);
  });
  layout->addLayout(buttons);
  source_ = new QLabel;
  source_->setObjectName("source");
  source_->setWordWrap(true);
  source_->setTextInteractionFlags(Qt::TextSelectableByMouse);
  layout->addWidget(source_);
  auto* form = new QFormLayout;
  renderer_ = new QComboBox;
  renderer_->setObjectName("renderer");
  for (const auto& n : render::rendererNames()) renderer_->addItem(QString::fromStdString(n));
  form->addRow("Renderer", renderer_);
  step_ = new QDoubleSpinBox;
  step_->setObjectName("step");
  step_->setRange(0.05, 20.0);
  step_->setSingleStep(0.1);
  step_->setSuffix(" mm");
  step_->setValue(model_.scene().render.stepMm);
  form->addRow("Step", step_);
  layout->addLayout(form);
  auto* dock = new QDockWidget("Scene", this);
  dock->setObjectName("sceneDock");
  dock->setWidget(panel);
  addDockWidget(Qt::LeftDockWidgetArea, dock);

  properties_ = new PropertiesPanel(model_);
  auto* scroll = new QScrollArea;
  scroll->setWidget(properties_);
  scroll->setWidgetResizable(true);
  // Wide enough for the whole panel beside its vertical scroll bar: the panel scrolls down, never
  // sideways, so no field or button is cut off at the dock's default width.
  scroll->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
  scroll->setMinimumWidth(properties_->minimumSizeHint().width() +
                          scroll->verticalScrollBar()->sizeHint().width() + 2 * scroll->frameWidth());
  auto* propDock = new QDockWidget("Properties", this);
  propDock->setObjectName("propertiesDock");
  propDock->setWidget(scroll);
  addDockWidget(Qt::RightDockWidgetArea, propDock);

  // Slice views through the shared cursor, below the 3D view.
  auto* slicePanel = new QWidget;
  auto* sliceLayout = new QVBoxLayout(slicePanel);
  auto* sliceRow = new QHBoxLayout;
  for (int a = 0; a < 3; ++a) {
    auto* column = new QVBoxLayout;
    slices_[a] = new SliceView(model_, SliceAxis(a));
    column->addWidget(slices_[a], 1);
    auto* slider = new QSlider(Qt::Horizontal);
    slider->setObjectName(slices_[a]->objectName() + "Position");
    slider->setRange(0, 1000);
    slider->setToolTip("Position of the plane (the wheel over the view steps it too)");
    column->addWidget(slider);
    sliceSliders_[a] = slider;
    sliceRow->addLayout(column, 1);
    // Axial planes move along z, coronal along y, sagittal along x (LPS world).
    const int worldAxis = a == 0 ? 2 : a == 1 ? 1 : 0;
    connect(slider, &QSlider::valueChanged, this, [this, worldAxis](int v) {
      if (syncing_) return;
      const auto [lo, hi] = model_.visibleBounds();
      dvec3 c = model_.cursor();
      c[worldAxis] = lo[worldAxis] + (hi[worldAxis] - lo[worldAxis]) * v / 1000.0;
      model_.setCursor(c);
    });
  }
  sliceLayout->addLayout(sliceRow, 1);
  auto* sliceControls = new QHBoxLayout;
  sliceControls->addWidget(new QLabel("Window/level"));
  windowPreset_ = new QComboBox;
  windowPreset_->setObjectName("windowPreset");
  windowPreset_->addItem("(custom)");
  for (const auto& p : ctWindowPresets())
    windowPreset_->addItem(QString("%1 (W %2, L %3)").arg(QString::fromStdString(p.name)).arg(p.wl.window).arg(p.wl.level));
  sliceControls->addWidget(windowPreset_);
  sliceControls->addWidget(new QLabel("PET overlay"));
  auto* opacity = overlay_ = new QSlider(Qt::Horizontal);
  opacity->setObjectName("overlayOpacity");
  opacity->setRange(0, 100);
  opacity->setValue(int(std::lround(100 * model_.overlayOpacity())));
  opacity->setMaximumWidth(140);
  sliceControls->addWidget(opacity);
  hover_ = new QLabel;
  sliceControls->addWidget(hover_, 1);
  sliceLayout->addLayout(sliceControls);
  auto* sliceDock = new QDockWidget("Slices", this);
  sliceDock->setObjectName("slicesDock");
  sliceDock->setWidget(slicePanel);
  addDockWidget(Qt::BottomDockWidgetArea, sliceDock);
  connect(windowPreset_, &QComboBox::activated, this, [this](int i) {
    if (i <= 0) return;
    model_.setWindowLevel(ctWindowPresets()[std::size_t(i - 1)].wl);
    model_.endInteraction();
  });
  connect(opacity, &QSlider::valueChanged, this, [this](int v) {
    if (!syncing_) model_.setOverlayOpacity(v / 100.0);
  });
  connect(opacity, &QSlider::sliderReleased, this, [this] { model_.endInteraction(); });
  for (auto* v : slices_) connect(v, &SliceView::hovered, hover_, &QLabel::setText);

  stats_ = new QLabel;
  stats_->setMinimumWidth(320);
  progress_ = new QProgressBar;
  progress_->setMaximumWidth(200);
  progress_->hide();
  cancel_ = new QToolButton;
  cancel_->setText("Cancel");
  cancel_->hide();
  statusBar()->addPermanentWidget(progress_);
  statusBar()->addPermanentWidget(cancel_);
  statusBar()->addPermanentWidget(stats_);
  buildMenus();

  connect(objects_, &QListWidget::itemChanged, this, [this](QListWidgetItem* item) {
    if (syncing_) return;
    const int row = objects_->row(item);
    try {
      model_.setVisible(row, item->checkState() == Qt::Checked);
      if (item->text().toStdString() != model_.object(row).id) model_.renameObject(row, item->text().toStdString());
    } catch (const Error& e) {
      showMessage(QString::fromStdString(e.what()));
      syncObjectList();
    }
  });
  connect(objects_, &QListWidget::currentRowChanged, this, [this](int row) {
    if (!syncing_) model_.select(row);
  });
  connect(renderer_, &QComboBox::currentTextChanged, this,
          [this](const QString& name) { view_->setRenderer(name.toStdString()); });
  connect(step_, &QDoubleSpinBox::valueChanged, this, [this](double v) {
    if (!syncing_) model_.setStep(v);
  });
  connect(view_, &RenderView::frameShown, this, [this](double ms, bool interactive) {
    const auto& s = view_->lastStats();
    stats_->setText(QString("%1 %2 ms, %3 M samples%4")
                        .arg(QString::fromStdString(view_->rendererName()))
                        .arg(ms, 0, 'f', 0)
                        .arg(double(s.samples) / 1e6, 0, 'f', 2)
                        .arg(interactive ? " (interactive)" : ""));
  });
  connect(view_, &RenderView::renderFailed, this, [this](const QString& m) { showMessage(m); });

  // Background loading: scan -> (browser) -> load, each series added as it arrives.
  connect(cancel_, &QToolButton::clicked, studies_, &StudyLoader::cancel);
  connect(cancel_, &QToolButton::clicked, this, [this] { cancelRegistration_ = true; });
  connect(studies_, &StudyLoader::progress, this, [this](int done, int total, const QString& what) {
    progress_->show();
    cancel_->show();
    progress_->setRange(0, total);  // 0..0: busy indicator while headers are read
    progress_->setValue(done);
    statusBar()->showMessage(what);
  });
  connect(studies_, &StudyLoader::scanned, this, [this](const StudyScan& scan) {
    for (const QString& p : scan.problems) loadErrors_ << p;
    std::vector<int> which;
    std::vector<std::vector<int>> times;
    if (askOnScan_ && !scan.series.empty()) {
      SeriesBrowser browser(scan, this);
      if (browser.exec() == QDialog::Accepted) {
        which = browser.checked();
        times = browser.timePoints();  // checked by the browser when Load was pressed
      }
    } else {
      for (int i = 0; i < int(scan.series.size()); ++i)
        if (scan.series[std::size_t(i)].dims.z > 1) which.push_back(i);
    }
    if (which.empty()) {
      progress_->hide();
      cancel_->hide();
      showMessage(!scan.problems.isEmpty() ? scan.problems.front()
                  : scan.series.empty()    ? QString("No image series found")
                                           : QString("Nothing loaded"));
      emit opened();
      return;
    }
    // Started after the scan's worker has returned (this runs from its queued signal).
    QMetaObject::invokeMethod(this, [this, scan, which, times] { studies_->load(scan, which, times); },
                              Qt::QueuedConnection);
  });
  connect(studies_, &StudyLoader::seriesLoaded, this,
          [this](std::shared_ptr<const Volume> volume, const render::SourceSpec& spec) {
            try {
              const bool first = model_.objectCount() == 0;
              model_.addVolume(std::move(volume), spec);  // the first is framed in the same step
              if (first) {
                const auto [lo, hi] = model_.visibleBounds();
                model_.setCursor(0.5 * (lo + hi));
              }
            } catch (const Error& e) {
              loadErrors_ << QString::fromStdString(e.what());
              showMessage(QString::fromStdString(e.what()));
            }
          });
  connect(studies_, &StudyLoader::seriesFailed, this, [this](const QString& message) {
    loadErrors_ << message;
    showMessage(message);
  });
  connect(studies_, &StudyLoader::finished, this, [this](bool cancelled) {
    progress_->hide();
    cancel_->hide();
    if (cancelled) showMessage("Loading cancelled");
    else if (!loadErrors_.isEmpty()) showMessage(loadErrors_.back());
    emit opened();
  });

  model_.onChanged([this] {
    syncObjectList();
    syncSlices();
    updateTitle();
  });
  syncSlices();
  rebuildObjectList();
  updateTitle();
}

MainWindow::~MainWindow() {
  studies_->cancel();
  cancelRegistration_ = true;
  registration_.waitForFinished();
}

void MainWindow::registerObject(int moving, int fixed) {
  if (registration_.isRunning()) return showMessage("A registration is running");
  if (moving == fixed) return showMessage("Choose another object to register onto");
  const auto& m = model_.object(moving);
  const auto& f = model_.object(fixed);
  const std::string movingId = m.id, fixedId = f.id;
  const std::shared_ptr<const render::DataSource> ms = m.source, fs = f.source;
  registration::RegistrationParams params;
  params.mode = registration::Mode::Rigid;
  params.metric = ms->volume().metadata.modality == fs->volume().metadata.modality && !ms->volume().metadata.modality.empty()
                      ? registration::Metric::MeanSquares
                      : registration::Metric::MattesMI;
  params.cancel = &cancelRegistration_;
  params.progress = [this](const registration::Progress& p) {
    QMetaObject::invokeMethod(this, [this, p] {
      progress_->show();
      cancel_->show();
      progress_->setRange(0, std::max(1, p.levelCount));
      progress_->setValue(p.level);
      statusBar()->showMessage(QString("Registering: level %1 of %2, iteration %3, metric %4")
                                   .arg(p.level + 1).arg(p.levelCount).arg(p.iteration + 1).arg(p.metric, 0, 'g', 5));
    }, Qt::QueuedConnection);
    return true;
  };
  cancelRegistration_ = false;
  progress_->show();
  cancel_->show();
  progress_->setRange(0, 0);
  statusBar()->showMessage(QString("Registering %1 onto %2").arg(QString::fromStdString(movingId), QString::fromStdString(fixedId)));
  registration_.setFuture(QtConcurrent::run([this, ms, fs, params, movingId, fixedId] {
    bool ok = false;
    QString message;
    dmat4 fixedFromMoving(1.0);
    try {
      const auto result = registration::registerVolumes(fs->volume(), ms->volume(), params);
      fixedFromMoving = result.fixedFromMoving;
      ok = !result.suspect;
      message = ok ? QString("Registered %1 onto %2 (%3, %4 s)")
                         .arg(QString::fromStdString(movingId), QString::fromStdString(fixedId),
                              QString::fromStdString(result.init.note))
                         .arg(result.seconds, 0, 'f', 1)
                   : QString("Registration of %1 moved it further than its own size: not applied")
                         .arg(QString::fromStdString(movingId));
    } catch (const Error& e) {
      message = QString("%1: %2").arg(e.kind(), QString::fromStdString(e.what()));
    } catch (const std::exception& e) {
      message = QString::fromStdString(e.what());
    }
    QMetaObject::invokeMethod(this, [this, ok, message, fixedFromMoving, movingId, fixedId] {
      progress_->hide();
      cancel_->hide();
      // The objects may have been edited meanwhile: find them again by id.
      const int mi = model_.indexOf(movingId), fi = model_.indexOf(fixedId);
      bool applied = false;
      QString text = message;
      if (ok && mi >= 0 && fi >= 0) {
        const dmat4 worldFromFixed = model_.object(fi).worldFromObject;
        model_.editObject(mi, "Register " + movingId + " onto " + fixedId,
                          [&](render::VObject& o) { o.worldFromObject = worldFromFixed * fixedFromMoving; });
        applied = true;
      } else if (ok) {
        text = "The registered objects were removed meanwhile: nothing applied";
      }
      showMessage(text);
      emit registered(applied, text);
    }, Qt::QueuedConnection);
  }));
}

void MainWindow::buildMenus() {
  QMenu* file = menuBar()->addMenu("&File");
  file->addAction("&Open...", QKeySequence::Open, [this] {
    const QStringList paths = QFileDialog::getOpenFileNames(
        this, "Open scene, DICOM or NIfTI", {},
        "Scenes, DICOM and NIfTI (*.json *.dcm *.nii *.nii.gz *.hdr DICOMDIR *);;Scenes (*.json)");
    if (!paths.isEmpty()) openPaths(paths);
  });
  file->addAction("Open DICOM &folder...", QKeySequence(Qt::CTRL | Qt::SHIFT | Qt::Key_O), [this] {
    const QString dir = QFileDialog::getExistingDirectory(this, "Open DICOM folder");
    if (!dir.isEmpty()) openPaths({dir});
  });
  recent_ = file->addMenu("Open &recent");
  rebuildRecentMenu();
  file->addSeparator();
  file->addAction("&Save scene", QKeySequence::Save, [this] {
    if (model_.filePath().empty()) {
      const QString path = QFileDialog::getSaveFileName(this, "Save scene", "scene.json", "Scenes (*.json)");
      if (!path.isEmpty()) saveScene(path);
    } else {
      saveScene(QString::fromStdString(model_.filePath().string()));
    }
  });
  file->addAction("Save scene &as...", QKeySequence::SaveAs, [this] {
    const QString path = QFileDialog::getSaveFileName(this, "Save scene as", "scene.json", "Scenes (*.json)");
    if (!path.isEmpty()) saveScene(path);
  });
  file->addAction("&Export image...", QKeySequence(Qt::CTRL | Qt::Key_E), [this] {
    const QString path = QFileDialog::getSaveFileName(this, "Export image", "vobjects.png", "PNG (*.png)");
    if (path.isEmpty()) return;
    try {
      saveImageFile(view_->image(), path);
    } catch (const Error& e) {
      showMessage(QString::fromStdString(e.what()));
    }
  });
  file->addAction("Export &window...", [this] {
    const QString path = QFileDialog::getSaveFileName(this, "Export window", "vobjects-window.png", "PNG (*.png)");
    if (path.isEmpty()) return;
    try {
      saveImageFile(grab().toImage(), path);
    } catch (const Error& e) {
      showMessage(QString::fromStdString(e.what()));
    }
  });
  file->addSeparator();
  file->addAction("&Quit", QKeySequence::Quit, this, &QWidget::close);

  QMenu* edit = menuBar()->addMenu("&Edit");
  undo_ = edit->addAction("&Undo", QKeySequence::Undo, [this] { model_.undo(); });
  redo_ = edit->addAction("&Redo", QKeySequence::Redo, [this] { model_.redo(); });
  edit->addSeparator();
  edit->addAction("&Duplicate object", QKeySequence(Qt::CTRL | Qt::Key_D), [this] {
    if (model_.selected() >= 0) model_.duplicateObject(model_.selected());
  });
  edit->addAction("&Remove object", QKeySequence::Delete, [this] {
    if (model_.selected() >= 0) model_.removeObject(model_.selected());
  });
  registerMenu_ = edit->addMenu("Re&gister selected onto");

  QMenu* viewMenu = menuBar()->addMenu("&View");
  viewMenu->addAction("&Fit camera", QKeySequence(Qt::Key_F), [this] { model_.fitCamera(); });
  const struct {
    const char* text;
    Qt::Key key;
    StandardView view;
  } views[] = {{"From &anterior", Qt::Key_A, StandardView::Anterior},   {"From &posterior", Qt::Key_P, StandardView::Posterior},
               {"From patient's &left", Qt::Key_L, StandardView::Left},  {"From patient's &right", Qt::Key_R, StandardView::Right},
               {"From &superior", Qt::Key_S, StandardView::Superior},   {"From &inferior", Qt::Key_I, StandardView::Inferior}};
  for (const auto& v : views) {
    const StandardView which = v.view;
    viewMenu->addAction(v.text, QKeySequence(v.key), [this, which] { model_.standardView(which); });
  }
  QAction* marker = viewMenu->addAction("&Orientation marker", [this](bool on) { view_->setOrientationMarker(on); });
  marker->setCheckable(true);
  marker->setChecked(true);
  viewMenu->addSeparator();
  viewMenu->addAction("Add &bookmark...", QKeySequence(Qt::CTRL | Qt::Key_B), [this] {
    bool ok = false;
    const QString name = QInputDialog::getText(this, "Bookmark", "Name of this view", QLineEdit::Normal,
                                               QString("view %1").arg(model_.bookmarks().size() + 1), &ok);
    if (ok && !name.isEmpty()) model_.addBookmark(name.toStdString());
  });
  bookmarks_ = viewMenu->addMenu("Bookmarks");
  play_ = viewMenu->addAction("&Play presentation", QKeySequence(Qt::Key_F5), [this] { playPresentation(); });

  QMenu* help = menuBar()->addMenu("&Help");
  help->addAction("&About VObjects", [this] {
    QMessageBox::about(this, "About VObjects",
                       QString("VObjects %1\nDirect volume rendering of scenes of intersecting volumes "
                               "(Grimm et al. 2004).")
                           .arg(VOBJ_VERSION));
  });
}

void MainWindow::showMessage(const QString& text) { statusBar()->showMessage(text); }

QStringList MainWindow::recentFiles() const {
  return QSettings("VObjects", "vobj-viewer").value("recentFiles").toStringList();
}

void MainWindow::remember(const QStringList& paths) {
  QStringList list = recentFiles();
  // One entry per open: the set of paths opened together, as one line.
  const QString entry = paths.join("\n");
  list.removeAll(entry);
  list.prepend(entry);
  while (list.size() > 10) list.removeLast();
  QSettings("VObjects", "vobj-viewer").setValue("recentFiles", list);
  rebuildRecentMenu();
}

void MainWindow::rebuildRecentMenu() {
  recent_->clear();
  for (const QString& entry : recentFiles()) {
    const QStringList paths = entry.split("\n");
    QStringList names;
    for (const QString& p : paths) names << QFileInfo(p).fileName();
    QAction* a = recent_->addAction(names.join(" + "), [this, paths] { openPaths(paths); });
    a->setToolTip(paths.join("\n"));
  }
  recent_->setEnabled(!recent_->isEmpty());
}

void MainWindow::rebuildObjectList() {
  syncing_ = true;
  objects_->clear();
  for (const auto& o : model_.scene().objects) {
    auto* item = new QListWidgetItem(QString::fromStdString(o.id));
    item->setFlags(item->flags() | Qt::ItemIsUserCheckable | Qt::ItemIsEditable);
    item->setCheckState(o.visible ? Qt::Checked : Qt::Unchecked);
    objects_->addItem(item);
  }
  syncing_ = false;
  syncObjectList();
}

bool MainWindow::slicesBusy() const {
  return std::any_of(std::begin(slices_), std::end(slices_), [](const SliceView* v) { return v->busy(); });
}

void MainWindow::syncSlices() {
  syncing_ = true;
  const auto [lo, hi] = model_.visibleBounds();
  for (int a = 0; a < 3; ++a) {
    const int worldAxis = a == 0 ? 2 : a == 1 ? 1 : 0;
    const double extent = hi[worldAxis] - lo[worldAxis];
    const double t = extent > 0.0 ? (model_.cursor()[worldAxis] - lo[worldAxis]) / extent : 0.5;
    sliceSliders_[a]->setValue(int(std::lround(1000.0 * std::clamp(t, 0.0, 1.0))));
  }
  overlay_->setValue(int(std::lround(100.0 * model_.overlayOpacity())));
  // The preset the window/level is, or "(custom)".
  int preset = 0;
  for (std::size_t i = 0; i < ctWindowPresets().size(); ++i) {
    const WindowLevel& p = ctWindowPresets()[i].wl;
    if (p.window == model_.windowLevel().window && p.level == model_.windowLevel().level) preset = int(i) + 1;
  }
  windowPreset_->setCurrentIndex(preset);
  syncing_ = false;
}

void MainWindow::syncObjectList() {
  if (objects_->count() != model_.objectCount()) return rebuildObjectList();
  syncing_ = true;
  for (int i = 0; i < model_.objectCount(); ++i) {
    const auto& o = model_.scene().objects[std::size_t(i)];
    objects_->item(i)->setText(QString::fromStdString(o.id));
    objects_->item(i)->setCheckState(o.visible ? Qt::Checked : Qt::Unchecked);
  }
  objects_->setCurrentRow(model_.selected());
  step_->setValue(model_.scene().render.stepMm);
  // The data source the selected object shows, as a scene file names it.
  QString source;
  if (model_.selected() >= 0) {
    const auto& o = model_.object(model_.selected());
    for (const auto& s : model_.sourceSpecs())
      if (s.id == o.source->id()) {
        source = "Source '" + QString::fromStdString(s.id) + "': " +
                 (s.phantom ? "phantom " + QString::fromStdString(s.phantom->generator)
                            : QString::fromStdString(s.resolved.empty() ? s.path : s.resolved.string()));
        if (!s.seriesUid.empty()) source += "\nseries " + QString::fromStdString(s.seriesUid);
        if (s.timeIndex) source += QString(", time point %1").arg(*s.timeIndex);
      }
    const Volume& v = o.source->volume();
    source += QString("\n%1 x %2 x %3 voxels, %4 objects use it")
                  .arg(v.dims().x)
                  .arg(v.dims().y)
                  .arg(v.dims().z)
                  .arg(std::count_if(model_.scene().objects.begin(), model_.scene().objects.end(),
                                     [&](const auto& x) { return x.source == o.source; }));
  }
  source_->setText(source);
  syncing_ = false;
  undo_->setEnabled(model_.canUndo());
  undo_->setText(model_.canUndo() ? "&Undo " + QString::fromStdString(model_.undoText()) : "&Undo");
  redo_->setEnabled(model_.canRedo());
  redo_->setText(model_.canRedo() ? "&Redo " + QString::fromStdString(model_.redoText()) : "&Redo");
  registerMenu_->clear();
  for (int i = 0; i < model_.objectCount(); ++i)
    if (i != model_.selected())
      registerMenu_->addAction(QString::fromStdString(model_.object(i).id), [this, i] {
        if (model_.selected() >= 0) registerObject(model_.selected(), i);
      });
  registerMenu_->setEnabled(model_.selected() >= 0 && model_.objectCount() > 1);
  play_->setEnabled(!model_.presentation().empty());
  bookmarks_->clear();
  for (int b = 0; b < int(model_.bookmarks().size()); ++b)
    bookmarks_->addAction(QString::fromStdString(model_.bookmarks()[std::size_t(b)].name),
                          [this, b] { model_.goToBookmark(b); });
}

void MainWindow::updateTitle() {
  const QString name = model_.filePath().empty() ? QString("untitled")
                                                 : QString::fromStdString(model_.filePath().filename().string());
  setWindowTitle(QString("VObjects - %1%2").arg(name, model_.dirty() ? " *" : ""));
}

bool MainWindow::saveScene(const QString& path) {
  try {
    model_.save(path.toStdString());
    remember({QFileInfo(path).absoluteFilePath()});
    statusBar()->showMessage("Saved " + path, 5000);
    return true;
  } catch (const std::exception& e) {
    showMessage(QString::fromStdString(e.what()));
    return false;
  }
}

bool MainWindow::playPresentation(bool fullScreen) {
  if (model_.presentation().empty()) {
    showMessage("This scene has no presentation (a \"presentation\" of its bookmarks, docs/scene-format.md)");
    return false;
  }
  presentation_ = std::make_unique<PresentationWindow>(model_);
  presentation_->setAttribute(Qt::WA_DeleteOnClose, false);
  presentation_->resize(size());
  if (fullScreen)
    presentation_->showFullScreen();
  else
    presentation_->show();
  presentation_->showAt(0.0);
  presentation_->play();
  return true;
}

bool MainWindow::openScene(const QString& path) {
  try {
    render::LoadedScene loaded = loader_(path.toStdString());
    model_.setScene(std::move(loaded), path.toStdString());
    rebuildObjectList();
    remember({QFileInfo(path).absoluteFilePath()});
    return true;
  } catch (const std::exception& e) {
    showMessage(QString::fromStdString(e.what()));
    return false;
  }
}

void MainWindow::openPaths(const QStringList& paths, bool ask) {
  QStringList studies;
  for (const QString& p : paths) {
    if (p.endsWith(".json", Qt::CaseInsensitive)) {
      openScene(p);
    } else {
      studies << p;
    }
  }
  if (studies.isEmpty()) return;
  QStringList absolute;
  for (const QString& p : studies) absolute << QFileInfo(p).absoluteFilePath();
  remember(absolute);
  loadErrors_.clear();
  askOnScan_ = ask;
  studies_->scan(studies);
}

void MainWindow::dragEnterEvent(QDragEnterEvent* e) {
  if (e->mimeData()->hasUrls()) e->acceptProposedAction();
}

void MainWindow::dropEvent(QDropEvent* e) {
  QStringList paths;
  for (const QUrl& u : e->mimeData()->urls())
    if (u.isLocalFile()) paths << u.toLocalFile();
  if (!paths.isEmpty()) {
    e->acceptProposedAction();
    openPaths(paths);
  }
}

void MainWindow::closeEvent(QCloseEvent* e) {
  if (model_.dirty() && isVisible() && QApplication::platformName() != "offscreen") {
    const auto answer = QMessageBox::question(this, "Unsaved changes", "Save the scene before closing?",
                                              QMessageBox::Save | QMessageBox::Discard | QMessageBox::Cancel);
    if (answer == QMessageBox::Cancel) return e->ignore();
    if (answer == QMessageBox::Save) {
      const QString path = model_.filePath().empty()
                               ? QFileDialog::getSaveFileName(this, "Save scene", "scene.json", "Scenes (*.json)")
                               : QString::fromStdString(model_.filePath().string());
      if (path.isEmpty() || !saveScene(path)) return e->ignore();
    }
  }
  studies_->cancel();
  e->accept();
}

}  // namespace vobj::gui
