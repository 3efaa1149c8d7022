#include "transfer_editor.h"

#include <QColorDialog>
#include <QMouseEvent>
#include <QPainter>
#include <QPainterPath>
#include <algorithm>

#include "vobj/gui/presets.h"

namespace vobj::gui {

TransferEditor::TransferEditor(ViewModel& model, QWidget* parent) : QWidget(parent), model_(model) {
  setObjectName("transferEditor");
  setMouseTracking(false);
}

void TransferEditor::setTarget(int index, int region) {
  index_ = index;
  region_ = region;
  dragging_ = -1;
  update();
}

const render::TransferFunction* TransferEditor::function() const {
  if (index_ < 0 || index_ >= model_.objectCount()) return nullptr;
  const auto& o = model_.object(index_);
  if (region_ != kObjectTransfer && (region_ < 0 || region_ >= int(o.regions.size()))) return nullptr;
  return &model_.transfer(index_, region_);
}

std::pair<double, double> TransferEditor::valueRange() const {
  const render::TransferFunction* tf = function();
  if (!tf) return {0.0, 1.0};
  const Histogram& h = histogramOf(*model_.object(index_).source);
  double lo = h.lo, hi = h.hi;
  for (const auto& p : tf->points()) {
    lo = std::min(lo, double(p.value));
    hi = std::max(hi, double(p.value));
  }
  if (!(hi > lo)) hi = lo + 1.0;
  return {lo, hi};
}

QRectF TransferEditor::plotRect() const { return QRectF(rect()).adjusted(6, 6, -6, -6); }

QPointF TransferEditor::pointPosition(int point) const {
  const render::TransferFunction* tf = function();
  if (!tf || point < 0 || point >= int(tf->points().size())) return {};
  const auto [lo, hi] = valueRange();
  const QRectF r = plotRect();
  const auto& p = tf->points()[std::size_t(point)];
  return {r.left() + (p.value - lo) / (hi - lo) * r.width(), r.bottom() - double(p.alpha) * r.height()};
}

std::pair<float, float> TransferEditor::valueAt(const QPointF& pos) const {
  const auto [lo, hi] = valueRange();
  const QRectF r = plotRect();
  const double x = std::clamp((pos.x() - r.left()) / r.width(), 0.0, 1.0);
  const double y = std::clamp((r.bottom() - pos.y()) / r.height(), 0.0, 1.0);
  return {float(lo + x * (hi - lo)), float(y)};
}

int TransferEditor::pointNear(const QPointF& pos) const {
  const render::TransferFunction* tf = function();
  if (!tf) return -1;
  int best = -1;
  double bestD = 7.0;
  for (int i = 0; i < int(tf->points().size()); ++i) {
    const QPointF d = pointPosition(i) - pos;
    const double dist = std::hypot(d.x(), d.y());
    if (dist <= bestD) {
      bestD = dist;
      best = i;
    }
  }
  return best;
}

void TransferEditor::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.fillRect(rect(), QColor(30, 30, 34));
  const render::TransferFunction* tf = function();
  if (!tf) return;
  const QRectF r = plotRect();
  // Histogram, log scale: CT and PET histograms are dominated by air and background.
  const Histogram& h = histogramOf(*model_.object(index_).source);
  const auto [lo, hi] = valueRange();
  const auto logs = h.logScaled();
  if (!logs.empty() && h.hi > h.lo) {
    p.setPen(Qt::NoPen);
    p.setBrush(QColor(90, 90, 100));
    const double binW = (h.hi - h.lo) / double(logs.size());
    for (std::size_t i = 0; i < logs.size(); ++i) {
      const double x0 = r.left() + (h.lo + binW * double(i) - lo) / (hi - lo) * r.width();
      const double x1 = r.left() + (h.lo + binW * double(i + 1) - lo) / (hi - lo) * r.width();
      const double y = r.bottom() - logs[i] * r.height();
      p.drawRect(QRectF(QPointF(x0, y), QPointF(std::max(x1, x0 + 1.0), r.bottom())));
    }
  }
  // Opacity curve and points.
  QPainterPath curve;
  for (int i = 0; i < int(tf->points().size()); ++i) {
    const QPointF q = pointPosition(i);
    if (i == 0) curve.moveTo(QPointF(r.left(), q.y()));  // the end points' opacity holds outside them
    curve.lineTo(q);
    if (i + 1 == int(tf->points().size())) curve.lineTo(QPointF(r.right(), q.y()));
  }
  p.setRenderHint(QPainter::Antialiasing, true);
  p.setPen(QPen(QColor(230, 230, 230), 1.5));
  p.setBrush(Qt::NoBrush);
  p.drawPath(curve);
  for (int i = 0; i < int(tf->points().size()); ++i) {
    const auto& tp = tf->points()[std::size_t(i)];
    p.setBrush(QColor::fromRgbF(tp.rgb.r, tp.rgb.g, tp.rgb.b));
    p.setPen(QPen(i == dragging_ ? Qt::yellow : Qt::white, 1.5));
    p.drawEllipse(pointPosition(i), 5.0, 5.0);
  }
}

void TransferEditor::mousePressEvent(QMouseEvent* e) {
  const int near = pointNear(e->position());
  if (near < 0) return;
  if (e->button() == Qt::RightButton) {
    model_.removeTransferPoint(index_, region_, near);
    return;
  }
  dragging_ = near;
  update();
}

void TransferEditor::mouseMoveEvent(QMouseEvent* e) {
  const render::TransferFunction* tf = function();
  if (dragging_ < 0 || !tf || dragging_ >= int(tf->points().size())) return;
  render::TransferPoint p = tf->points()[std::size_t(dragging_)];
  std::tie(p.value, p.alpha) = valueAt(e->position());
  dragging_ = model_.setTransferPoint(index_, region_, dragging_, p);
}

void TransferEditor::mouseReleaseEvent(QMouseEvent*) {
  dragging_ = -1;
  model_.endInteraction();
  update();
}

void TransferEditor::mouseDoubleClickEvent(QMouseEvent* e) {
  const render::TransferFunction* tf = function();
  if (!tf) return;
  const int near = pointNear(e->position());
  if (near >= 0) {
    render::TransferPoint p = tf->points()[std::size_t(near)];
    const QColor c = QColorDialog::getColor(QColor::fromRgbF(p.rgb.r, p.rgb.g, p.rgb.b), this, "Point colour");
    if (!c.isValid()) return;
    p.rgb = {float(c.redF()), float(c.greenF()), float(c.blueF())};
    model_.setTransferPoint(index_, region_, near, p);
    model_.endInteraction();
    return;
  }
  const auto [value, alpha] = valueAt(e->position());
  const glm::vec4 here = tf->evaluate(value);  // the new point keeps the colour the curve has there
  model_.addTransferPoint(index_, region_, {value, glm::vec3(here), alpha});
}

}  // namespace vobj::gui
