#pragma once
// One slice view (axial, coronal or sagittal) through the view-model's cursor: the first visible
// object that is not PET in greyscale with the model's window/level, the first visible PET object
// over it in hot-iron colours with the model's overlay opacity, and the crosshair. A click or a
// left drag moves the cursor (all views follow), the wheel steps the plane along its normal; a
// right drag changes window (horizontal) and level (vertical), one undo step per drag. The value
// under the mouse is reported in its unit.
//
// Resampling the volumes on the plane runs in a worker, so moving the cursor or the slice slider
// never waits for it: while one plane is sampled, later requests wait and only the latest is
// sampled next (the ones in between are skipped). Window/level and overlay opacity only recolour
// the samples shown, on the GUI thread.
#include <QFutureWatcher>
#include <QImage>
#include <QWidget>
#include <optional>
#include <vector>

#include "vobj/gui/slice.h"
#include "vobj/gui/view_model.h"

namespace vobj::gui {

// What a slice image is sampled from: its plane and copies of the objects shown (the worker reads
// them while the document moves on; their voxels are shared and immutable).
struct SliceRequest {
  SliceGeometry geometry;
  std::optional<render::VObject> base, overlay;
  // Same plane and same objects at the same place: the samples of one serve the other.
  bool sameSamples(const SliceRequest& other) const;
};
struct SliceSamples {
  SliceRequest request;
  std::vector<float> base, overlay;  // sampleSlice of each, empty when there is none
};
// sampleSlice of the request's objects (any thread).
SliceSamples sampleRequest(const SliceRequest& request);
// The image of samples with a window/level for the greyscale and the overlay's opacity.
QImage colourSlice(const SliceSamples& samples, const WindowLevel& wl, double overlayOpacity);

class SliceView : public QWidget {
  Q_OBJECT
 public:
  SliceView(ViewModel& model, SliceAxis axis, QWidget* parent = nullptr);
  ~SliceView() override;  // waits for the plane being sampled
  SliceAxis axis() const { return axis_; }
  // The image shown: the latest samples that have arrived, in the model's window/level. It lags
  // the document while busy().
  const QImage& image() const { return image_; }
  // True until the image shown is the document's current plane.
  bool busy() const;
  // The image of the current plane sampled on the calling thread (what image() becomes).
  QImage synchronousImage() const;
  // The current plane's geometry (the mouse and the crosshair use it).
  SliceGeometry geometry() const { return request().geometry; }
  // Indices of the objects shown: base (greyscale) and overlay (PET), -1 when none.
  int baseObject() const;
  int overlayObject() const;
  // What the mouse at widget position `p` points at, as text ("CT -40 HU; PT SUV 2.10").
  QString valueAt(const QPointF& p) const;
  QSize sizeHint() const override { return {256, 256}; }

 signals:
  void hovered(const QString& text);
  // New samples are shown (image() changed).
  void imageShown();

 protected:
  void paintEvent(QPaintEvent*) override;
  void mousePressEvent(QMouseEvent*) override;
  void mouseMoveEvent(QMouseEvent*) override;
  void mouseReleaseEvent(QMouseEvent*) override;
  void wheelEvent(QWheelEvent*) override;
  void resizeEvent(QResizeEvent*) override;

 private:
  SliceRequest request() const;
  // After any change: recolours when the samples shown still hold, else asks the worker.
  void refresh();
  void startSampling(SliceRequest request);
  void samplesArrived();
  dvec3 worldAt(const QPointF& p) const;
  ViewModel& model_;
  SliceAxis axis_;
  QImage image_;
  std::optional<SliceSamples> shown_;
  QFutureWatcher<SliceSamples> worker_;
  bool sampling_ = false;  // a request is out and its samples have not been shown yet
  Qt::MouseButton button_ = Qt::NoButton;
  QPointF last_;
};

}  // namespace vobj::gui
