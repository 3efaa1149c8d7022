#pragma once
// The 3D view: shows the view-model's scene, rendered off the GUI thread. While the user drags,
// frames are rendered at a reduced resolution; a full-resolution frame follows when they stop.
// Left drag orbits, right or middle drag pans, the wheel zooms; Shift + left drag moves the
// selected object in the view plane and Ctrl + left drag its last clip plane along its normal
// (each drag one undo step).
#include <QElapsedTimer>
#include <QFutureWatcher>
#include <QImage>
#include <QPoint>
#include <QWidget>
#include <memory>
#include <string>

#include "vobj/gui/view_model.h"
#include "vobj/render/image.h"
#include "vobj/render/kernels.h"
#include "vobj/render/renderer.h"

namespace vobj::gui {

struct FrameResult {
  QImage image;
  render::RenderStats stats;
  std::uint64_t revision = 0;
  bool interactive = false;
  QString error;
};

// The image as the PNG writer stores it (render::toRgba8: the premultiplied float image composited
// over the background, then straight, not premultiplied, 8-bit RGBA), in a QImage of the matching
// straight format (Format_RGBA8888), so the view and a saved PNG show the same pixels.
QImage toQImage(const render::Image& image, const glm::vec4& background);

class RenderView : public QWidget {
  Q_OBJECT
 public:
  explicit RenderView(ViewModel& model, QWidget* parent = nullptr);
  ~RenderView() override;

  void setRenderer(const std::string& name);
  const std::string& rendererName() const { return renderer_; }
  // Renders the current scene at the widget's size on the calling thread and shows it.
  void renderNow();
  const QImage& image() const { return image_; }
  const render::RenderStats& lastStats() const { return stats_; }
  // The orientation marker (patient axes L, P, S) drawn over the image (not into it: --screenshot
  // and Export image save the rendered pixels alone).
  void setOrientationMarker(bool on) {
    showMarker_ = on;
    update();
  }
  QSize sizeHint() const override { return {640, 640}; }

 signals:
  void frameShown(double milliseconds, bool interactive);
  void renderFailed(const QString& message);

 protected:
  void paintEvent(QPaintEvent*) override;
  void resizeEvent(QResizeEvent*) override;
  void mousePressEvent(QMouseEvent*) override;
  void mouseMoveEvent(QMouseEvent*) override;
  void mouseReleaseEvent(QMouseEvent*) override;
  void wheelEvent(QWheelEvent*) override;

 private:
  void requestFrame(bool interactive);
  double mmPerPixel() const;  // world mm per widget pixel at the target's depth
  void startFrame();
  void frameDone();
  static FrameResult renderScene(render::Renderer& renderer, const render::Scene& scene, std::uint64_t revision,
                                 bool interactive);

  ViewModel& model_;
  std::string renderer_;
  // One renderer for every frame, so that what it derives and caches (visibility per transfer
  // function and clip planes) is not rebuilt when only the camera or a transform changes. Frames
  // never overlap (renderNow() waits for the running one), so one thread uses it at a time; a
  // frame still running when the renderer is switched keeps its own.
  std::shared_ptr<render::Renderer> instance_;
  QImage image_;
  render::RenderStats stats_;
  QFutureWatcher<FrameResult> watcher_;
  bool pending_ = false;
  bool pendingInteractive_ = false;
  bool dragging_ = false;
  Qt::MouseButton dragButton_ = Qt::NoButton;
  Qt::KeyboardModifiers dragModifiers_;
  QPoint lastMouse_;
  int interactiveDivisor_ = 3;
  std::uint64_t seenRevision_ = ~std::uint64_t(0);
  bool showMarker_ = true;
};

}  // namespace vobj::gui
