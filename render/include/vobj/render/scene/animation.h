#pragma once
// Key-frame animation of a scene (Grimm et al. 2004, section 4: "animation paths, transfer function
// fades, light movement, control of clipping planes, change of data sources, enabling and disabling
// of objects"). An Animation is a list of tracks, each animating one property of one object, the
// camera or one light through keys at times in seconds, with step, linear or smooth (cubic)
// interpolation. sceneAt() gives the scene of one instant: plain data (scene.h), so a frame of an
// animation renders like any scene, and whatever a renderer caches per DataSource (bricks,
// octrees, gradient records) or per transfer function (visibility) is reused between frames.
// Scene files hold animations under "animation" (docs/scene-format.md); no Qt, no I/O here.
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>

#include "vobj/render/scene/scene.h"

namespace vobj::render {

enum class Interpolation {
  Step,    // the value of the last key at or before t: switches exactly at a key's time
  Linear,  // straight between neighbouring keys; rotations: slerp on the short arc
  Smooth,  // cubic Hermite through the keys (Catmull-Rom tangents, zero at the first and last
           // key: eases in and out); rotations: squad through the short-arc-aligned keys
};

// What a track animates. Object properties apply to Track::index in Scene::objects, light
// properties to Scene::lights[index].
enum class TrackProperty {
  Transform,   // worldFromObject = T * P * R * S * P^-1 (P: translation to the pivot)
  Transfer,    // the object's transfer function
  Opacity,     // factor on every alpha of the object's transfer functions (fades)
  ClipPlanes,  // all clip planes of the object (the same number in every key)
  Material,
  Visible,     // step only
  TimeIndex,   // time point of the object's source (step; linear/smooth round to the nearest)
  CameraPosition,
  CameraTarget,
  CameraUp,
  CameraFov,
  CameraHeight,
  CameraOrbit,  // degrees about the camera's up axis through its target, from the scene's position
  LightDirection,
  LightColor,
  LightIntensity,
};
const char* toString(TrackProperty p);
bool isObjectProperty(TrackProperty p);
bool isLightProperty(TrackProperty p);

// One key. A value is a fixed-length vector of numbers for its property (coordinates), so every
// interpolation works on numbers: a transform is translate (3), scale (3) and a unit quaternion
// (w, x, y, z) interpolated on the sphere; a transfer function its points' [value, r, g, b, alpha]
// (all keys of a track are resampled to the same points when parsed); a material its 8 numbers;
// clip planes [nx, ny, nz, offset] each; a bool 0 or 1.
struct TrackKey {
  double time = 0.0;  // seconds
  std::vector<double> value;
};

struct Track {
  TrackProperty property = TrackProperty::Transform;
  int index = 0;  // object or light index (unused for the camera)
  Interpolation interpolation = Interpolation::Linear;
  dvec3 pivot{0.0};  // Transform: the point rotation and scale keep fixed (object space)
  std::vector<TrackKey> keys;  // at least one, strictly increasing times
  // TimeIndex: the DataSource of every time point a key names (built with the scene).
  std::map<int, std::shared_ptr<DataSource>> sources;
  std::string jsonPointer;  // "/animation/tracks/<i>", for error messages

  // The interpolated coordinates at time t (clamped to the first and last key).
  std::vector<double> valueAt(double t) const;
};

struct Animation {
  std::vector<Track> tracks;
  double duration = 0.0;  // seconds; 0: the last key's time
  double fps = 25.0;      // frames per second of `vobj animate` when it gives none
  std::string text;       // the scene file's "animation" as JSON, which the scene writer writes back

  bool empty() const { return tracks.empty(); }
  double length() const;  // duration, or the last key time when duration is 0
  // Frames at t = i / fps for i = 0 .. frameCount - 1: the last frame is at or before length().
  int frameCount(double framesPerSecond) const;
};

// The scene at time t: `base` with every track applied in file order (so an orbit rotates the
// position the tracks before it set). Objects keep their DataSources except for TimeIndex tracks.
// Throws ArgumentError naming the track when a value is unusable (e.g. a degenerate camera).
Scene sceneAt(const Scene& base, const Animation& animation, double t);

// The animation after an edit of the scene's objects, so that a saved scene still loads and its
// tracks still animate the objects they did: tracks (and Animation::text) follow a renamed object,
// a removed object's tracks are dropped and the indices after it shift, a moved object's tracks
// follow its index.
Animation renameObjectTracks(const Animation& animation, const std::string& from, const std::string& to);
Animation dropObjectTracks(const Animation& animation, const std::string& id, int index);
Animation moveObjectTracks(const Animation& animation, int from, int to);

// Transform coordinates: translate, scale, rotation; and back.
std::vector<double> transformCoordinates(const dvec3& translate, const glm::dquat& rotation, const dvec3& scale);
dmat4 transformFromCoordinates(const std::vector<double>& c, const dvec3& pivot);
glm::dquat rotationOf(const std::vector<double>& transformCoordinates);

}  // namespace vobj::render
