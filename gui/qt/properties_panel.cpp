#include "properties_panel.h"

#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QLabel>
#include <QListWidget>
#include <QPushButton>
#include <QSpinBox>
#include <QVBoxLayout>
#include <cmath>

#include "transfer_editor.h"
#include "vobj/core/error.h"
#include "vobj/gui/presets.h"

namespace vobj::gui {

namespace {
QDoubleSpinBox* spin(double lo, double hi, double step, int decimals, const QString& suffix = {}) {
  auto* s = new QDoubleSpinBox;
  s->setRange(lo, hi);
  s->setSingleStep(step);
  s->setDecimals(decimals);
  s->setSuffix(suffix);
  s->setKeyboardTracking(false);
  return s;
}
}  // namespace

PropertiesPanel::PropertiesPanel(ViewModel& model, QWidget* parent) : QWidget(parent), model_(model) {
  auto* layout = new QVBoxLayout(this);
  title_ = new QLabel;
  layout->addWidget(title_);

  auto* tfBox = new QGroupBox("Transfer function");
  auto* tfLayout = new QVBoxLayout(tfBox);
  auto* regionRow = new QHBoxLayout;
  region_ = new QComboBox;
  region_->setObjectName("region");
  regionRow->addWidget(region_, 1);
  newLabel_ = new QSpinBox;
  newLabel_->setRange(1, 65535);
  newLabel_->setPrefix("label ");
  regionRow->addWidget(newLabel_);
  auto* addRegion = new QPushButton("Add region");
  regionRow->addWidget(addRegion);
  auto* removeRegion = new QPushButton("Remove");
  regionRow->addWidget(removeRegion);
  tfLayout->addLayout(regionRow);
  editor_ = new TransferEditor(model_);
  tfLayout->addWidget(editor_, 1);
  auto* presetRow = new QHBoxLayout;
  presetRow->addWidget(new QLabel("Preset"));
  preset_ = new QComboBox;
  preset_->setObjectName("preset");
  presetRow->addWidget(preset_, 1);
  auto* apply = new QPushButton("Apply");
  presetRow->addWidget(apply);
  tfLayout->addLayout(presetRow);
  layout->addWidget(tfBox, 1);

  auto* matBox = new QGroupBox("Material (Blinn-Phong)");
  auto* matForm = new QFormLayout(matBox);
  const char* names[] = {"Ambient", "Diffuse", "Specular", "Shininess"};
  for (int i = 0; i < 4; ++i) {
    material_[i] = i == 3 ? spin(0.0, 1000.0, 1.0, 1) : spin(0.0, 4.0, 0.05, 2);
    matForm->addRow(names[i], material_[i]);
    connect(material_[i], &QDoubleSpinBox::valueChanged, this, [this] {
      if (syncing_ || model_.selected() < 0) return;
      render::Material m = region() == kObjectTransfer ? model_.object(model_.selected()).material
                                                       : model_.object(model_.selected()).regions[std::size_t(region())].material;
      m.ambient = float(material_[0]->value());
      m.diffuse = float(material_[1]->value());
      m.specular = float(material_[2]->value());
      m.shininess = float(material_[3]->value());
      model_.setMaterial(model_.selected(), region(), m);
      model_.endInteraction();
    });
  }
  shading_ = new QCheckBox("Shading");
  matForm->addRow(shading_);
  compositing_ = new QComboBox;
  compositing_->setObjectName("compositing");
  compositing_->addItems({"Direct volume rendering", "Maximum intensity projection"});
  matForm->addRow("Compositing", compositing_);
  connect(compositing_, &QComboBox::currentIndexChanged, this, [this](int i) {
    if (!syncing_ && model_.selected() >= 0)
      model_.setCompositing(model_.selected(), i == 1 ? render::Compositing::Mip : render::Compositing::Dvr);
  });
  layout->addWidget(matBox);

  auto* clipBox = new QGroupBox("Clip planes (object space)");
  auto* clipLayout = new QVBoxLayout(clipBox);
  clips_ = new QListWidget;
  clips_->setObjectName("clipPlanes");
  clips_->setMaximumHeight(80);
  clipLayout->addWidget(clips_);
  auto* clipRow = new QHBoxLayout;
  for (int axis = 0; axis < 3; ++axis) {
    auto* b = new QPushButton(QString("+ %1").arg(QChar("xyz"[axis])));
    b->setToolTip(QString("Add a plane through the object's centre with its normal along %1").arg(QChar("xyz"[axis])));
    connect(b, &QPushButton::clicked, this, [this, axis] { addClipPlane(axis); });
    clipRow->addWidget(b);
  }
  auto* flip = new QPushButton("Flip");
  auto* removeClip = new QPushButton("Remove");
  clipRow->addWidget(flip);
  clipRow->addWidget(removeClip);
  clipLayout->addLayout(clipRow);
  clipOffset_ = spin(-5000.0, 5000.0, 1.0, 1, " mm");
  clipOffset_->setKeyboardTracking(true);
  auto* offsetRow = new QFormLayout;
  offsetRow->addRow("Offset", clipOffset_);
  // The normal as two angles: a plane turns about the data's centre, keeping its distance from it.
  const QString degree = QString::fromUtf8("\u00b0");
  clipAzimuth_ = spin(-180.0, 180.0, 5.0, 1, degree);
  clipAzimuth_->setWrapping(true);
  clipAzimuth_->setToolTip("Direction of the normal in the x-y plane, from +x towards +y");
  clipElevation_ = spin(-90.0, 90.0, 5.0, 1, degree);
  clipElevation_->setToolTip("Tilt of the normal from the x-y plane towards +z");
  auto* angleRow = new QHBoxLayout;
  angleRow->addWidget(clipAzimuth_);
  angleRow->addWidget(new QLabel("elevation"));
  angleRow->addWidget(clipElevation_);
  offsetRow->addRow("Normal azimuth", angleRow);
  clipLayout->addLayout(offsetRow);
  layout->addWidget(clipBox);

  auto* xfBox = new QGroupBox("Transform (translation in world mm)");
  auto* xfForm = new QFormLayout(xfBox);
  for (int a = 0; a < 3; ++a) {
    translate_[a] = spin(-10000.0, 10000.0, 1.0, 2, " mm");
    xfForm->addRow(QString("Translate %1").arg(QChar("xyz"[a])), translate_[a]);
    connect(translate_[a], &QDoubleSpinBox::valueChanged, this, [this] {
      if (syncing_ || model_.selected() < 0) return;
      dmat4 m = model_.object(model_.selected()).worldFromObject;
      m[3] = glm::dvec4(translate_[0]->value(), translate_[1]->value(), translate_[2]->value(), 1.0);
      model_.setWorldFromObject(model_.selected(), m);
      model_.endInteraction();
    });
  }
  auto* scaleRow = new QHBoxLayout;
  for (int a = 0; a < 3; ++a) {
    scale_[a] = spin(-1000.0, 1000.0, 0.05, 3);
    scale_[a]->setPrefix(QString("%1 ").arg(QChar("xyz"[a])));
    scale_[a]->setToolTip("Scale along the object's own axis, about the centre of its data (a negative "
                          "value mirrors it, shown on z)");
    scaleRow->addWidget(scale_[a]);
    connect(scale_[a], &QDoubleSpinBox::valueChanged, this, [this, a](double value) {
      if (syncing_ || model_.selected() < 0) return;
      tryEdit([&] {
        // The other axes as the model has them (the fields round them to their decimals).
        dvec3 s = model_.objectScale(model_.selected());
        s[a] = value;
        model_.setObjectScale(model_.selected(), s);
      });
      model_.endInteraction();
    });
  }
  xfForm->addRow("Scale", scaleRow);
  auto* rotateRow = new QHBoxLayout;
  auto* rotateAxis = new QComboBox;
  rotateAxis->addItems({"about x", "about y", "about z"});
  rotateAxis->setCurrentIndex(2);
  auto* rotateDegrees = spin(-360.0, 360.0, 5.0, 1, QString::fromUtf8("\u00b0"));
  rotateDegrees->setValue(15.0);
  auto* rotateButton = new QPushButton("Rotate");
  rotateRow->addWidget(rotateAxis);
  rotateRow->addWidget(rotateDegrees);
  rotateRow->addWidget(rotateButton);
  xfForm->addRow("Turn", rotateRow);
  connect(rotateButton, &QPushButton::clicked, this,
          [this, rotateAxis, rotateDegrees] { rotate(rotateAxis->currentIndex(), rotateDegrees->value()); });
  auto* reset = new QPushButton("Reset transform");
  xfForm->addRow(reset);
  layout->addWidget(xfBox);
  error_ = new QLabel;
  error_->setObjectName("propertiesError");
  error_->setWordWrap(true);
  error_->setStyleSheet("color: #c0392b");
  layout->addWidget(error_);

  connect(region_, &QComboBox::currentIndexChanged, this, [this] {
    if (!syncing_) sync();
  });
  connect(addRegion, &QPushButton::clicked, this, [this] {
    if (model_.selected() < 0) return;
    try {
      const int r = model_.addRegion(model_.selected(), newLabel_->value());
      region_->setCurrentIndex(r + 1);
    } catch (const Error&) {
    }
  });
  connect(removeRegion, &QPushButton::clicked, this, [this] {
    if (model_.selected() >= 0 && region() != kObjectTransfer) model_.removeRegion(model_.selected(), region());
  });
  connect(apply, &QPushButton::clicked, this, [this] { applyPreset(preset_->currentText()); });
  connect(shading_, &QCheckBox::toggled, this, [this](bool on) {
    if (!syncing_ && model_.selected() >= 0) model_.setShading(model_.selected(), on);
  });
  connect(flip, &QPushButton::clicked, this, [this] {
    if (model_.selected() >= 0 && clips_->currentRow() >= 0) model_.flipClipPlane(model_.selected(), clips_->currentRow());
  });
  connect(removeClip, &QPushButton::clicked, this, [this] {
    if (model_.selected() >= 0 && clips_->currentRow() >= 0) model_.removeClipPlane(model_.selected(), clips_->currentRow());
  });
  connect(clips_, &QListWidget::currentRowChanged, this, [this] {
    if (!syncing_) sync();
  });
  connect(clipOffset_, &QDoubleSpinBox::valueChanged, this, [this](double v) {
    if (syncing_ || model_.selected() < 0 || clips_->currentRow() < 0) return;
    render::ClipPlane c = model_.object(model_.selected()).clipPlanes[std::size_t(clips_->currentRow())];
    c.offset = v * glm::length(c.normal);  // shown in mm along the unit normal
    model_.setClipPlane(model_.selected(), clips_->currentRow(), c);  // spinning merges into one step
  });
  for (QDoubleSpinBox* angle : {clipAzimuth_, clipElevation_})
    connect(angle, &QDoubleSpinBox::valueChanged, this, [this] {
      if (syncing_ || model_.selected() < 0 || clips_->currentRow() < 0) return;
      tryEdit([this] {
        model_.setClipPlaneNormal(model_.selected(), clips_->currentRow(),
                                  normalFromAngles(clipAzimuth_->value(), clipElevation_->value()));
      });  // spinning merges into one step
    });
  connect(reset, &QPushButton::clicked, this, [this] {
    if (model_.selected() >= 0) model_.setWorldFromObject(model_.selected(), dmat4(1.0));
    model_.endInteraction();
  });
  model_.onChanged([this] { sync(); });
  sync();
}

void PropertiesPanel::tryEdit(const std::function<void()>& edit) {
  try {
    edit();
    error_->clear();
  } catch (const Error& e) {
    error_->setText(QString::fromStdString(e.what()));
    sync();  // the fields show the model again
  }
}

int PropertiesPanel::region() const {
  const int r = region_->currentIndex() - 1;
  return r < 0 ? kObjectTransfer : r;
}

void PropertiesPanel::applyPreset(const QString& name) {
  const int i = model_.selected();
  if (i < 0) return;
  const auto& o = model_.object(i);
  const auto& meta = o.source->volume().metadata;
  // PET presets are in SUV: a volume in Bq/ml is classified through its SUV factor.
  const bool suvValues = QString::fromStdString(meta.valueUnit).compare("SUV", Qt::CaseInsensitive) == 0;
  const double factor = !suvValues && meta.suvFactor && *meta.suvFactor > 0.0 ? *meta.suvFactor : 1.0;
  model_.setTransfer(i, region(), makePreset(name.toStdString(), histogramOf(*o.source), factor));
}

void PropertiesPanel::rotate(int axis, double degrees) {
  const int i = model_.selected();
  if (i < 0) return;
  const auto& o = model_.object(i);
  const Volume& v = o.source->volume();
  const dvec3 centre = transformPoint(o.worldFromVoxel(), (dvec3(v.dims()) - 1.0) * 0.5);
  dvec3 a(0.0);
  a[axis] = 1.0;
  model_.setWorldFromObject(i, translation(centre) * rotation(a, degrees) * translation(-centre) * o.worldFromObject);
  model_.endInteraction();
}

void PropertiesPanel::addClipPlane(int axis) {
  const int i = model_.selected();
  if (i < 0) return;
  const Volume& v = model_.object(i).source->volume();
  const dvec3 centre = transformPoint(v.worldFromVoxel(), (dvec3(v.dims()) - 1.0) * 0.5);
  dvec3 n(0.0);
  n[axis] = 1.0;
  const int p = model_.addClipPlane(i, {n, glm::dot(n, centre)});
  clips_->setCurrentRow(p);
}

void PropertiesPanel::sync() {
  syncing_ = true;
  const int i = model_.selected();
  setEnabled(i >= 0);
  if (i < 0) {
    title_->setText("No object selected");
    editor_->setTarget(-1, kObjectTransfer);
    shownObject_ = -1;
    syncing_ = false;
    return;
  }
  const auto& o = model_.object(i);
  title_->setText(QString::fromStdString(o.id) + " (" + QString::fromStdString(o.source->volume().metadata.modality) +
                  ")");
  // Regions: "Object" then one entry per region.
  const int keepRegion = shownObject_ == i ? region_->currentIndex() : 0;
  region_->clear();
  region_->addItem("Object (unlisted labels)");
  for (const auto& r : o.regions) region_->addItem(QString("Region label %1").arg(r.label));
  region_->setCurrentIndex(std::clamp(keepRegion, 0, region_->count() - 1));
  newLabel_->setEnabled(o.source->labels() != nullptr);
  const int r = region();
  editor_->setTarget(i, r);
  if (shownObject_ != i) {
    preset_->clear();
    for (const auto& p : presetsFor(o.source->volume().metadata.modality)) preset_->addItem(QString::fromStdString(p.name));
  }
  const render::Material& m = r == kObjectTransfer ? o.material : o.regions[std::size_t(r)].material;
  material_[0]->setValue(m.ambient);
  material_[1]->setValue(m.diffuse);
  material_[2]->setValue(m.specular);
  material_[3]->setValue(m.shininess);
  shading_->setChecked(o.shading);
  compositing_->setCurrentIndex(o.compositing == render::Compositing::Mip ? 1 : 0);
  const int keepClip = shownObject_ == i ? clips_->currentRow() : -1;
  clips_->clear();
  for (const auto& c : o.clipPlanes)
    clips_->addItem(QString("n = (%1, %2, %3), d = %4")
                        .arg(c.normal.x, 0, 'g', 3)
                        .arg(c.normal.y, 0, 'g', 3)
                        .arg(c.normal.z, 0, 'g', 3)
                        .arg(c.offset, 0, 'f', 1));
  const int clip = std::min(keepClip < 0 ? int(o.clipPlanes.size()) - 1 : keepClip, int(o.clipPlanes.size()) - 1);
  clips_->setCurrentRow(clip);
  clipOffset_->setEnabled(clip >= 0);
  clipAzimuth_->setEnabled(clip >= 0);
  clipElevation_->setEnabled(clip >= 0);
  if (clip >= 0) {
    const auto& c = o.clipPlanes[std::size_t(clip)];
    clipOffset_->setValue(c.offset / glm::length(c.normal));
    const glm::dvec2 angles = anglesOfNormal(c.normal);
    // At the poles the azimuth is free: keep the one being edited.
    if (std::hypot(c.normal.x, c.normal.y) > 1e-9 * glm::length(c.normal)) clipAzimuth_->setValue(angles.x);
    clipElevation_->setValue(angles.y);
  }
  for (int a = 0; a < 3; ++a) translate_[a]->setValue(o.worldFromObject[3][a]);
  const dvec3 scale = model_.objectScale(i);
  for (int a = 0; a < 3; ++a) scale_[a]->setValue(scale[a]);
  shownObject_ = i;
  syncing_ = false;
}

}  // namespace vobj::gui
