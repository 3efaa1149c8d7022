#pragma once
// Plays the document's presentation (its bookmarks with animated transitions, presentation.h) in
// a window of its own, full screen for a lecture. Frames are rendered off the GUI thread at the
// scene's image size (render settings) and scaled to the window, so playback keeps time on a
// CPU: a frame that is not ready in time is skipped, never the clock. Space pauses and resumes,
// Right or Page Down goes on to the next step (its transition plays), Left or Page Up back to the
// previous bookmark, Home to the start, Escape closes.
#include <QElapsedTimer>
#include <QFutureWatcher>
#include <QImage>
#include <QTimer>
#include <QWidget>
#include <memory>

#include "vobj/gui/view_model.h"
#include "vobj/render/renderers/renderer.h"

namespace vobj::gui {

class PresentationWindow : public QWidget {
 public:
  // `model` must outlive the window and have a presentation.
  explicit PresentationWindow(const ViewModel& model, QWidget* parent = nullptr);
  ~PresentationWindow() override;

  // Shows the presentation at t seconds, rendered on the calling thread (waits for a frame that
  // is running); playback, when on, goes on from there.
  void showAt(double seconds);
  double time() const;  // seconds into the presentation
  int step() const;     // the step shown (Presentation::stepAt)
  bool playing() const { return playing_; }
  void play();
  void pause();
  const QImage& image() const { return image_; }  // the last frame, at the scene's image size

 protected:
  void paintEvent(QPaintEvent*) override;
  void keyPressEvent(QKeyEvent*) override;

 private:
  void tick();
  void startFrame(double seconds);
  render::Scene sceneAt(double seconds) const;

  const ViewModel& model_;
  std::shared_ptr<render::Renderer> renderer_;
  QFutureWatcher<QImage> watcher_;
  QTimer timer_;
  QElapsedTimer clock_;
  double origin_ = 0.0;  // presentation time when the clock was started
  double paused_ = 0.0;  // presentation time while paused
  bool playing_ = false;
  QImage image_;
};

}  // namespace vobj::gui
