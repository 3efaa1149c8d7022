#include "vobj/render/scene/animation.h"

#include <algorithm>
#include <cmath>

#include <glm/ext/quaternion_exponential.hpp>

#include "vobj/core/error.h"

namespace vobj::render {

namespace {

constexpr std::size_t kRotation = 6;  // transform coordinates: translate 0-2, scale 3-5, quaternion 6-9

glm::dquat quatAt(const std::vector<double>& v) {
  return glm::dquat(v[kRotation], v[kRotation + 1], v[kRotation + 2], v[kRotation + 3]);
}
void setQuat(std::vector<double>& v, const glm::dquat& q) {
  const glm::dquat n = glm::normalize(q);
  v[kRotation] = n.w;
  v[kRotation + 1] = n.x;
  v[kRotation + 2] = n.y;
  v[kRotation + 3] = n.z;
}

// Spherical interpolation without choosing the arc: keys are sign-aligned when parsed (each
// quaternion on the same side as the one before), so the arc between neighbours is the short one.
glm::dquat slerpAligned(const glm::dquat& a, const glm::dquat& b, double u) {
  const double c = std::clamp(glm::dot(a, b), -1.0, 1.0);
  if (c > 1.0 - 1e-12) return glm::normalize(a + (b - a) * u);  // (nearly) the same rotation
  const double th = std::acos(c), s = std::sin(th);
  return a * (std::sin((1.0 - u) * th) / s) + b * (std::sin(u * th) / s);
}

// Squad's inner control point at key q with neighbours p (before) and n (after).
glm::dquat squadControl(const glm::dquat& p, const glm::dquat& q, const glm::dquat& n) {
  const glm::dquat qi = glm::inverse(q);
  const glm::dquat l = (glm::log(qi * n) + glm::log(qi * p)) * -0.25;
  return glm::normalize(q * glm::exp(l));
}

// Catmull-Rom tangent (per second) at key j, zero at the first and the last key.
double tangent(const std::vector<TrackKey>& k, std::size_t j, std::size_t c) {
  if (j == 0 || j + 1 >= k.size()) return 0.0;
  return (k[j + 1].value[c] - k[j - 1].value[c]) / (k[j + 1].time - k[j - 1].time);
}

}  // namespace

const char* toString(TrackProperty p) {
  switch (p) {
    case TrackProperty::Transform: return "transform";
    case TrackProperty::Transfer: return "transfer";
    case TrackProperty::Opacity: return "opacity";
    case TrackProperty::ClipPlanes: return "clip_planes";
    case TrackProperty::Material: return "material";
    case TrackProperty::Visible: return "visible";
    case TrackProperty::TimeIndex: return "time_index";
    case TrackProperty::CameraPosition: return "position";
    case TrackProperty::CameraTarget: return "target";
    case TrackProperty::CameraUp: return "up";
    case TrackProperty::CameraFov: return "fov_degrees";
    case TrackProperty::CameraHeight: return "height_mm";
    case TrackProperty::CameraOrbit: return "orbit_degrees";
    case TrackProperty::LightDirection: return "direction";
    case TrackProperty::LightColor: return "color";
    case TrackProperty::LightIntensity: return "intensity";
  }
  return "?";
}

bool isObjectProperty(TrackProperty p) {
  return p <= TrackProperty::TimeIndex;
}
bool isLightProperty(TrackProperty p) {
  return p >= TrackProperty::LightDirection;
}

std::vector<double> Track::valueAt(double t) const {
  if (keys.empty()) throw ArgumentError("animation track without keys");
  if (keys.size() == 1 || !(t > keys.front().time)) return keys.front().value;
  if (t >= keys.back().time) return keys.back().value;
  // Last key at or before t: a step track switches exactly at a key's time.
  const auto it = std::upper_bound(keys.begin(), keys.end(), t, [](double x, const TrackKey& k) { return x < k.time; });
  const std::size_t i = std::size_t(it - keys.begin()) - 1;
  const TrackKey& a = keys[i];
  const TrackKey& b = keys[i + 1];
  if (interpolation == Interpolation::Step) return a.value;
  const double h = b.time - a.time, u = (t - a.time) / h;
  std::vector<double> out(a.value.size());
  if (interpolation == Interpolation::Linear) {
    for (std::size_t c = 0; c < out.size(); ++c) out[c] = a.value[c] + (b.value[c] - a.value[c]) * u;
  } else {
    const double u2 = u * u, u3 = u2 * u;
    const double h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2, h11 = u3 - u2;
    for (std::size_t c = 0; c < out.size(); ++c)
      out[c] = h00 * a.value[c] + h10 * h * tangent(keys, i, c) + h01 * b.value[c] + h11 * h * tangent(keys, i + 1, c);
  }
  if (property == TrackProperty::Transform) {
    const glm::dquat qa = quatAt(a.value), qb = quatAt(b.value);
    if (interpolation == Interpolation::Linear) {
      setQuat(out, slerpAligned(qa, qb, u));
    } else {
      const glm::dquat qp = i > 0 ? quatAt(keys[i - 1].value) : qa;
      const glm::dquat qn = i + 2 < keys.size() ? quatAt(keys[i + 2].value) : qb;
      const glm::dquat sa = squadControl(qp, qa, qb), sb = squadControl(qa, qb, qn);
      setQuat(out, slerpAligned(slerpAligned(qa, qb, u), slerpAligned(sa, sb, u), 2.0 * u * (1.0 - u)));
    }
  }
  return out;
}

double Animation::length() const {
  if (duration > 0.0) return duration;
  double last = 0.0;
  for (const Track& t : tracks)
    if (!t.keys.empty()) last = std::max(last, t.keys.back().time);
  return last;
}

int Animation::frameCount(double framesPerSecond) const {
  if (!(framesPerSecond > 0.0)) throw ArgumentError("frames per second must be positive");
  const double n = std::floor(length() * framesPerSecond + 1e-9) + 1.0;
  if (!(n <= 1e7)) throw ArgumentError("animation of more than 10 million frames");
  return int(n);
}

std::vector<double> transformCoordinates(const dvec3& translate, const glm::dquat& rotation, const dvec3& scale) {
  const glm::dquat q = glm::normalize(rotation);
  return {translate.x, translate.y, translate.z, scale.x, scale.y, scale.z, q.w, q.x, q.y, q.z};
}

glm::dquat rotationOf(const std::vector<double>& c) {
  return glm::normalize(quatAt(c));
}

dmat4 transformFromCoordinates(const std::vector<double>& c, const dvec3& pivot) {
  const dmat4 r = glm::mat4_cast(rotationOf(c));
  return translation(dvec3(c[0], c[1], c[2])) * translation(pivot) * r * scaling(dvec3(c[3], c[4], c[5])) *
         translation(-pivot);
}

namespace {

TransferFunction transferFrom(const std::vector<double>& v) {
  std::vector<TransferPoint> pts;
  for (std::size_t i = 0; i + 4 < v.size(); i += 5) {
    TransferPoint p;
    p.value = float(v[i]);
    p.rgb = glm::max(glm::vec3(float(v[i + 1]), float(v[i + 2]), float(v[i + 3])), glm::vec3(0.0f));
    p.alpha = std::clamp(float(v[i + 4]), 0.0f, 1.0f);  // a cubic may overshoot between keys
    pts.push_back(p);
  }
  return TransferFunction(std::move(pts));
}

TransferFunction scaledAlpha(const TransferFunction& tf, float f) {
  std::vector<TransferPoint> pts = tf.points();
  for (TransferPoint& p : pts) p.alpha = std::clamp(p.alpha * f, 0.0f, 1.0f);
  return TransferFunction(std::move(pts));
}

dvec3 vec3Of(const std::vector<double>& v) {
  return {v[0], v[1], v[2]};
}

void apply(Scene& s, const Track& track, const std::vector<double>& v) {
  VObject* o = isObjectProperty(track.property) ? &s.objects.at(std::size_t(track.index)) : nullptr;
  Light* l = isLightProperty(track.property) ? &s.lights.at(std::size_t(track.index)) : nullptr;
  Camera& c = s.camera;
  switch (track.property) {
    case TrackProperty::Transform: o->worldFromObject = transformFromCoordinates(v, track.pivot); break;
    case TrackProperty::Transfer: o->transfer = transferFrom(v); break;
    case TrackProperty::Opacity: {
      const float f = float(std::max(0.0, v[0]));
      o->transfer = scaledAlpha(o->transfer, f);
      for (Region& r : o->regions) r.transfer = scaledAlpha(r.transfer, f);
      break;
    }
    case TrackProperty::ClipPlanes:
      o->clipPlanes.clear();
      for (std::size_t i = 0; i + 3 < v.size(); i += 4) o->clipPlanes.push_back({{v[i], v[i + 1], v[i + 2]}, v[i + 3]});
      break;
    case TrackProperty::Material: {
      Material& m = o->material;
      m.ambient = float(std::max(0.0, v[0]));
      m.diffuse = float(std::max(0.0, v[1]));
      m.specular = float(std::max(0.0, v[2]));
      m.shininess = float(std::max(0.0, v[3]));
      m.emissive = glm::max(glm::vec3(float(v[4]), float(v[5]), float(v[6])), glm::vec3(0.0f));
      break;
    }
    case TrackProperty::Visible: o->visible = v[0] >= 0.5; break;
    case TrackProperty::TimeIndex: {
      // A cubic may overshoot the keys: the time points loaded bound it.
      long n = std::lround(v[0]);
      if (!track.sources.empty())
        n = std::clamp<long>(n, track.sources.begin()->first, track.sources.rbegin()->first);
      const auto it = track.sources.find(int(n));
      if (it == track.sources.end())
        throw ArgumentError(track.jsonPointer + ": time point " + std::to_string(n) + " was not loaded");
      o->source = it->second;
      break;
    }
    case TrackProperty::CameraPosition: c.position = vec3Of(v); break;
    case TrackProperty::CameraTarget: c.target = vec3Of(v); break;
    case TrackProperty::CameraUp: c.up = vec3Of(v); break;
    case TrackProperty::CameraFov: c.fovDegrees = v[0]; break;
    case TrackProperty::CameraHeight: c.heightMm = v[0]; break;
    case TrackProperty::CameraOrbit: {
      const double len = glm::length(c.up);
      if (!(len > 0.0)) throw ArgumentError(track.jsonPointer + ": orbit about a zero up vector");
      const glm::dquat q = glm::angleAxis(glm::radians(v[0]), c.up / len);
      c.position = c.target + q * (c.position - c.target);
      break;
    }
    case TrackProperty::LightDirection: l->direction = vec3Of(v); break;
    case TrackProperty::LightColor: l->color = glm::max(glm::vec3(vec3Of(v)), glm::vec3(0.0f)); break;
    case TrackProperty::LightIntensity: l->intensity = float(std::max(0.0, v[0])); break;
  }
}

}  // namespace

Scene sceneAt(const Scene& base, const Animation& animation, double t) {
  Scene s = base;
  for (const Track& track : animation.tracks) apply(s, track, track.valueAt(t));
  return s;
}

}  // namespace vobj::render
