#pragma once
// The 3D view: shows the view-model's scene, rendered off the GUI thread. While the camera moves
// (a drag, the wheel) frames are rendered at a level of detail held to the scene's interaction
// budget (RenderSettings::interaction and interactionBudgetMs, InteractiveDetail in
// render/renderers/level_of_detail.h: coarser when frames take longer); a full frame follows when the
// mouse is released or the view has been still for the idle delay (setIdleDelayMs()). A full frame
// still running when the camera moves again is cancelled (Renderer::setCancelFlag) instead of awaited.
// Left drag orbits, right or middle drag pans, the wheel zooms; Shift + left drag moves the
// selected object in the view plane, Ctrl + left drag its last clip plane along its normal and
// Ctrl + Shift + left drag turns that plane about the data's centre (each drag one undo step).
#include <QElapsedTimer>
#include <QFutureWatcher>
#include <QImage>
#include <QPoint>
#include <QTimer>
#include <QWidget>
#include <atomic>
#include <memory>
#include <string>

#include "vobj/gui/view_model.h"
#include "vobj/render/image/image.h"
#include "vobj/render/kernels/shading.h"
#include "vobj/render/renderers/level_of_detail.h"
#include "vobj/render/renderers/render_stats.h"
#include "vobj/render/renderers/renderer.h"

namespace vobj::gui {

struct FrameResult {
  QImage image;
  render::RenderStats stats;
  std::uint64_t revision = 0;
  bool interactive = false;
  render::LevelOfDetail level;  // what an interactive frame was rendered at
  render::RenderSettings settings;  // the frame's size and interaction settings
  bool cancelled = false;  // given up for a newer camera (RenderCancelled): nothing to show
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
  // How long the camera must rest before the full frame follows a level-of-detail frame.
  void setIdleDelayMs(int ms) { idle_.setInterval(ms); }

 signals:
  // interactive: rendered at a level of detail (while the camera moves).
  void frameShown(double milliseconds, bool interactive);
  // A full frame was given up because the camera moved again.
  void frameCancelled();
  void renderFailed(const QString& message);

 protected:
  void paintEvent(QPaintEvent*) override;
  void resizeEvent(QResizeEvent*) override;
  void mousePressEvent(QMouseEvent*) override;
  void mouseMoveEvent(QMouseEvent*) override;
  void mouseReleaseEvent(QMouseEvent*) override;
  void wheelEvent(QWheelEvent*) override;

 private:
  // Moving: the camera is in motion (the scene's level of detail; a full frame once it rests).
  // Full: a full frame. Refine: a full frame unless one of this revision is shown or in flight
  // (the idle timer's, then the mouse's release).
  enum class Request { Moving, Full, Refine };
  void requestFrame(Request request);
  double mmPerPixel() const;  // world mm per widget pixel at the target's depth
  void startFrame();
  void frameDone();
  static FrameResult renderScene(render::Renderer& renderer, const render::Scene& scene,
                                 std::uint64_t revision, bool interactive, render::LevelOfDetail level);
  // detail_ set up for rs (started over when its size or interaction settings changed); false
  // when they are invalid.
  bool detailFor(const render::RenderSettings& rs);
  render::LevelOfDetail nextInteractiveLevel(const render::RenderSettings& rs);
  // A full frame of rs took ms: the first drag's first frame starts at a level that fits the budget.
  void fullFrameTook(const render::RenderSettings& rs, double ms);

  ViewModel& model_;
  std::string renderer_;
  // One renderer for every frame, so that what it derives and caches (visibility per transfer
  // function and clip planes) is not rebuilt when only the camera or a transform changes. Frames
  // never overlap (renderNow() waits for the running one), so one thread uses it at a time; a
  // frame still running when the renderer is switched keeps its own. Every renderer reads cancel_,
  // which is lowered before each frame starts.
  std::shared_ptr<render::Renderer> instance_;
  std::atomic<bool> cancel_{false};
  // The level of the frames while the camera moves, from the times of the frames before; started
  // over when the view's size or the scene's interaction settings change.
  render::InteractiveDetail detail_;
  render::RenderSettings detailFor_;
  bool detailSet_ = false;
  QImage image_;
  render::RenderStats stats_;
  QFutureWatcher<FrameResult> watcher_;
  bool pending_ = false;
  bool pendingInteractive_ = false;
  bool runningInteractive_ = false;  // of the frame in flight, if any
  // The revision of the last full frame shown or in flight: a full frame of it is not rendered twice.
  std::uint64_t fullRevision_ = ~std::uint64_t(0);
  QTimer idle_;
  bool dragging_ = false;
  bool wheeling_ = false;
  Qt::MouseButton dragButton_ = Qt::NoButton;
  Qt::KeyboardModifiers dragModifiers_;
  QPoint lastMouse_;
  std::uint64_t seenRevision_ = ~std::uint64_t(0);
  bool showMarker_ = true;
};

}  // namespace vobj::gui
