#include "vobj/render/scene/validate.h"

#include <cmath>
#include <sstream>

#include "vobj/core/error.h"

namespace vobj::render {

namespace {

std::string shownNumber(double v) {
  std::ostringstream s;
  s << v;
  return s.str();
}

Problem problem(const std::string& key, double value, const std::string& rule) {
  return {key, key + " " + shownNumber(value) + " is not " + rule};
}

}  // namespace

std::optional<Problem> checkImageEdge(const char* key, long long pixels) {
  if (pixels >= 1 && pixels <= kMaxImageEdge) return std::nullopt;
  return Problem{key, std::string(key) + " " + std::to_string(pixels) + " is not a whole number from 1 to " +
                          std::to_string(kMaxImageEdge) + " pixels"};
}

std::optional<Problem> checkStepMm(double stepMm) {
  // Written so that NaN fails: every comparison with it is false.
  if (stepMm >= kMinStepMm && stepMm <= kMaxStepMm) return std::nullopt;
  return problem("step_mm", stepMm, "a number from 0.001 to 1000 mm");
}

std::optional<Problem> checkOpacityUnitMm(double mm) {
  if (mm > 0.0 && std::isfinite(mm)) return std::nullopt;
  return problem("opacity_unit_mm", mm, "a positive number of mm");
}

std::optional<Problem> checkEarlyTermination(double opacity) {
  // NaN would silently never terminate; 1 or more means "no early termination".
  if (opacity > 0.0) return std::nullopt;
  return problem("early_termination", opacity, "a positive opacity (1 or more: no early termination)");
}

std::optional<Problem> checkPreIntegrationSize(long long entries) {
  if (entries >= kMinPreIntegrationSize && entries <= kMaxPreIntegrationSize) return std::nullopt;
  return Problem{"pre_integration_size", "pre_integration_size " + std::to_string(entries) +
                                             " is not a whole number from " + std::to_string(kMinPreIntegrationSize) +
                                             " to " + std::to_string(kMaxPreIntegrationSize)};
}

std::optional<Problem> checkLodPixelSize(long long pixels) {
  if (pixels >= 1 && pixels <= kMaxLodPixelSize) return std::nullopt;
  return Problem{"pixel_size", "pixel_size " + std::to_string(pixels) + " is not a whole number from 1 to " +
                                   std::to_string(kMaxLodPixelSize)};
}

std::optional<Problem> checkLodStepScale(double scale) {
  if (scale >= 1.0 && scale <= kMaxLodStepScale) return std::nullopt;  // NaN fails
  return problem("step_scale", scale, "a number from 1 to " + shownNumber(kMaxLodStepScale));
}

std::optional<Problem> checkInteractionBudgetMs(double ms) {
  if (ms == 0.0 || (ms >= 1.0 && ms <= kMaxInteractionBudgetMs)) return std::nullopt;  // NaN fails
  return problem("budget_ms", ms,
                 "0 (no budget) or a number from 1 to " + shownNumber(kMaxInteractionBudgetMs) + " ms");
}

std::optional<Problem> check(const LevelOfDetail& lod) {
  if (auto p = checkLodPixelSize(lod.pixelSize)) return p;
  return checkLodStepScale(lod.stepScale);
}

std::optional<Problem> check(const RenderSettings& s) {
  if (auto p = checkImageEdge("width", s.width)) return p;
  if (auto p = checkImageEdge("height", s.height)) return p;
  if (auto p = checkStepMm(s.stepMm)) return p;
  if (auto p = checkOpacityUnitMm(s.opacityUnitMm)) return p;
  if (auto p = checkEarlyTermination(s.earlyTermination)) return p;
  if (auto p = checkPreIntegrationSize(s.preIntegrationSize)) return p;
  if (auto p = check(s.interaction)) return Problem{"interaction", "interaction " + p->message};
  if (auto p = checkInteractionBudgetMs(s.interactionBudgetMs))
    return Problem{"interaction", "interaction " + p->message};
  return std::nullopt;
}

std::optional<Problem> check(const Camera& c) {
  const auto finite = [](const dvec3& v) {
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z);
  };
  if (!finite(c.position)) return Problem{"position", "position of the camera is not finite"};
  if (!finite(c.target)) return Problem{"target", "target of the camera is not finite"};
  const dvec3 view = c.target - c.position;
  if (!(glm::length(view) > 0.0)) return Problem{"target", "target of the camera equals its position"};
  // Relative to both lengths, so that micrometre and kilometre scenes are judged alike.
  if (!finite(c.up) || !(glm::length(glm::cross(view, c.up)) > 1e-9 * glm::length(view) * glm::length(c.up)))
    return Problem{"up", "up of the camera is zero or parallel to the view direction"};
  if (!(c.fovDegrees > 0.0 && c.fovDegrees < 180.0))
    return problem("fov_degrees", c.fovDegrees, "a number of degrees in (0, 180)");
  if (!(c.heightMm > 0.0) || !std::isfinite(c.heightMm))
    return problem("height_mm", c.heightMm, "a positive number of mm");
  return std::nullopt;
}

std::optional<Problem> check(const ClipPlane& c) {
  const dvec3 n = c.normal;
  if (!std::isfinite(n.x) || !std::isfinite(n.y) || !std::isfinite(n.z) || n == dvec3(0.0))
    return Problem{"normal", "normal of a clip plane must be a finite, non-zero vector"};
  if (!std::isfinite(c.offset)) return problem("offset", c.offset, "a finite number");
  return std::nullopt;
}

std::optional<Problem> checkWorldFromObject(const dmat4& worldFromObject) {
  try {
    (void)invertAffine(worldFromObject, "transform");
  } catch (const GeometryError& e) {
    return Problem{"transform", e.message()};
  }
  return std::nullopt;
}

void validate(const RenderSettings& s) {
  if (const auto p = check(s)) throw ArgumentError("render " + p->message);
}

void validate(const Camera& c) {
  if (const auto p = check(c)) throw GeometryError("camera " + p->message);
}

void validate(const VObject& o) {
  if (const auto p = checkWorldFromObject(o.worldFromObject))
    throw GeometryError("object '" + o.id + "': " + p->message);
  for (std::size_t i = 0; i < o.clipPlanes.size(); ++i)
    if (const auto p = check(o.clipPlanes[i]))
      throw ArgumentError("object '" + o.id + "': clip plane " + std::to_string(i) + ": " + p->message);
}

void validate(const Scene& s) {
  validate(s.render);
  validate(s.camera);
  for (const VObject& o : s.objects) validate(o);
}

}  // namespace vobj::render
