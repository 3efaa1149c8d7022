// The "animation" of a scene file (docs/scene-format.md, "Animation"): tracks parsed into
// coordinates (animation.h), checked against the scene's objects and lights, and the time points
// of TimeIndex tracks built as DataSources.
#include <algorithm>
#include <set>

#include <nlohmann/json.hpp>

#include "vobj/render/scene/animation.h"
#include "vobj/render/scene/validate.h"
#include "scene/scene_json.h"

namespace vobj::render::detail {

namespace {

struct PropertyName {
  const char* name;
  TrackProperty property;
};
constexpr PropertyName kObjectProperties[] = {
    {"transform", TrackProperty::Transform}, {"transfer", TrackProperty::Transfer},
    {"opacity", TrackProperty::Opacity},     {"clip_planes", TrackProperty::ClipPlanes},
    {"material", TrackProperty::Material},   {"visible", TrackProperty::Visible},
    {"time_index", TrackProperty::TimeIndex}};
constexpr PropertyName kCameraProperties[] = {
    {"position", TrackProperty::CameraPosition}, {"target", TrackProperty::CameraTarget},
    {"up", TrackProperty::CameraUp},             {"fov_degrees", TrackProperty::CameraFov},
    {"height_mm", TrackProperty::CameraHeight},  {"orbit_degrees", TrackProperty::CameraOrbit}};
constexpr PropertyName kLightProperties[] = {{"direction", TrackProperty::LightDirection},
                                             {"color", TrackProperty::LightColor},
                                             {"intensity", TrackProperty::LightIntensity}};

template <std::size_t N>
TrackProperty propertyNamed(const Reader& r, const std::string& name, const PropertyName (&table)[N],
                            const std::string& ptr, const char* what) {
  std::string list;
  for (const PropertyName& p : table) {
    if (name == p.name) return p.property;
    list += (list.empty() ? "" : ", ") + std::string(p.name);
  }
  r.fail(ptr, "unknown " + std::string(what) + " property '" + shown(name) + "' (known: " + list + ")");
}

std::vector<double> transformValue(const Reader& r, const json& v, const std::string& ptr) {
  r.keys(v, ptr, {"translate", "rotate", "scale"});
  dvec3 t(0.0), s(1.0);
  glm::dquat q(1.0, 0.0, 0.0, 0.0);
  if (const json* x = r.opt(v, "translate")) t = r.vec3(*x, child(ptr, "translate"));
  if (const json* x = r.opt(v, "scale")) {
    const std::string sp = child(ptr, "scale");
    s = x->is_number() ? dvec3(r.number(*x, sp)) : r.vec3(*x, sp);
    for (int a = 0; a < 3; ++a)
      if (!(std::abs(s[a]) >= 1e-6 && std::abs(s[a]) <= 1e6)) r.fail(sp, "scale must be within 1e-6 to 1e6 in magnitude");
  }
  if (const json* x = r.opt(v, "rotate")) {
    const std::string rp = child(ptr, "rotate");
    r.keys(*x, rp, {"axis", "degrees"});
    const dvec3 axis = r.nonZeroVec3(r.req(*x, rp, "axis"), child(rp, "axis"), "rotation axis");
    const double len = glm::length(axis);
    if (!std::isfinite(len)) r.fail(child(rp, "axis"), "rotation axis is too long");
    const double deg = r.number(r.req(*x, rp, "degrees"), child(rp, "degrees"));
    q = glm::angleAxis(glm::radians(deg), axis / len);
  }
  return transformCoordinates(t, q, s);
}

std::vector<double> transferValue(const TransferFunction& tf) {
  std::vector<double> v;
  for (const TransferPoint& p : tf.points()) v.insert(v.end(), {p.value, p.rgb.r, p.rgb.g, p.rgb.b, p.alpha});
  return v;
}

std::vector<double> materialValue(const Material& m) {
  return {m.ambient, m.diffuse, m.specular, m.shininess, m.emissive.r, m.emissive.g, m.emissive.b};
}

// One key's value as coordinates. `object` is the animated object's spec for object properties.
std::vector<double> keyValue(const Reader& r, const Track& t, const json& v, const std::string& ptr,
                             const ObjectSpec* object, std::vector<TransferFunction>& transfers) {
  switch (t.property) {
    case TrackProperty::Transform: return transformValue(r, v, ptr);
    case TrackProperty::Transfer: transfers.push_back(parseTransfer(r, v, ptr)); return {};
    case TrackProperty::Opacity: return {r.number(v, ptr, 0.0, 1e6, "opacity")};
    case TrackProperty::ClipPlanes: {
      std::vector<double> out;
      for (const ClipPlane& c : parseClipPlanes(r, v, ptr)) out.insert(out.end(), {c.normal.x, c.normal.y, c.normal.z, c.offset});
      return out;
    }
    case TrackProperty::Material: return materialValue(parseMaterial(r, v, ptr, object->object.material));
    case TrackProperty::Visible: return {r.boolean(v, ptr) ? 1.0 : 0.0};
    case TrackProperty::TimeIndex: return {double(r.integer(v, ptr, 0, 1 << 20))};
    case TrackProperty::CameraPosition:
    case TrackProperty::CameraTarget: {
      const dvec3 p = r.vec3(v, ptr);
      return {p.x, p.y, p.z};
    }
    case TrackProperty::CameraUp:
    case TrackProperty::LightDirection: {
      const dvec3 d = r.nonZeroVec3(v, ptr, "direction");
      return {d.x, d.y, d.z};
    }
    case TrackProperty::CameraFov: return {r.number(v, ptr, 1e-3, 179.999, "fov_degrees")};
    case TrackProperty::CameraHeight: return {r.number(v, ptr, 1e-6, 1e9, "height_mm")};
    case TrackProperty::CameraOrbit: return {r.number(v, ptr, -1e6, 1e6, "orbit_degrees")};
    case TrackProperty::LightColor: {
      const glm::vec3 c = r.color(v, ptr);
      return {c.r, c.g, c.b};
    }
    case TrackProperty::LightIntensity: return {r.number(v, ptr, 0.0, 1e6, "intensity")};
  }
  return {};
}

// Transfer keys as coordinates of the same length: keys with the same number of points
// interpolate point by point (points move); otherwise every key is resampled at the union of all
// keys' point values, which is exact for piecewise-linear functions (a cross-fade).
void transferCoordinates(Track& t, const std::vector<TransferFunction>& tfs) {
  bool same = true;
  for (const TransferFunction& tf : tfs) same = same && tf.points().size() == tfs[0].points().size();
  if (same) {
    for (std::size_t i = 0; i < tfs.size(); ++i) t.keys[i].value = transferValue(tfs[i]);
    return;
  }
  std::set<float> values;
  for (const TransferFunction& tf : tfs)
    for (const TransferPoint& p : tf.points()) values.insert(p.value);
  for (std::size_t i = 0; i < tfs.size(); ++i) {
    std::vector<double>& v = t.keys[i].value;
    v.clear();
    for (const float x : values) {
      const glm::vec4 c = tfs[i].evaluate(x);
      v.insert(v.end(), {x, c.r, c.g, c.b, c.a});
    }
  }
}

}  // namespace

Animation parseAnimation(const Reader& r, const json& a, const std::vector<ObjectSpec>& objects,
                         std::size_t lightCount) {
  const std::string ap = "/animation";
  r.keys(a, ap, {"duration", "fps", "tracks"});
  Animation out;
  out.text = a.dump();
  if (const json* x = r.opt(a, "duration")) out.duration = r.number(*x, child(ap, "duration"), 0.0, 1e6, "duration");
  if (const json* x = r.opt(a, "fps")) out.fps = r.number(*x, child(ap, "fps"), 1e-3, 1000.0, "fps");
  const std::string tp = child(ap, "tracks");
  const json& tracks = r.req(a, ap, "tracks");
  r.array(tracks, tp);
  for (std::size_t i = 0; i < tracks.size(); ++i) {
    const std::string ptr = child(tp, i);
    const json& j = tracks[i];
    r.keys(j, ptr, {"object", "light", "property", "interpolation", "pivot", "keys"});
    Track t;
    t.jsonPointer = ptr;
    const std::string pp = child(ptr, "property");
    const std::string prop = r.string(r.req(j, ptr, "property"), pp);
    const json* obj = r.opt(j, "object");
    const json* light = r.opt(j, "light");
    const ObjectSpec* object = nullptr;
    if (obj && light) r.fail(child(ptr, "light"), "a track animates an object, a light or the camera: not both");
    if (obj) {
      const std::string id = r.string(*obj, child(ptr, "object"));
      const auto it = std::find_if(objects.begin(), objects.end(), [&](const ObjectSpec& o) { return o.object.id == id; });
      if (it == objects.end()) r.fail(child(ptr, "object"), "no object with id '" + shown(id) + "'");
      object = &*it;
      t.index = int(it - objects.begin());
      t.property = propertyNamed(r, prop, kObjectProperties, pp, "object");
    } else if (light) {
      t.index = int(r.integer(*light, child(ptr, "light"), 0, 1 << 20));
      if (std::size_t(t.index) >= lightCount)
        r.fail(child(ptr, "light"), "no light " + std::to_string(t.index) + " (the scene has " +
                                        std::to_string(lightCount) + ")");
      t.property = propertyNamed(r, prop, kLightProperties, pp, "light");
    } else {
      t.property = propertyNamed(r, prop, kCameraProperties, pp, "camera");
    }
    const bool discrete = t.property == TrackProperty::Visible;
    t.interpolation = discrete || t.property == TrackProperty::TimeIndex ? Interpolation::Step : Interpolation::Linear;
    if (const json* x = r.opt(j, "interpolation")) {
      const std::string ip = child(ptr, "interpolation");
      const std::string s = r.string(*x, ip);
      if (s == "step")
        t.interpolation = Interpolation::Step;
      else if (s == "linear")
        t.interpolation = Interpolation::Linear;
      else if (s == "smooth")
        t.interpolation = Interpolation::Smooth;
      else
        r.fail(ip, "unknown interpolation '" + shown(s) + "' (known: step, linear, smooth)");
      if (discrete && t.interpolation != Interpolation::Step) r.fail(ip, "'" + prop + "' has no values between keys: use step");
    }
    if (const json* x = r.opt(j, "pivot")) {
      if (t.property != TrackProperty::Transform) r.fail(child(ptr, "pivot"), "a pivot belongs to a transform track");
      t.pivot = r.vec3(*x, child(ptr, "pivot"));
    }
    const std::string kp = child(ptr, "keys");
    const json& keys = r.req(j, ptr, "keys");
    r.array(keys, kp);
    if (keys.empty()) r.fail(kp, "a track needs at least one key");
    std::vector<TransferFunction> transfers;
    for (std::size_t k = 0; k < keys.size(); ++k) {
      const std::string kk = child(kp, k);
      r.keys(keys[k], kk, {"time", "value"});
      TrackKey key;
      key.time = r.number(r.req(keys[k], kk, "time"), child(kk, "time"), 0.0, 1e6, "time");
      if (k > 0 && !(key.time > t.keys.back().time))
        r.fail(child(kk, "time"), "key times must increase (previous key at " + std::to_string(t.keys.back().time) + " s)");
      key.value = keyValue(r, t, r.req(keys[k], kk, "value"), child(kk, "value"), object, transfers);
      if (k > 0 && key.value.size() != t.keys.back().value.size() && t.property == TrackProperty::ClipPlanes)
        r.fail(child(kk, "value"), "every key of a clip_planes track needs the same number of planes");
      t.keys.push_back(std::move(key));
    }
    if (t.property == TrackProperty::Transfer) transferCoordinates(t, transfers);
    if (t.property == TrackProperty::Transform)  // short arc: each quaternion on the side of the one before
      for (std::size_t k = 1; k < t.keys.size(); ++k) {
        const glm::dquat p = rotationOf(t.keys[k - 1].value), q = rotationOf(t.keys[k].value);
        if (glm::dot(p, q) < 0.0) t.keys[k].value = transformCoordinates(
                                      {t.keys[k].value[0], t.keys[k].value[1], t.keys[k].value[2]}, -q,
                                      {t.keys[k].value[3], t.keys[k].value[4], t.keys[k].value[5]});
      }
    out.tracks.push_back(std::move(t));
  }
  return out;
}

void buildAnimationSources(const Reader& r, Animation& animation, const SceneSpec& spec,
                           const std::vector<std::shared_ptr<DataSource>>& built, const SourceResolver& resolver) {
  for (Track& t : animation.tracks) {
    if (t.property != TrackProperty::TimeIndex) continue;
    const ObjectSpec& o = spec.objects[std::size_t(t.index)];
    std::size_t si = 0;
    while (si < spec.sources.size() && spec.sources[si].id != o.source) ++si;
    if (si == spec.sources.size()) r.fail(child(o.jsonPointer, "source"), "no source with id '" + shown(o.source) + "'");
    const SourceSpec& base = spec.sources[si];
    // Step tracks show the keys' time points; linear and smooth ones every time point from the
    // smallest to the largest key (a playback).
    std::vector<std::pair<int, std::size_t>> wanted;  // time point, key naming it (for errors)
    int lo = int(t.keys[0].value[0]), hi = lo;
    std::size_t kLo = 0;
    for (std::size_t k = 0; k < t.keys.size(); ++k) {
      const int n = int(t.keys[k].value[0]);
      wanted.emplace_back(n, k);
      if (n < lo) lo = n, kLo = k;
      hi = std::max(hi, n);
    }
    if (t.interpolation != Interpolation::Step)
      for (int n = lo; n <= hi; ++n) wanted.emplace_back(n, kLo);
    for (const auto& [n, k] : wanted) {
      if (t.sources.count(n)) continue;
      SourceSpec s = base;
      if (s.phantom) {
        const auto params = synth::phantomParameters(s.phantom->generator);
        if (std::find(params.begin(), params.end(), "phase") == params.end())
          r.fail(child(child(child(t.jsonPointer, "keys"), k), "value"),
                 "source '" + base.id + "' is the phantom '" + s.phantom->generator + "', which has no time points");
        if (s.phantom->params["phase"] == double(n)) {
          t.sources[n] = built[si];
          continue;
        }
        s.phantom->params["phase"] = double(n);
      } else {
        if (s.timeIndex.value_or(0) == n) {
          t.sources[n] = built[si];
          continue;
        }
        s.timeIndex = n;
      }
      t.sources[n] = buildSource(r, s, resolver);
    }
  }
}

namespace {

// Keeps everything: a plane of normal n that just touches the object's box from outside, so a
// bookmark's clip plane sweeps in from the edge where the state before had none.
ClipPlane touchingPlane(const VObject& o, const dvec3& n) {
  const Volume& v = o.source->volume();
  const glm::ivec3 d = v.dims();
  double most = -1e300;
  for (int c = 0; c < 8; ++c) {
    const dvec3 ijk((c & 1) ? d.x - 0.5 : -0.5, (c & 2) ? d.y - 0.5 : -0.5, (c & 4) ? d.z - 0.5 : -0.5);
    most = std::max(most, glm::dot(n, v.worldPosition(ijk)));
  }
  return {n, most + 1e-3 * glm::length(n)};
}

Track keyedTrack(TrackProperty property, int index, Interpolation interpolation, const std::string& ptr) {
  Track t;
  t.property = property;
  t.index = index;
  t.interpolation = interpolation;
  t.jsonPointer = ptr;
  return t;
}

}  // namespace

void buildPresentationTracks(Presentation& p, const Scene& scene,
                             const std::vector<CameraBookmark>& bookmarks) {
  p.tracks = {};
  if (p.empty()) return;
  const std::size_t n = p.steps.size();
  std::vector<const CameraBookmark*> marks;
  for (const PresentationStep& s : p.steps) {
    const auto it = std::find_if(bookmarks.begin(), bookmarks.end(),
                                 [&](const CameraBookmark& b) { return b.name == s.bookmark; });
    if (it == bookmarks.end())
      throw ArgumentError("presentation step " + std::to_string(marks.size()) + " names no bookmark ('" +
                          shown(s.bookmark) + "')");
    if (std::find_if(it + 1, bookmarks.end(),
                     [&](const CameraBookmark& b) { return b.name == s.bookmark; }) != bookmarks.end())
      throw ArgumentError("several bookmarks are named '" + shown(s.bookmark) +
                          "', which the presentation shows: rename one");
    marks.push_back(&*it);
  }
  const std::string ptr = "/presentation";
  const auto camera = [&](std::size_t k) -> const Camera& {
    return k == 0 ? scene.camera : marks[k - 1]->camera;
  };
  using Get = std::vector<double> (*)(const Camera&);
  const std::pair<TrackProperty, Get> cameraProperties[] = {
      {TrackProperty::CameraPosition,
       [](const Camera& c) {
         return std::vector<double>{c.position.x, c.position.y, c.position.z};
       }},
      {TrackProperty::CameraTarget,
       [](const Camera& c) {
         return std::vector<double>{c.target.x, c.target.y, c.target.z};
       }},
      {TrackProperty::CameraUp,
       [](const Camera& c) {
         return std::vector<double>{c.up.x, c.up.y, c.up.z};
       }},
      {TrackProperty::CameraFov, [](const Camera& c) { return std::vector<double>{c.fovDegrees}; }},
      {TrackProperty::CameraHeight, [](const Camera& c) { return std::vector<double>{c.heightMm}; }}};
  for (const auto& [property, get] : cameraProperties) {
    Track t = keyedTrack(property, 0, Interpolation::Linear, ptr);
    for (std::size_t k = 0; k <= n; ++k) t.keys.push_back({double(k), get(camera(k))});
    p.tracks.tracks.push_back(std::move(t));
  }
  for (std::size_t oi = 0; oi < scene.objects.size(); ++oi) {
    const VObject& o = scene.objects[oi];
    // Each key's state of this object (null: the bookmark leaves it as the scene has it).
    std::vector<const ObjectState*> st(n + 1, nullptr);
    bool transfer = false, opacity = false, clip = false, visible = false;
    for (std::size_t k = 1; k <= n; ++k)
      for (const ObjectState& s : marks[k - 1]->objects)
        if (s.object == o.id) {
          st[k] = &s;
          transfer = transfer || s.transfer.has_value();
          opacity = opacity || s.opacity.has_value();
          clip = clip || s.clipPlanes.has_value();
          visible = visible || s.visible.has_value();
        }
    const int index = int(oi);
    if (transfer) {  // before opacity, which scales the transfer function in place
      Track t = keyedTrack(TrackProperty::Transfer, index, Interpolation::Linear, ptr);
      std::vector<TransferFunction> tfs;
      for (std::size_t k = 0; k <= n; ++k) {
        tfs.push_back(st[k] && st[k]->transfer ? *st[k]->transfer : o.transfer);
        t.keys.push_back({double(k), {}});
      }
      transferCoordinates(t, tfs);
      p.tracks.tracks.push_back(std::move(t));
    }
    if (opacity) {
      Track t = keyedTrack(TrackProperty::Opacity, index, Interpolation::Linear, ptr);
      for (std::size_t k = 0; k <= n; ++k)
        t.keys.push_back({double(k), {st[k] && st[k]->opacity ? *st[k]->opacity : 1.0}});
      p.tracks.tracks.push_back(std::move(t));
    }
    if (clip) {
      std::vector<std::vector<ClipPlane>> planes;
      std::size_t most = 0;
      for (std::size_t k = 0; k <= n; ++k) {
        planes.push_back(st[k] && st[k]->clipPlanes ? *st[k]->clipPlanes : o.clipPlanes);
        most = std::max(most, planes.back().size());
      }
      // Every key gets `most` planes: a missing plane j touches the box with the normal of the
      // nearest key that has a plane j.
      Track t = keyedTrack(TrackProperty::ClipPlanes, index, Interpolation::Linear, ptr);
      for (std::size_t k = 0; k <= n; ++k) {
        std::vector<double> v;
        for (std::size_t j = 0; j < most; ++j) {
          ClipPlane c;
          if (j < planes[k].size()) {
            c = planes[k][j];
          } else {
            std::size_t nearest = 0, distance = n + 2;
            for (std::size_t q = 0; q <= n; ++q) {
              const std::size_t dq = q > k ? q - k : k - q;
              if (j < planes[q].size() && dq < distance) nearest = q, distance = dq;
            }
            c = touchingPlane(o, planes[nearest][j].normal);
          }
          v.insert(v.end(), {c.normal.x, c.normal.y, c.normal.z, c.offset});
        }
        t.keys.push_back({double(k), std::move(v)});
      }
      p.tracks.tracks.push_back(std::move(t));
    }
    if (visible) {
      // Shown from the start of the transition to a step that shows it, hidden at its end.
      Track t = keyedTrack(TrackProperty::Visible, index, Interpolation::Step, ptr);
      double before = o.visible ? 1.0 : 0.0;
      t.keys.push_back({0.0, {before}});
      for (std::size_t k = 1; k <= n; ++k) {
        const double now = st[k] && st[k]->visible ? (*st[k]->visible ? 1.0 : 0.0) : (o.visible ? 1.0 : 0.0);
        t.keys.push_back({now > before ? double(k - 1) + 1e-9 : double(k), {now}});
        before = now;
      }
      p.tracks.tracks.push_back(std::move(t));
    }
  }
  p.tracks.duration = double(n);
}

}  // namespace vobj::render::detail

