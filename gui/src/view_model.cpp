#include "vobj/gui/view_model.h"

#include <cmath>
#include <limits>

#include "vobj/core/error.h"
#include "vobj/render/validate.h"

namespace vobj::gui {

ViewModel::ViewModel(render::Scene scene) : scene_(std::move(scene)) {}

void ViewModel::setScene(render::Scene scene) {
  scene_ = std::move(scene);
  selected_ = -1;
  undo_.clear();
  redo_.clear();
  changed();
}

void ViewModel::checkIndex(int index) const {
  if (index < 0 || index >= objectCount())
    throw ArgumentError("object index " + std::to_string(index) + " out of range (scene has " +
                        std::to_string(objectCount()) + " objects)");
}

void ViewModel::changed() {
  ++revision_;
  for (auto& l : listeners_) l();
}

void ViewModel::select(int index) {
  if (index != -1) checkIndex(index);
  selected_ = index;
  for (auto& l : listeners_) l();
}

void ViewModel::push(Edit e) {
  e.apply(scene_);
  undo_.push_back(std::move(e));
  redo_.clear();
  changed();
}

void ViewModel::undo() {
  if (undo_.empty()) return;
  Edit e = std::move(undo_.back());
  undo_.pop_back();
  e.revert(scene_);
  redo_.push_back(std::move(e));
  changed();
}

void ViewModel::redo() {
  if (redo_.empty()) return;
  Edit e = std::move(redo_.back());
  redo_.pop_back();
  e.apply(scene_);
  undo_.push_back(std::move(e));
  changed();
}

void ViewModel::setVisible(int index, bool visible) {
  checkIndex(index);
  const bool before = scene_.objects[std::size_t(index)].visible;
  if (before == visible) return;
  const std::string name = scene_.objects[std::size_t(index)].id;
  push({(visible ? "Show " : "Hide ") + name,
        [=](render::Scene& s) { s.objects[std::size_t(index)].visible = visible; },
        [=](render::Scene& s) { s.objects[std::size_t(index)].visible = before; }});
}

void ViewModel::setWorldFromObject(int index, const dmat4& m) {
  checkIndex(index);
  if (const auto p = render::checkWorldFromObject(m)) throw GeometryError(p->message);  // before it is stored
  const dmat4 before = scene_.objects[std::size_t(index)].worldFromObject;
  push({"Move " + scene_.objects[std::size_t(index)].id,
        [=](render::Scene& s) { s.objects[std::size_t(index)].worldFromObject = m; },
        [=](render::Scene& s) { s.objects[std::size_t(index)].worldFromObject = before; }});
}

void ViewModel::translateObject(int index, const dvec3& delta) {
  checkIndex(index);
  setWorldFromObject(index, translation(delta) * scene_.objects[std::size_t(index)].worldFromObject);
}

void ViewModel::orbit(double yawDegrees, double pitchDegrees) {
  render::Camera& c = scene_.camera;
  dvec3 offset = c.position - c.target;
  const dvec3 up = glm::normalize(c.up);
  offset = transformVector(rotation(up, -yawDegrees), offset);
  const dvec3 forward = glm::normalize(-offset);
  const dvec3 right = glm::cross(forward, up);
  if (glm::length(right) > 1e-9) {
    const dmat4 pitch = rotation(right, pitchDegrees);
    const dvec3 newOffset = transformVector(pitch, offset);
    // Stop short of the poles so that up never becomes parallel to the view direction.
    if (std::abs(glm::dot(glm::normalize(newOffset), up)) < 0.995) offset = newOffset;
  }
  c.position = c.target + offset;
  changed();
}

void ViewModel::zoom(double factor) {
  if (!(factor > 0.0) || !std::isfinite(factor)) throw ArgumentError("zoom factor must be positive");
  render::Camera& c = scene_.camera;
  if (c.projection == render::Camera::Projection::Orthographic) c.heightMm /= factor;
  c.position = c.target + (c.position - c.target) / factor;
  changed();
}

void ViewModel::pan(double rightMm, double upMm) {
  render::Camera& c = scene_.camera;
  const dvec3 forward = glm::normalize(c.target - c.position);
  const dvec3 right = glm::normalize(glm::cross(forward, c.up));
  const dvec3 up = glm::cross(right, forward);
  const dvec3 d = right * rightMm + up * upMm;
  c.position += d;
  c.target += d;
  changed();
}

std::pair<dvec3, dvec3> ViewModel::visibleBounds() const {
  dvec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
  bool any = false;
  for (const auto& o : scene_.objects) {
    if (!o.visible || !o.source) continue;
    const glm::ivec3 n = o.source->volume().dims();
    const dmat4 m = o.worldFromVoxel();
    for (int corner = 0; corner < 8; ++corner) {
      const dvec3 ijk((corner & 1) ? n.x - 0.5 : -0.5, (corner & 2) ? n.y - 0.5 : -0.5, (corner & 4) ? n.z - 0.5 : -0.5);
      const dvec3 p = transformPoint(m, ijk);
      lo = glm::min(lo, p);
      hi = glm::max(hi, p);
      any = true;
    }
  }
  if (!any) return {dvec3(0.0), dvec3(0.0)};
  return {lo, hi};
}

void ViewModel::fitCamera() {
  const auto [lo, hi] = visibleBounds();
  render::Camera& c = scene_.camera;
  const dvec3 centre = 0.5 * (lo + hi);
  const double radius = std::max(0.5 * glm::length(hi - lo), 1.0);
  dvec3 dir = c.position - c.target;
  if (!(glm::length(dir) > 0.0)) dir = dvec3(0.0, -1.0, 0.0);
  dir = glm::normalize(dir);
  double distance;
  if (c.projection == render::Camera::Projection::Perspective) {
    distance = radius / std::sin(glm::radians(c.fovDegrees) * 0.5);
  } else {
    c.heightMm = 2.0 * radius;
    distance = 2.0 * radius;
  }
  c.target = centre;
  c.position = centre + dir * distance;
  changed();
}

void ViewModel::setStep(double stepMm) {
  if (const auto p = render::checkStepMm(stepMm)) throw ArgumentError(p->message);
  scene_.render.stepMm = stepMm;
  changed();
}

}  // namespace vobj::gui
