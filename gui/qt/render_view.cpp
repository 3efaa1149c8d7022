#include "render_view.h"

#include <QMouseEvent>
#include <QPainter>
#include <QWheelEvent>
#include <QtConcurrent/QtConcurrent>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>

#include "vobj/core/error.h"
#include "vobj/render/image/image_io.h"
#include "vobj/render/renderers/level_of_detail.h"
#include "vobj/render/renderers/renderer.h"

namespace vobj::gui {

QImage toQImage(const render::Image& image, const glm::vec4& bg) {
  const render::Rgba8Image rgba = render::toRgba8(image, bg);
  QImage q(image.width, image.height, QImage::Format_RGBA8888);
  for (int y = 0; y < image.height; ++y)
    std::memcpy(q.scanLine(y), rgba.at(0, y), std::size_t(image.width) * 4);
  return q;
}

RenderView::RenderView(ViewModel& model, QWidget* parent) : QWidget(parent), model_(model) {
  const auto names = render::rendererNames();
  renderer_ = names.empty() ? "" : names.front();
  if (!renderer_.empty()) {
    instance_ = render::makeRenderer(renderer_);
    instance_->setCancelFlag(&cancel_);
  }
  setMinimumSize(64, 64);
  setFocusPolicy(Qt::StrongFocus);
  // A rest this long after a move is the end of the move: long enough that the pauses of a drag
  // (a few frames of the mouse's 60-120 Hz) do not start full frames, short enough to feel prompt.
  idle_.setInterval(250);
  idle_.setSingleShot(true);
  connect(&idle_, &QTimer::timeout, this, [this] { requestFrame(Request::Refine); });
  connect(&watcher_, &QFutureWatcher<FrameResult>::finished, this, &RenderView::frameDone);
  // Selection and cursor moves notify too; only a new revision changes the image.
  model_.onChanged([this] {
    if (model_.revision() == seenRevision_) return;
    seenRevision_ = model_.revision();
    requestFrame(dragging_ || wheeling_ ? Request::Moving : Request::Full);
  });
}

RenderView::~RenderView() {
  cancel_ = true;  // closing the view does not wait for a frame nobody will see
  watcher_.waitForFinished();
}

void RenderView::setRenderer(const std::string& name) {
  instance_ = render::makeRenderer(name);  // throws ArgumentError for an unknown name
  instance_->setCancelFlag(&cancel_);
  renderer_ = name;
  requestFrame(Request::Full);
}

FrameResult RenderView::renderScene(render::Renderer& renderer, const render::Scene& scene,
                                    std::uint64_t revision, bool interactive, render::LevelOfDetail level) {
  FrameResult r;
  r.revision = revision;
  r.interactive = interactive;
  r.level = level;
  r.settings = scene.render;
  try {
    const auto image = interactive ? render::renderAtDetail(renderer, scene, level, &r.stats)
                                   : renderer.render(scene, &r.stats);
    r.image = toQImage(image, scene.background);
  } catch (const render::RenderCancelled&) {
    r.cancelled = true;
  } catch (const std::exception& e) {
    r.error = QString::fromStdString(e.what());
  }
  return r;
}

void RenderView::renderNow() {
  cancel_ = true;  // the frame in flight shows an older scene than this one
  watcher_.waitForFinished();
  cancel_ = false;
  if (!instance_) return;
  render::Scene scene = model_.scene();
  scene.render.width = std::max(1, width());
  scene.render.height = std::max(1, height());
  FrameResult r = renderScene(*instance_, scene, model_.revision(), false, {});
  if (!r.error.isEmpty()) {
    emit renderFailed(r.error);
    return;
  }
  fullFrameTook(scene.render, r.stats.totalMs);
  image_ = r.image;
  stats_ = r.stats;
  fullRevision_ = r.revision;
  update();
  emit frameShown(stats_.totalMs, false);
}

void RenderView::requestFrame(Request request) {
  const bool interactive = request == Request::Moving;
  if (interactive) {
    idle_.start();  // (re)started: the full frame waits until the camera rests
  } else {
    idle_.stop();
    if (request == Request::Refine && fullRevision_ == model_.revision()) return;
  }
  pending_ = true;
  pendingInteractive_ = interactive;
  if (!watcher_.isRunning()) {
    startFrame();
    return;
  }
  // The camera moved again while a full frame renders: that frame is stale, drop it.
  if (interactive && !runningInteractive_) cancel_ = true;
}

void RenderView::startFrame() {
  if (!pending_ || !instance_ || model_.objectCount() == 0) return;
  pending_ = false;
  cancel_ = false;
  render::Scene scene = model_.scene();
  scene.render.width = std::max(1, width());
  scene.render.height = std::max(1, height());
  const bool interactive = pendingInteractive_;
  const std::uint64_t revision = model_.revision();
  runningInteractive_ = interactive;
  if (!interactive) fullRevision_ = revision;
  const render::LevelOfDetail level =
      interactive ? nextInteractiveLevel(scene.render) : render::LevelOfDetail{};
  watcher_.setFuture(
      QtConcurrent::run([renderer = instance_, scene = std::move(scene), revision, interactive, level] {
        return renderScene(*renderer, scene, revision, interactive, level);
      }));
}

bool RenderView::detailFor(const render::RenderSettings& rs) {
  const bool same = detailSet_ && rs.width == detailFor_.width && rs.height == detailFor_.height &&
                    rs.interaction == detailFor_.interaction &&
                    rs.interactionBudgetMs == detailFor_.interactionBudgetMs;
  if (!same) {
    try {
      detail_.reset(rs);
    } catch (const ArgumentError&) {  // the view-model validates these: a bad level renders as given
      detailSet_ = false;
      return false;
    }
    detailFor_ = rs;
    detailSet_ = true;
  }
  return true;
}

render::LevelOfDetail RenderView::nextInteractiveLevel(const render::RenderSettings& rs) {
  return detailFor(rs) ? detail_.next() : rs.interaction;
}

void RenderView::fullFrameTook(const render::RenderSettings& rs, double ms) {
  if (detailFor(rs)) detail_.startFromFullFrame(ms);
}

void RenderView::frameDone() {
  FrameResult r = watcher_.result();
  if (r.cancelled) {
    if (!r.interactive && fullRevision_ == r.revision) fullRevision_ = ~std::uint64_t(0);
    emit frameCancelled();
  } else if (!r.error.isEmpty()) {
    emit renderFailed(r.error);
  } else {
    if (r.interactive)
      detail_.record(r.level, r.stats.totalMs);
    else
      fullFrameTook(r.settings, r.stats.totalMs);
    image_ = r.image;
    stats_ = r.stats;
    update();
    emit frameShown(stats_.totalMs, r.interactive);
  }
  startFrame();
}

void RenderView::paintEvent(QPaintEvent*) {
  QPainter p(this);
  p.fillRect(rect(), Qt::black);
  if (!image_.isNull()) {
    p.setRenderHint(QPainter::SmoothPixmapTransform, true);
    p.drawImage(rect(), image_);
  }
  if (!showMarker_) return;
  // Orientation marker: the patient axes as the camera sees them (LPS: +x left, +y posterior,
  // +z superior), in the lower left corner. Drawn over the view, never into the rendered image.
  const auto& c = model_.scene().camera;
  const dvec3 forward = glm::normalize(c.target - c.position);
  const dvec3 right = glm::normalize(glm::cross(forward, c.up));
  const dvec3 up = glm::cross(right, forward);
  const QPointF origin(34.0, height() - 34.0);
  const struct {
    dvec3 axis;
    const char* label;
    QColor colour;
  } axes[] = {{{1, 0, 0}, "L", QColor(255, 90, 90)}, {{0, 1, 0}, "P", QColor(90, 230, 90)}, {{0, 0, 1}, "S", QColor(110, 150, 255)}};
  p.setRenderHint(QPainter::Antialiasing, true);
  for (const auto& a : axes) {
    const QPointF d(24.0 * glm::dot(a.axis, right), -24.0 * glm::dot(a.axis, up));
    p.setPen(QPen(a.colour, 2));
    p.drawLine(origin, origin + d);
    p.drawText(origin + d * 1.3 - QPointF(4, -4), a.label);
  }
}

void RenderView::resizeEvent(QResizeEvent*) { requestFrame(Request::Full); }

void RenderView::mousePressEvent(QMouseEvent* e) {
  dragging_ = true;
  dragButton_ = e->button();
  dragModifiers_ = e->modifiers();
  lastMouse_ = e->position().toPoint();
}

double RenderView::mmPerPixel() const {
  const auto& c = model_.scene().camera;
  if (c.projection == render::Camera::Projection::Orthographic) return c.heightMm / std::max(1, height());
  // At the target's depth the view is 2 d tan(fov / 2) high.
  return 2.0 * glm::length(c.position - c.target) * std::tan(glm::radians(c.fovDegrees) * 0.5) / std::max(1, height());
}

void RenderView::mouseMoveEvent(QMouseEvent* e) {
  if (!dragging_) return;
  const QPoint d = e->position().toPoint() - lastMouse_;
  lastMouse_ = e->position().toPoint();
  const auto& c = model_.scene().camera;
  const dvec3 forward = glm::normalize(c.target - c.position);
  const dvec3 right = glm::normalize(glm::cross(forward, c.up));
  const dvec3 up = glm::cross(right, forward);
  const int selected = model_.selected();
  const bool ctrl = dragModifiers_ & Qt::ControlModifier, shift = dragModifiers_ & Qt::ShiftModifier;
  if (dragButton_ == Qt::LeftButton && ctrl && shift && selected >= 0 &&
      !model_.object(selected).clipPlanes.empty()) {
    // Ctrl + Shift + drag turns the selected object's last clip plane about the data's centre, as
    // the camera's orbit turns the view: half a degree per pixel, a horizontal drag about the
    // screen's up axis, a vertical one about its right axis (world normals, mapped to the object).
    const auto& o = model_.object(selected);
    const int p = int(o.clipPlanes.size()) - 1;
    const dvec3 nWorld = glm::normalize(transformVector(glm::transpose(invertAffine(o.worldFromObject)),
                                                        o.clipPlanes[std::size_t(p)].normal));
    const dmat4 turn = rotation(right, d.y() * 0.5) * rotation(up, d.x() * 0.5);
    const dvec3 turned = transformVector(turn, nWorld);
    model_.setClipPlaneNormal(selected, p,
                              glm::normalize(transformVector(glm::transpose(o.worldFromObject), turned)));
  } else if (dragButton_ == Qt::LeftButton && shift && selected >= 0) {
    // Shift + drag moves the selected object in the view plane, with the mouse.
    model_.translateObject(selected, (right * double(d.x()) - up * double(d.y())) * mmPerPixel());
  } else if (dragButton_ == Qt::LeftButton && ctrl && selected >= 0 &&
             !model_.object(selected).clipPlanes.empty()) {
    // Ctrl + drag pushes the selected object's last clip plane along its normal: the mouse's
    // motion projected on the normal as seen on screen, in mm.
    const auto& o = model_.object(selected);
    const int p = int(o.clipPlanes.size()) - 1;
    render::ClipPlane plane = o.clipPlanes[std::size_t(p)];
    const dvec3 nWorld = glm::normalize(transformVector(glm::transpose(invertAffine(o.worldFromObject)), plane.normal));
    const dvec3 moveWorld = (right * double(d.x()) - up * double(d.y())) * mmPerPixel();
    const double along = glm::dot(moveWorld, nWorld);
    // Offset is in object space: the world shift along the normal maps back through the transform.
    const dvec3 nObject = glm::normalize(plane.normal);
    const dvec3 shiftObject = transformVector(invertAffine(o.worldFromObject), nWorld * along);
    plane.offset += glm::dot(shiftObject, nObject) * glm::length(plane.normal);
    model_.setClipPlane(selected, p, plane);
  } else if (dragButton_ == Qt::LeftButton) {
    model_.orbit(d.x() * 0.5, d.y() * 0.5);
  } else {
    model_.pan(-d.x() * mmPerPixel(), d.y() * mmPerPixel());
  }
}

void RenderView::mouseReleaseEvent(QMouseEvent*) {
  dragging_ = false;
  model_.endInteraction();
  requestFrame(Request::Refine);
}

void RenderView::wheelEvent(QWheelEvent* e) {
  const double steps = e->angleDelta().y() / 120.0;
  wheeling_ = true;  // a zoom is a camera in motion: the full frame follows when the wheel rests
  model_.zoom(std::pow(1.1, steps));
  wheeling_ = false;
}

}  // namespace vobj::gui