namespace vobj::render {

namespace {
// `text` with every track of object `id` renamed to `to` or, when `to` is null, removed.
std::string editTracksText(const std::string& text, const std::string& id, const std::string* to) {
  if (text.empty()) return text;
  nlohmann::json a = nlohmann::json::parse(text);
  auto& tracks = a["tracks"];
  for (std::size_t i = tracks.size(); i-- > 0;) {
    auto& t = tracks[i];
    if (!t.is_object() || !t.contains("object") || t["object"] != id) continue;
    if (to)
      t["object"] = *to;
    else
      tracks.erase(i);
  }
  return a.dump();
}
}  // namespace

Animation renameObjectTracks(const Animation& animation, const std::string& from, const std::string& to) {
  Animation out = animation;
  out.text = editTracksText(animation.text, from, &to);
  return out;
}

Animation dropObjectTracks(const Animation& animation, const std::string& id, int index) {
  Animation out = animation;
  out.text = editTracksText(animation.text, id, nullptr);
  std::erase_if(out.tracks, [&](const Track& t) { return isObjectProperty(t.property) && t.index == index; });
  for (Track& t : out.tracks)
    if (isObjectProperty(t.property) && t.index > index) --t.index;
  return out;
}

Animation moveObjectTracks(const Animation& animation, int from, int to) {
  Animation out = animation;
  for (Track& t : out.tracks) {
    if (!isObjectProperty(t.property)) continue;
    if (t.index == from)
      t.index = to;
    else if (from < to && t.index > from && t.index <= to)
      --t.index;
    else if (to < from && t.index >= to && t.index < from)
      ++t.index;
  }
  return out;
}

void buildPresentation(Presentation& presentation, const Scene& scene,
                       const std::vector<CameraBookmark>& bookmarks) {
  detail::buildPresentationTracks(presentation, scene, bookmarks);
}

}  // namespace vobj::render
