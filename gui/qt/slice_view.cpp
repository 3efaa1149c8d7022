#include "slice_view.h"

#include <QMouseEvent>
#include <QPainter>
#include <cmath>

namespace vobj::gui {

namespace {
bool isPet(const render::VObject& o) { return o.source && o.source->volume().metadata.modality == "PT"; }

// Hot iron over [0, 1]: black, red, yellow, white.
QRgb hotIron(double t, double alpha) {
  t = std::clamp(t, 0.0, 1.0);
  const double r = std::clamp(3.0 * t, 0.0, 1.0), g = std::clamp(3.0 * t - 1.0, 0.0, 1.0),
               b = std::clamp(3.0 * t - 2.0, 0.0, 1.0);
  return qRgba(int(255 * r), int(255 * g), int(255 * b), int(255 * alpha));
}
}  // namespace

SliceView::SliceView(ViewModel& model, SliceAxis axis, QWidget* parent) : QWidget(parent), model_(model), axis_(axis) {
  setObjectName(axis == SliceAxis::Axial ? "axial" : axis == SliceAxis::Coronal ? "coronal" : "sagittal");
  setMinimumSize(96, 96);
  setMouseTracking(true);
  model_.onChanged([this] {
    stale_ = true;
    update();
  });
}

int SliceView::baseObject() const {
  for (int i = 0; i < model_.objectCount(); ++i)
    if (model_.object(i).visible && !isPet(model_.object(i))) return i;
  for (int i = 0; i < model_.objectCount(); ++i)
    if (model_.object(i).visible) return i;
  return -1;
}

int SliceView::overlayObject() const {
  const int base = baseObject();
  for (int i = 0; i < model_.objectCount(); ++i)
    if (i != base && model_.object(i).visible && isPet(model_.object(i))) return i;
  return -1;
}

const SliceGeometry& SliceView::geometry() {
  if (stale_) rebuild();
  return geometry_;
}

const QImage& SliceView::image() {
  if (stale_) rebuild();
  return image_;
}

void SliceView::rebuild() {
  stale_ = false;
  const auto [lo, hi] = model_.visibleBounds();
  geometry_ = sliceGeometry(axis_, model_.cursor(), lo, hi, std::max(1, width()), std::max(1, height()));
  image_ = QImage(geometry_.width, geometry_.height, QImage::Format_ARGB32);
  image_.fill(Qt::black);
  const int base = baseObject(), overlay = overlayObject();
  if (base >= 0) {
    const std::vector<float> v = sampleSlice(model_.object(base), geometry_);
    const WindowLevel& wl = model_.windowLevel();
    for (int j = 0; j < geometry_.height; ++j) {
      auto* row = reinterpret_cast<QRgb*>(image_.scanLine(j));
      for (int i = 0; i < geometry_.width; ++i) {
        const float x = v[std::size_t(j) * std::size_t(geometry_.width) + std::size_t(i)];
        if (std::isnan(x)) continue;
        const int g = int(std::lround(255.0 * wl.grey(x)));
        row[i] = qRgb(g, g, g);
      }
    }
  }
  if (overlay >= 0) {
    const auto& o = model_.object(overlay);
    const std::vector<float> v = sampleSlice(o, geometry_);
    // Hot iron over SUV 0..10 when the series has an SUV factor, else over its value range.
    const auto& m = o.source->volume().metadata;
    double scale = 0.1;
    if (m.valueUnit != "SUV" && m.suvFactor && *m.suvFactor > 0.0) scale = *m.suvFactor / 10.0;
    else if (m.valueUnit != "SUV" && !m.suvFactor) {
      double hiValue = 0.0;
      for (float x : v)
        if (!std::isnan(x)) hiValue = std::max(hiValue, double(x));
      scale = hiValue > 0.0 ? 1.0 / hiValue : 1.0;
    }
    const double a = model_.overlayOpacity();
    QPainter p(&image_);
    QImage layer(geometry_.width, geometry_.height, QImage::Format_ARGB32);
    layer.fill(Qt::transparent);
    for (int j = 0; j < geometry_.height; ++j) {
      auto* row = reinterpret_cast<QRgb*>(layer.scanLine(j));
      for (int i = 0; i < geometry_.width; ++i) {
        const float x = v[std::size_t(j) * std::size_t(geometry_.width) + std::size_t(i)];
        if (std::isnan(x)) continue;
        const double t = double(x) * scale;
        // Below SUV 1.5 (blood, muscle) see-through, fully coloured from SUV 4 (lesions) up.
        row[i] = hotIron(t, a * std::clamp((t - 0.15) * 4.0, 0.0, 1.0));
      }
    }
    p.drawImage(0, 0, layer);
  }
}

dvec3 SliceView::worldAt(const QPointF& p) { return geometry().worldAt(p.x() - 0.5, p.y() - 0.5); }

QString SliceView::valueAt(const QPointF& p) {
  const dvec3 w = worldAt(p);
  QString text = QString("(%1, %2, %3) mm").arg(w.x, 0, 'f', 1).arg(w.y, 0, 'f', 1).arg(w.z, 0, 'f', 1);
  for (int i : {baseObject(), overlayObject()}) {
    if (i < 0) continue;
    const auto& o = model_.object(i);
    text += QString("; %1 %2").arg(QString::fromStdString(o.id),
                                   QString::fromStdString(describeValue(o.source->volume(), sampleValue(o, w))));
  }
  return text;
}

void SliceView::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.drawImage(0, 0, image());
  // Crosshair at the cursor.
  const glm::dvec2 c = geometry_.pixelOf(model_.cursor());
  p.setPen(QPen(QColor(80, 200, 255, 180), 1));
  p.drawLine(QPointF(c.x + 0.5, 0), QPointF(c.x + 0.5, height()));
  p.drawLine(QPointF(0, c.y + 0.5), QPointF(width(), c.y + 0.5));
  p.setPen(Qt::white);
  const char* names[] = {"Axial", "Coronal", "Sagittal"};
  p.drawText(QPointF(4, 14), names[int(axis_)]);
  const WindowLevel& wl = model_.windowLevel();
  p.drawText(QPointF(4, height() - 6), QString("W %1 L %2").arg(wl.window, 0, 'f', 0).arg(wl.level, 0, 'f', 0));
}

void SliceView::mousePressEvent(QMouseEvent* e) {
  button_ = e->button();
  last_ = e->position();
  if (button_ == Qt::LeftButton) model_.setCursor(worldAt(e->position()));
}

void SliceView::mouseMoveEvent(QMouseEvent* e) {
  emit hovered(valueAt(e->position()));
  if (button_ == Qt::LeftButton) {
    model_.setCursor(worldAt(e->position()));
  } else if (button_ == Qt::RightButton) {
    const QPointF d = e->position() - last_;
    last_ = e->position();
    WindowLevel wl = model_.windowLevel();
    wl.window = std::max(1.0, wl.window * std::pow(1.01, d.x()));
    wl.level -= d.y() * std::max(1.0, wl.window / 200.0);
    model_.setWindowLevel(wl);
  }
}

void SliceView::mouseReleaseEvent(QMouseEvent*) {
  button_ = Qt::NoButton;
  model_.endInteraction();
}

void SliceView::resizeEvent(QResizeEvent*) { stale_ = true; }

}  // namespace vobj::gui
