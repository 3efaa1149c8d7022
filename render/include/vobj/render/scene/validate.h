#pragma once
// One rule and one message for every value of a scene that a user sets: render settings, the
// camera, object transforms and clip planes. The scene parser, both renderers, the command line and the
// viewer's view-model all call these, so a value one front end refuses is refused by every front end with the
// same words. A message names the value as the scene file spells it ("step_mm") and says what is allowed; the
// caller adds where the value came from (a JSON pointer, an option, an object).
#include <optional>
#include <string>

#include "vobj/core/affine.h"
#include "vobj/render/scene/scene.h"

namespace vobj::render {

// Sample step limits: below a micrometre a step is far finer than any voxel and only makes a
// frame take forever; a metre-long step samples nothing a scanner records.
inline constexpr double kMinStepMm = 1e-3;
inline constexpr double kMaxStepMm = 1000.0;
// Image edge limit: a larger image is a typo, not a render (16384^2 float RGBA is 4 GiB).
inline constexpr int kMaxImageEdge = 16384;

// A refused value: `key` is its name in the scene file ("step_mm", "normal"), `message` one line
// that starts with the key.
struct Problem {
  std::string key;
  std::string message;
};

// Each returns the problem of one value, or nothing when the value is valid.
std::optional<Problem> checkImageEdge(const char* key, long long pixels);  // key: "width" or "height"
std::optional<Problem> checkStepMm(double stepMm);
std::optional<Problem> checkOpacityUnitMm(double mm);
std::optional<Problem> checkEarlyTermination(double opacity);
// Entries per axis of a pre-integration table (pre_integration_size): 16 to 1024 (a table of
// 1024 x 1024 entries is 16 MB per transfer function and takes seconds to build).
inline constexpr int kMinPreIntegrationSize = 16;
inline constexpr int kMaxPreIntegrationSize = 1024;
std::optional<Problem> checkPreIntegrationSize(long long entries);
// A level of detail (RenderSettings::interaction): pixel_size a whole number from 1 to
// kMaxLodPixelSize, step_scale from 1 to kMaxLodStepScale (a level is never finer than the frame
// it stands for). The key is "pixel_size" or "step_scale".
inline constexpr int kMaxLodPixelSize = 64;
inline constexpr double kMaxLodStepScale = 64.0;
std::optional<Problem> checkLodPixelSize(long long pixels);
std::optional<Problem> checkLodStepScale(double scale);
// The interaction budget (RenderSettings::interactionBudgetMs): 0 (no budget) or 1 to 10000 ms.
inline constexpr double kMaxInteractionBudgetMs = 10000.0;
std::optional<Problem> checkInteractionBudgetMs(double ms);
std::optional<Problem> check(const LevelOfDetail& lod);
// The first problem of all render settings, in the scene file's order; a problem of the
// interaction level has the key "interaction" and a message that starts with it.
std::optional<Problem> check(const RenderSettings& s);
// A camera needs a finite position and a target apart from it, an up vector not parallel to the
// view direction, fov_degrees in (0, 180) and a positive height_mm (both checked whatever the
// projection, as a scene file states both).
std::optional<Problem> check(const Camera& c);
// A clip plane needs a finite non-zero normal and a finite offset.
std::optional<Problem> check(const ClipPlane& c);
// worldFromObject must be finite, affine and invertible (key "transform").
std::optional<Problem> checkWorldFromObject(const dmat4& worldFromObject);

// Throw the first problem: ArgumentError for settings and clip planes, GeometryError for the
// camera and transforms; problems of an object are prefixed "object '<id>': " (clip planes also
// with their index), those of the settings "render ", those of the camera "camera ".
void validate(const RenderSettings& s);
void validate(const Camera& c);
void validate(const VObject& o);
void validate(const Scene& s);  // settings, camera, then every object in order

}  // namespace vobj::render
