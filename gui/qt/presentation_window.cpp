#include "presentation_window.h"

#include <QKeyEvent>
#include <QPainter>
#include <QtConcurrent/QtConcurrent>
#include <algorithm>

#include "render_view.h"
#include "vobj/core/error.h"

namespace vobj::gui {

PresentationWindow::PresentationWindow(const ViewModel& model, QWidget* parent)
    : QWidget(parent, Qt::Window), model_(model) {
  if (model_.presentation().empty()) throw ArgumentError("the scene has no presentation");
  const auto names = render::rendererNames();
  if (names.empty()) throw ArgumentError("this build has no renderer");
  renderer_ = render::makeRenderer(names.front());
  setWindowTitle("Presentation");
  setFocusPolicy(Qt::StrongFocus);
  QPalette p = palette();
  p.setColor(QPalette::Window, Qt::black);
  setPalette(p);
  setAutoFillBackground(true);
  connect(&watcher_, &QFutureWatcher<QImage>::finished, this, [this] {
    const QImage img = watcher_.result();
    if (!img.isNull()) image_ = img;
    update();
  });
  connect(&timer_, &QTimer::timeout, this, [this] { tick(); });
  timer_.start(std::max(1, int(1000.0 / std::clamp(model_.presentation().fps, 1.0, 60.0))));
}

PresentationWindow::~PresentationWindow() {
  timer_.stop();
  watcher_.waitForFinished();
}

render::Scene PresentationWindow::sceneAt(double seconds) const {
  return render::presentationAt(model_.scene(), model_.presentation(), seconds);
}

double PresentationWindow::time() const {
  const double t = playing_ ? origin_ + double(clock_.elapsed()) / 1000.0 : paused_;
  return std::clamp(t, 0.0, model_.presentation().length());
}

int PresentationWindow::step() const {
  return model_.presentation().stepAt(time());
}

void PresentationWindow::play() {
  if (playing_) return;
  origin_ = paused_ >= model_.presentation().length() ? 0.0 : paused_;  // at the end: from the start
  clock_.start();
  playing_ = true;
}

void PresentationWindow::pause() {
  if (!playing_) return;
  paused_ = time();
  playing_ = false;
  update();
}

void PresentationWindow::showAt(double seconds) {
  watcher_.waitForFinished();
  const double t = std::clamp(seconds, 0.0, model_.presentation().length());
  if (playing_) {
    origin_ = t;
    clock_.start();
  }
  paused_ = t;
  try {
    const render::Scene scene = sceneAt(t);
    image_ = toQImage(renderer_->render(scene), scene.background);
  } catch (const std::exception&) {
    // A scene edited into one that cannot render (e.g. a degenerate camera): the last frame stays.
  }
  update();
}

void PresentationWindow::startFrame(double seconds) {
  render::Scene scene;
  try {
    scene = sceneAt(seconds);
  } catch (const std::exception&) {
    return;  // a degenerate camera between keys: keep the last frame
  }
  watcher_.setFuture(QtConcurrent::run([renderer = renderer_, scene = std::move(scene)] {
    try {
      return toQImage(renderer->render(scene), scene.background);
    } catch (const std::exception&) {
      return QImage();
    }
  }));
}

void PresentationWindow::tick() {
  if (!playing_ || watcher_.isRunning()) return;  // a slow frame skips ticks, not time
  const double t = time();
  if (t >= model_.presentation().length()) {
    paused_ = model_.presentation().length();
    playing_ = false;
  }
  startFrame(t);
}

void PresentationWindow::keyPressEvent(QKeyEvent* e) {
  const render::Presentation& p = model_.presentation();
  const int n = int(p.steps.size());
  if (n == 0 && e->key() != Qt::Key_Escape) return;  // its bookmarks were removed meanwhile
  switch (e->key()) {
    case Qt::Key_Escape:
      close();
      return;
    case Qt::Key_Space:
      playing_ ? pause() : play();
      return;
    case Qt::Key_Right:
    case Qt::Key_PageDown: {
      const int next = std::min(step() + 1, n - 1);
      showAt(p.stepStart(next));
      play();
      return;
    }
    case Qt::Key_Left:
    case Qt::Key_PageUp: {
      // The previous bookmark as its step holds it (its transition over).
      const int previous = std::max(step() - 1, 0);
      pause();
      showAt(p.stepStart(previous) + p.steps[std::size_t(previous)].transitionS);
      return;
    }
    case Qt::Key_Home:
      pause();
      showAt(0.0);
      return;
    default:
      QWidget::keyPressEvent(e);
  }
}

void PresentationWindow::paintEvent(QPaintEvent*) {
  QPainter painter(this);
  if (!image_.isNull()) {
    // The whole frame, as large as the window allows, centred (letterboxed).
    const QSize s = image_.size().scaled(size(), Qt::KeepAspectRatio);
    const QRect r(QPoint((width() - s.width()) / 2, (height() - s.height()) / 2), s);
    painter.setRenderHint(QPainter::SmoothPixmapTransform, true);
    painter.drawImage(r, image_);
  }
  const render::Presentation& p = model_.presentation();
  if (p.empty()) return;
  const int i = step();
  painter.setPen(QColor(220, 220, 220));
  painter.drawText(rect().adjusted(16, 0, -16, -12), Qt::AlignBottom | Qt::AlignLeft,
                   QString("%1 (%2/%3)%4")
                       .arg(QString::fromStdString(p.steps[std::size_t(i)].bookmark))
                       .arg(i + 1)
                       .arg(p.steps.size())
                       .arg(playing_ ? "" : "  paused: Space plays, Right and Left step, Escape ends"));
}

}  // namespace vobj::gui
