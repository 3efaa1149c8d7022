#pragma once
// Transfer-function editor: the source's value histogram on a log scale behind the function's
// opacity curve; control points coloured by their colour. Drag a point to move it (value and
// opacity; one undo step per drag), double-click empty space to add a point, double-click a point
// to choose its colour, right-click a point to remove it.
#include <QWidget>

#include "vobj/gui/view_model.h"

namespace vobj::gui {

class TransferEditor : public QWidget {
  Q_OBJECT
 public:
  explicit TransferEditor(ViewModel& model, QWidget* parent = nullptr);
  // The function edited: of object `index` (-1: none) and region (kObjectTransfer: the object's own).
  void setTarget(int index, int region);
  int objectIndex() const { return index_; }
  int region() const { return region_; }
  // The value range shown on the x axis: the histogram's, widened to every control point.
  std::pair<double, double> valueRange() const;
  // Widget position of a control point, and the point (value, opacity) at a widget position.
  QPointF pointPosition(int point) const;
  std::pair<float, float> valueAt(const QPointF& position) const;
  int pointNear(const QPointF& position) const;  // -1 when no point is within a few pixels
  QSize sizeHint() const override { return {320, 160}; }
  QSize minimumSizeHint() const override { return {160, 100}; }

 protected:
  void paintEvent(QPaintEvent*) override;
  void mousePressEvent(QMouseEvent*) override;
  void mouseMoveEvent(QMouseEvent*) override;
  void mouseReleaseEvent(QMouseEvent*) override;
  void mouseDoubleClickEvent(QMouseEvent*) override;

 private:
  const render::TransferFunction* function() const;
  QRectF plotRect() const;
  ViewModel& model_;
  int index_ = -1;
  int region_ = kObjectTransfer;
  int dragging_ = -1;
};

}  // namespace vobj::gui
