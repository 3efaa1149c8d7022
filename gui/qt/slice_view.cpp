#include "slice_view.h"

#include <QMouseEvent>
#include <QPainter>
#include <QWheelEvent>
#include <QtConcurrent/QtConcurrent>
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

bool sameGeometry(const SliceGeometry& a, const SliceGeometry& b) {
  return a.origin == b.origin && a.right == b.right && a.down == b.down && a.width == b.width && a.height == b.height;
}
bool samePlacement(const std::optional<render::VObject>& a, const std::optional<render::VObject>& b) {
  if (a.has_value() != b.has_value()) return false;
  return !a || (a->source == b->source && a->worldFromObject == b->worldFromObject);
}
}  // namespace

bool SliceRequest::sameSamples(const SliceRequest& other) const {
  return sameGeometry(geometry, other.geometry) && samePlacement(base, other.base) &&
         samePlacement(overlay, other.overlay);
}

SliceSamples sampleRequest(const SliceRequest& request) {
  SliceSamples s{request, {}, {}};
  if (request.base) s.base = sampleSlice(*request.base, request.geometry);
  if (request.overlay) s.overlay = sampleSlice(*request.overlay, request.geometry);
  return s;
}

QImage colourSlice(const SliceSamples& s, const WindowLevel& wl, double overlayOpacity) {
  const SliceGeometry& g = s.request.geometry;
  QImage image(g.width, g.height, QImage::Format_ARGB32);
  image.fill(Qt::black);
  if (!s.base.empty()) {
    for (int j = 0; j < g.height; ++j) {
      auto* row = reinterpret_cast<QRgb*>(image.scanLine(j));
      for (int i = 0; i < g.width; ++i) {
        const float x = s.base[std::size_t(j) * std::size_t(g.width) + std::size_t(i)];
        if (std::isnan(x)) continue;
        const int grey = int(std::lround(255.0 * wl.grey(x)));
        row[i] = qRgb(grey, grey, grey);
      }
    }
  }
  if (!s.overlay.empty()) {
    // Hot iron over SUV 0..10 when the series has an SUV factor, else over its value range.
    const auto& m = s.request.overlay->source->volume().metadata;
    double scale = 0.1;
    if (m.valueUnit != "SUV" && m.suvFactor && *m.suvFactor > 0.0) {
      scale = *m.suvFactor / 10.0;
    } else if (m.valueUnit != "SUV" && !m.suvFactor) {
      double hiValue = 0.0;
      for (float x : s.overlay)
        if (!std::isnan(x)) hiValue = std::max(hiValue, double(x));
      scale = hiValue > 0.0 ? 1.0 / hiValue : 1.0;
    }
    QImage layer(g.width, g.height, QImage::Format_ARGB32);
    layer.fill(Qt::transparent);
    for (int j = 0; j < g.height; ++j) {
      auto* row = reinterpret_cast<QRgb*>(layer.scanLine(j));
      for (int i = 0; i < g.width; ++i) {
        const float x = s.overlay[std::size_t(j) * std::size_t(g.width) + std::size_t(i)];
        if (std::isnan(x)) continue;
        const double t = double(x) * scale;
        // Below SUV 1.5 (blood, muscle) see-through, fully coloured from SUV 4 (lesions) up.
        row[i] = hotIron(t, overlayOpacity * std::clamp((t - 0.15) * 4.0, 0.0, 1.0));
      }
    }
    QPainter p(&image);
    p.drawImage(0, 0, layer);
  }
  return image;
}

SliceView::SliceView(ViewModel& model, SliceAxis axis, QWidget* parent) : QWidget(parent), model_(model), axis_(axis) {
  setObjectName(axis == SliceAxis::Axial ? "axial" : axis == SliceAxis::Coronal ? "coronal" : "sagittal");
  setMinimumSize(96, 96);
  setMouseTracking(true);
  connect(&worker_, &QFutureWatcher<SliceSamples>::finished, this, &SliceView::samplesArrived);
  model_.onChanged([this] { refresh(); });
}

SliceView::~SliceView() { worker_.waitForFinished(); }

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

SliceRequest SliceView::request() const {
  const auto [lo, hi] = model_.visibleBounds();
  SliceRequest r;
  r.geometry = sliceGeometry(axis_, model_.cursor(), lo, hi, std::max(1, width()), std::max(1, height()));
  if (const int b = baseObject(); b >= 0) r.base = model_.object(b);
  if (const int o = overlayObject(); o >= 0) r.overlay = model_.object(o);
  return r;
}

bool SliceView::busy() const { return sampling_ || !shown_ || !shown_->request.sameSamples(request()); }

QImage SliceView::synchronousImage() const {
  return colourSlice(sampleRequest(request()), model_.windowLevel(), model_.overlayOpacity());
}

void SliceView::refresh() {
  SliceRequest r = request();
  if (shown_ && shown_->request.sameSamples(r)) {
    // Same plane and objects: a new window/level or opacity recolours what is there.
    shown_->request = std::move(r);
    image_ = colourSlice(*shown_, model_.windowLevel(), model_.overlayOpacity());
    update();
    return;
  }
  // The latest request wins: samplesArrived() asks again for whatever is current by then.
  if (!sampling_) startSampling(std::move(r));
}

void SliceView::startSampling(SliceRequest r) {
  sampling_ = true;
  worker_.setFuture(QtConcurrent::run([r = std::move(r)] { return sampleRequest(r); }));
}

void SliceView::samplesArrived() {
  sampling_ = false;
  shown_ = worker_.result();
  image_ = colourSlice(*shown_, model_.windowLevel(), model_.overlayOpacity());
  update();
  emit imageShown();
  SliceRequest r = request();
  if (!shown_->request.sameSamples(r)) startSampling(std::move(r));
}

dvec3 SliceView::worldAt(const QPointF& p) const { return geometry().worldAt(p.x() - 0.5, p.y() - 0.5); }

QString SliceView::valueAt(const QPointF& p) const {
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
  p.fillRect(rect(), Qt::black);
  if (!image_.isNull()) p.drawImage(0, 0, image_);
  // Crosshair at the cursor.
  const glm::dvec2 c = geometry().pixelOf(model_.cursor());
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

void SliceView::wheelEvent(QWheelEvent* e) {
  // One notch moves the plane by one pixel of the view along its world axis: towards the head
  // (axial), the back (coronal) or the patient's left (sagittal) for a notch away from the user.
  dvec3 normal(0.0);
  normal[axis_ == SliceAxis::Axial ? 2 : axis_ == SliceAxis::Coronal ? 1 : 0] = 1.0;
  const double steps = e->angleDelta().y() / 120.0;
  model_.setCursor(model_.cursor() + steps * glm::length(geometry().right) * normal);
}

void SliceView::resizeEvent(QResizeEvent*) { refresh(); }

}  // namespace vobj::gui
