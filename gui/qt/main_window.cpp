#include "main_window.h"

#include <QAction>
#include <QComboBox>
#include <QDockWidget>
#include <QDoubleSpinBox>
#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QLabel>
#include <QListWidget>
#include <QMenuBar>
#include <QStatusBar>
#include <QVBoxLayout>

#include "vobj/core/atomic_file.h"
#include "vobj/core/error.h"
#include "vobj/render/renderer.h"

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
  view_ = new RenderView(model_, this);
  setCentralWidget(view_);

  auto* panel = new QWidget;
  auto* layout = new QVBoxLayout(panel);
  objects_ = new QListWidget;
  objects_->setObjectName("objects");
  layout->addWidget(new QLabel("V-Objects (check to show)"));
  layout->addWidget(objects_);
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
  dock->setWidget(panel);
  addDockWidget(Qt::LeftDockWidgetArea, dock);

  stats_ = new QLabel;
  stats_->setMinimumWidth(320);
  statusBar()->addPermanentWidget(stats_);

  QMenu* file = menuBar()->addMenu("&File");
  file->addAction("&Open scene...", QKeySequence::Open, [this] {
    const QString path = QFileDialog::getOpenFileName(this, "Open scene", {}, "Scenes (*.json)");
    if (!path.isEmpty()) openScene(path);
  });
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
      statusBar()->showMessage(QString::fromStdString(e.what()));
    }
  });
  file->addSeparator();
  file->addAction("&Quit", QKeySequence::Quit, this, &QWidget::close);
  QMenu* edit = menuBar()->addMenu("&Edit");
  undo_ = edit->addAction("&Undo", QKeySequence::Undo, [this] { model_.undo(); });
  redo_ = edit->addAction("&Redo", QKeySequence::Redo, [this] { model_.redo(); });
  QMenu* viewMenu = menuBar()->addMenu("&View");
  viewMenu->addAction("&Fit camera", QKeySequence(Qt::Key_F), [this] { model_.fitCamera(); });

  connect(objects_, &QListWidget::itemChanged, this, [this](QListWidgetItem* item) {
    if (syncing_) return;
    model_.setVisible(objects_->row(item), item->checkState() == Qt::Checked);
  });
  connect(objects_, &QListWidget::currentRowChanged, this, [this](int row) {
    if (!syncing_) model_.select(row);
  });
  connect(renderer_, &QComboBox::currentTextChanged, this,
          [this](const QString& name) { view_->setRenderer(name.toStdString()); });
  connect(step_, &QDoubleSpinBox::valueChanged, this, [this](double v) { model_.setStep(v); });
  connect(view_, &RenderView::frameShown, this, [this](double ms, bool interactive) {
    const auto& s = view_->lastStats();
    stats_->setText(QString("%1 %2 ms, %3 M samples%4")
                        .arg(QString::fromStdString(view_->rendererName()))
                        .arg(ms, 0, 'f', 0)
                        .arg(double(s.samples) / 1e6, 0, 'f', 2)
                        .arg(interactive ? " (interactive)" : ""));
  });
  connect(view_, &RenderView::renderFailed, this, [this](const QString& m) { statusBar()->showMessage(m); });
  model_.onChanged([this] {
    syncObjectList();
    updateTitle();
  });
  rebuildObjectList();
  updateTitle();
}

void MainWindow::updateTitle() {
  const QString name = model_.filePath().empty() ? QString("untitled")
                                                 : QString::fromStdString(model_.filePath().filename().string());
  setWindowTitle(QString("VObjects - %1%2").arg(name, model_.dirty() ? " *" : ""));
}

bool MainWindow::saveScene(const QString& path) {
  try {
    model_.save(path.toStdString());
    statusBar()->showMessage("Saved " + path, 5000);
    return true;
  } catch (const std::exception& e) {
    statusBar()->showMessage(QString::fromStdString(e.what()));
    return false;
  }
}

void MainWindow::rebuildObjectList() {
  syncing_ = true;
  objects_->clear();
  for (const auto& o : model_.scene().objects) {
    auto* item = new QListWidgetItem(QString::fromStdString(o.id));
    item->setFlags(item->flags() | Qt::ItemIsUserCheckable);
    item->setCheckState(o.visible ? Qt::Checked : Qt::Unchecked);
    objects_->addItem(item);
  }
  syncing_ = false;
  syncObjectList();
}

void MainWindow::syncObjectList() {
  if (objects_->count() != model_.objectCount()) return rebuildObjectList();
  syncing_ = true;
  for (int i = 0; i < model_.objectCount(); ++i)
    objects_->item(i)->setCheckState(model_.scene().objects[std::size_t(i)].visible ? Qt::Checked : Qt::Unchecked);
  objects_->setCurrentRow(model_.selected());
  syncing_ = false;
  undo_->setEnabled(model_.canUndo());
  undo_->setText(model_.canUndo() ? "&Undo " + QString::fromStdString(model_.undoText()) : "&Undo");
  redo_->setEnabled(model_.canRedo());
}

bool MainWindow::openScene(const QString& path) {
  try {
    render::LoadedScene loaded = loader_(path.toStdString());
    model_.setScene(std::move(loaded.scene), std::move(loaded.sources), path.toStdString(),
                    std::move(loaded.bookmarks));
    rebuildObjectList();
    return true;
  } catch (const std::exception& e) {
    statusBar()->showMessage(QString::fromStdString(e.what()));
    return false;
  }
}

}  // namespace vobj::gui
