#pragma once
// One slice view (axial, coronal or sagittal) through the view-model's cursor: the first visible
// object that is not PET in greyscale with the model's window/level, the first visible PET object
// over it in hot-iron colours with the model's overlay opacity, and the crosshair. A click or a
// left drag moves the cursor (all views follow); a right drag changes window (horizontal) and
// level (vertical), one undo step per drag. The value under the mouse is reported in its unit.
#include <QImage>
#include <QWidget>

#include "vobj/gui/slice.h"
#include "vobj/gui/view_model.h"

namespace vobj::gui {

class SliceView : public QWidget {
  Q_OBJECT
 public:
  SliceView(ViewModel& model, SliceAxis axis, QWidget* parent = nullptr);
  SliceAxis axis() const { return axis_; }
  // The image shown (rebuilt on every change of the model), and its geometry.
  const QImage& image();
  const SliceGeometry& geometry();
  // Indices of the objects shown: base (greyscale) and overlay (PET), -1 when none.
  int baseObject() const;
  int overlayObject() const;
  // What the mouse at widget position `p` points at, as text ("CT -40 HU; PT SUV 2.10").
  QString valueAt(const QPointF& p);
  QSize sizeHint() const override { return {256, 256}; }

 signals:
  void hovered(const QString& text);

 protected:
  void paintEvent(QPaintEvent*) override;
  void mousePressEvent(QMouseEvent*) override;
  void mouseMoveEvent(QMouseEvent*) override;
  void mouseReleaseEvent(QMouseEvent*) override;
  void resizeEvent(QResizeEvent*) override;

 private:
  void rebuild();
  dvec3 worldAt(const QPointF& p);
  ViewModel& model_;
  SliceAxis axis_;
  QImage image_;
  SliceGeometry geometry_;
  bool stale_ = true;
  Qt::MouseButton button_ = Qt::NoButton;
  QPointF last_;
};

}  // namespace vobj::gui
