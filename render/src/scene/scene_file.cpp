#include "vobj/render/scene/scene_file.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "vobj/core/atomic_file.h"
#include "vobj/core/error.h"
#include "vobj/render/scene/validate.h"
#include "scene/scene_json.h"

namespace vobj::render {

using nlohmann::json;

namespace {

using namespace detail;

// -- parsing -------------------------------------------------------------------------------------

VoxelType parseVoxelType(const Reader& r, const json& v, const std::string& ptr) {
  const std::string s = r.string(v, ptr);
  for (VoxelType t : {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16, VoxelType::Float32})
    if (s == toJsonName(t)) return t;
  r.fail(ptr, "unknown voxel type '" + s + "' (known: uint8, int16, uint16, float32)");
}

synth::PhantomSpec parsePhantom(const Reader& r, const json& v, const std::string& ptr) {
  r.keys(v, ptr, {"generator", "dims", "spacing", "type", "params"});
  synth::PhantomSpec p;
  const std::string gp = child(ptr, "generator");
  p.generator = r.string(r.req(v, ptr, "generator"), gp);
  const auto gens = synth::phantomGenerators();
  if (std::find(gens.begin(), gens.end(), p.generator) == gens.end()) {
    std::string list;
    for (const auto& g : gens) list += (list.empty() ? "" : ", ") + g;
    r.fail(gp, "unknown phantom generator '" + p.generator + "' (known: " + list + ")");
  }
  if (const json* d = r.opt(v, "dims")) {
    const std::string dp = child(ptr, "dims");
    r.array(*d, dp);
    if (d->size() != 3) r.fail(dp, "expected 3 integers");
    glm::ivec3 dims;
    for (int i = 0; i < 3; ++i)
      dims[i] = int(r.integer((*d)[std::size_t(i)], child(dp, std::size_t(i)), 1, 4096));
    if (double(dims.x) * dims.y * dims.z > double(1 << 28))
      r.fail(dp, "phantom of more than 2^28 voxels: generate it as a file instead");
    p.dims = dims;
  }
  if (const json* s = r.opt(v, "spacing")) {
    const dvec3 sp = r.vec3(*s, child(ptr, "spacing"));
    if (!(sp.x > 0 && sp.y > 0 && sp.z > 0)) r.fail(child(ptr, "spacing"), "spacing must be positive");
    p.spacing = sp;
  }
  if (const json* t = r.opt(v, "type")) p.type = parseVoxelType(r, *t, child(ptr, "type"));
  if (const json* params = r.opt(v, "params")) {
    const std::string pp = child(ptr, "params");
    r.object(*params, pp);
    const auto allowed = synth::phantomParameters(p.generator);
    for (auto it = params->begin(); it != params->end(); ++it) {
      if (std::find(allowed.begin(), allowed.end(), it.key()) == allowed.end()) {
        std::string list;
        for (const auto& a : allowed) list += (list.empty() ? "" : ", ") + a;
        r.fail(child(pp, it.key()), "unknown parameter '" + it.key() + "' of phantom '" + p.generator +
                                        "' (allowed: " + (list.empty() ? "none" : list) + ")");
      }
      p.params[it.key()] = r.number(*it, child(pp, it.key()));
    }
  }
  return p;
}

}  // namespace

TransferFunction detail::parseTransfer(const Reader& r, const json& v, const std::string& ptr) {
  r.array(v, ptr);
  std::vector<TransferPoint> pts;
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string pp = child(ptr, i);
    const json& e = v[i];
    r.array(e, pp);
    if (e.size() != 5)
      r.fail(pp,
             "a transfer point is [value, r, g, b, alpha], found " + std::to_string(e.size()) + " numbers");
    TransferPoint p;
    p.value = float(r.number(e[0], child(pp, 0), -1e30, 1e30, "value"));  // within float
    for (int c = 0; c < 3; ++c)
      p.rgb[c] = float(r.number(e[std::size_t(c + 1)], child(pp, std::size_t(c + 1)), 0.0, 1e6, "colour"));
    p.alpha = float(r.number(e[4], child(pp, 4), 0.0, 1.0, "alpha"));
    pts.push_back(p);
  }
  return TransferFunction(std::move(pts));
}

Material detail::parseMaterial(const Reader& r, const json& v, const std::string& ptr, Material base) {
  r.keys(v, ptr, {"ambient", "diffuse", "specular", "shininess", "emissive"});
  Material m = base;
  if (const json* x = r.opt(v, "ambient"))
    m.ambient = float(r.number(*x, child(ptr, "ambient"), 0.0, 1e6, "ambient"));
  if (const json* x = r.opt(v, "diffuse"))
    m.diffuse = float(r.number(*x, child(ptr, "diffuse"), 0.0, 1e6, "diffuse"));
  if (const json* x = r.opt(v, "specular"))
    m.specular = float(r.number(*x, child(ptr, "specular"), 0.0, 1e6, "specular"));
  if (const json* x = r.opt(v, "shininess"))
    m.shininess = float(r.number(*x, child(ptr, "shininess"), 0.0, 1e6, "shininess"));
  if (const json* x = r.opt(v, "emissive")) m.emissive = r.color(*x, child(ptr, "emissive"));
  return m;
}

dmat4 detail::parseTransform(const Reader& r, const json& v, const std::string& ptr) {
  r.keys(v, ptr, {"translate", "rotate", "scale", "matrix"});
  dmat4 m(1.0);
  if (const json* mat = r.opt(v, "matrix")) {
    const std::string mp = child(ptr, "matrix");
    if (v.size() > 1) r.fail(mp, "'matrix' excludes 'translate', 'rotate' and 'scale'");
    const auto n = r.numbers(*mat, mp, 16);
    for (int row = 0; row < 4; ++row)
      for (int col = 0; col < 4; ++col) m[col][row] = n[std::size_t(row * 4 + col)];
    if (const auto p = checkWorldFromObject(m)) r.fail(mp, p->message);
    return m;
  }
  dmat4 s(1.0), rot(1.0), t(1.0);
  if (const json* x = r.opt(v, "scale")) {
    const std::string sp = child(ptr, "scale");
    dvec3 sc;
    if (x->is_number())
      sc = dvec3(r.number(*x, sp));
    else
      sc = r.vec3(*x, sp);
    // 1e-6 to 1e6 per axis: beyond that the voxel-to-world matrix is singular in practice.
    for (int a = 0; a < 3; ++a)
      if (!(std::abs(sc[a]) >= 1e-6 && std::abs(sc[a]) <= 1e6)) r.fail(sp, "scale must be within 1e-6 to 1e6 in magnitude");
    s = scaling(sc);
  }
  if (const json* x = r.opt(v, "rotate")) {
    const std::string rp = child(ptr, "rotate");
    r.keys(*x, rp, {"axis", "degrees"});
    const dvec3 axis = r.nonZeroVec3(r.req(*x, rp, "axis"), child(rp, "axis"), "rotation axis");
    const double deg = r.number(r.req(*x, rp, "degrees"), child(rp, "degrees"));
    try {
      rot = rotation(axis, deg);
    } catch (const GeometryError& e) {  // an axis whose length overflows
      r.fail(child(rp, "axis"), e.message());
    }
  }
  if (const json* x = r.opt(v, "translate")) t = translation(r.vec3(*x, child(ptr, "translate")));
  const dmat4 m2 = t * rot * s;
  if (const auto p = checkWorldFromObject(m2)) r.fail(ptr, p->message);
  return m2;
}

namespace {

// The document as JSON. Duplicate keys are refused (the JSON library would keep the last one
// silently): the callback tracks the position of every key as a JSON pointer.
json parseJson(const Reader& r, std::string_view text, const std::filesystem::path& file) {
  struct Frame {
    bool array = false;
    std::size_t index = 0;
    std::string key;
    std::set<std::string> seen;
  };
  std::vector<Frame> frames;
  const auto pointerTo = [&](const std::string& key) {
    std::string ptr;
    for (std::size_t i = 0; i + 1 < frames.size(); ++i)
      ptr = frames[i].array ? child(ptr, frames[i].index) : child(ptr, frames[i].key);
    return child(ptr, key);
  };
  const json::parser_callback_t track = [&](int, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start: frames.emplace_back(); break;
      case json::parse_event_t::array_start:
        frames.emplace_back();
        frames.back().array = true;
        break;
      case json::parse_event_t::key: {
        const std::string k = parsed.get<std::string>();
        if (!frames.back().seen.insert(k).second) r.fail(pointerTo(k), "duplicate key '" + shown(k) + "'");
        frames.back().key = k;
        break;
      }
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        frames.pop_back();
        if (!frames.empty() && frames.back().array) ++frames.back().index;
        break;
      case json::parse_event_t::value:
        if (!frames.empty() && frames.back().array) ++frames.back().index;
        break;
    }
    return true;
  };
  try {
    return json::parse(text.begin(), text.end(), track);
  } catch (const json::out_of_range& e) {  // a number beyond double, e.g. 1e999
    std::string what = e.what();
    const auto pos = what.find("number overflow");
    throw SceneError("invalid JSON: " + (pos != std::string::npos ? what.substr(pos) : what),
                     ErrorContext{file.string(), "", ""});
  } catch (const json::parse_error& e) {
    std::size_t line = 1, col = 1;
    for (std::size_t i = 0; i + 1 < e.byte && i < text.size(); ++i) {
      if (text[i] == '\n')
        ++line, col = 1;
      else
        ++col;
    }
    std::string what = e.what();
    const auto pos = what.find("parse error");
    if (pos != std::string::npos) what = what.substr(pos);
    throw SceneError(
        "invalid JSON at line " + std::to_string(line) + ", column " + std::to_string(col) + ": " + what,
        ErrorContext{file.string(), "", ""});
  }
}

// A path as written, and made absolute against the scene file's folder.
std::filesystem::path resolvedPath(const std::string& path, const std::filesystem::path& base) {
  return std::filesystem::path(path).is_absolute() ? std::filesystem::path(path) : base / path;
}

SourceSpec parseSource(const Reader& r, const json& s, const std::string& sp, const std::filesystem::path& base) {
  r.keys(s, sp,
         {"id", "path", "series_uid", "stack", "time_index", "label_path", "phantom", "label_phantom", "units"});
  SourceSpec spec;
  spec.jsonPointer = sp;
  spec.id = r.string(r.req(s, sp, "id"), child(sp, "id"));
  if (spec.id.empty()) r.fail(child(sp, "id"), "source id must not be empty");
  const json* path = r.opt(s, "path");
  const json* phantom = r.opt(s, "phantom");
  if (!path && !phantom) r.fail(sp, "a source needs 'path' or 'phantom'");
  if (path && phantom) r.fail(child(sp, "phantom"), "'phantom' excludes 'path'");
  if (path) {
    spec.path = r.string(*path, child(sp, "path"));
    if (spec.path.empty()) r.fail(child(sp, "path"), "path must not be empty");
    spec.resolved = resolvedPath(spec.path, base);
  }
  if (phantom) spec.phantom = parsePhantom(r, *phantom, child(sp, "phantom"));
  if (const json* x = r.opt(s, "series_uid")) spec.seriesUid = r.string(*x, child(sp, "series_uid"));
  if (const json* x = r.opt(s, "time_index"))
    spec.timeIndex = int(r.integer(*x, child(sp, "time_index"), 0, 1 << 20));
  if (const json* x = r.opt(s, "stack")) spec.stack = int(r.integer(*x, child(sp, "stack"), 0, 1 << 20));
  const json* lpath = r.opt(s, "label_path");
  const json* lphantom = r.opt(s, "label_phantom");
  if (lpath && lphantom) r.fail(child(sp, "label_phantom"), "'label_phantom' excludes 'label_path'");
  if (lpath) {
    spec.labelPath = r.string(*lpath, child(sp, "label_path"));
    if (spec.labelPath.empty()) r.fail(child(sp, "label_path"), "label_path must not be empty");
    spec.labelResolved = resolvedPath(spec.labelPath, base);
  }
  if (lphantom) spec.labelPhantom = parsePhantom(r, *lphantom, child(sp, "label_phantom"));
  if (const json* x = r.opt(s, "units")) {
    const std::string u = r.string(*x, child(sp, "units"));
    if (u == "suv")
      spec.units = SourceSpec::Units::Suv;
    else if (u != "native")
      r.fail(child(sp, "units"), "unknown units '" + shown(u) + "' (known: native, suv)");
  }
  return spec;
}

std::vector<Region> parseRegions(const Reader& r, const json& regions, const std::string& rp, const Material& base) {
  r.array(regions, rp);
  std::vector<Region> out;
  std::set<int> labels;
  for (std::size_t k = 0; k < regions.size(); ++k) {
    const std::string gp = child(rp, k);
    const json& g = regions[k];
    r.keys(g, gp, {"label", "transfer", "material"});
    Region reg;
    reg.label = int(r.integer(r.req(g, gp, "label"), child(gp, "label"), 0, 65535));
    if (!labels.insert(reg.label).second)
      r.fail(child(gp, "label"), "duplicate region label " + std::to_string(reg.label));
    reg.transfer = parseTransfer(r, r.req(g, gp, "transfer"), child(gp, "transfer"));
    reg.material = base;
    if (const json* x = r.opt(g, "material")) reg.material = parseMaterial(r, *x, child(gp, "material"), base);
    out.push_back(std::move(reg));
  }
  return out;
}

}  // namespace

std::vector<ClipPlane> detail::parseClipPlanes(const Reader& r, const json& planes, const std::string& cp) {
  r.array(planes, cp);
  std::vector<ClipPlane> out;
  for (std::size_t k = 0; k < planes.size(); ++k) {
    const std::string pp = child(cp, k);
    r.keys(planes[k], pp, {"normal", "offset"});
    ClipPlane c;
    c.normal = r.vec3(r.req(planes[k], pp, "normal"), child(pp, "normal"));
    c.offset = r.number(r.req(planes[k], pp, "offset"), child(pp, "offset"));
    if (const auto p = check(c)) r.fail(child(pp, p->key), p->message);
    out.push_back(c);
  }
  return out;
}

namespace {

// An object as written; its source is checked against `sources` (ids, and labels for regions).
ObjectSpec parseObject(const Reader& r, const json& o, const std::string& op, const std::vector<SourceSpec>& sources) {
  r.keys(o, op,
         {"id", "source", "transfer", "regions", "material", "shading", "clip_planes", "transform", "visible",
          "compositing"});
  ObjectSpec spec;
  spec.jsonPointer = op;
  VObject& obj = spec.object;
  obj.id = r.string(r.req(o, op, "id"), child(op, "id"));
  if (obj.id.empty()) r.fail(child(op, "id"), "object id must not be empty");
  spec.source = r.string(r.req(o, op, "source"), child(op, "source"));
  const auto src = std::find_if(sources.begin(), sources.end(), [&](const SourceSpec& s) { return s.id == spec.source; });
  if (src == sources.end()) r.fail(child(op, "source"), "no source with id '" + shown(spec.source) + "'");
  obj.transfer = parseTransfer(r, r.req(o, op, "transfer"), child(op, "transfer"));
  if (const json* x = r.opt(o, "material")) obj.material = parseMaterial(r, *x, child(op, "material"));
  if (const json* x = r.opt(o, "regions")) {
    obj.regions = parseRegions(r, *x, child(op, "regions"), obj.material);
    if (!obj.regions.empty() && !src->labelPhantom && src->labelPath.empty())
      r.fail(child(op, "regions"),
             "regions need a source with labels ('label_path' or 'label_phantom' of source '" + spec.source + "')");
  }
  if (const json* x = r.opt(o, "shading")) obj.shading = r.boolean(*x, child(op, "shading"));
  if (const json* x = r.opt(o, "visible")) obj.visible = r.boolean(*x, child(op, "visible"));
  if (const json* x = r.opt(o, "compositing")) {
    const std::string c = r.string(*x, child(op, "compositing"));
    if (c == "mip")
      obj.compositing = Compositing::Mip;
    else if (c != "dvr")
      r.fail(child(op, "compositing"), "unknown compositing '" + shown(c) + "' (known: dvr, mip)");
  }
  if (const json* x = r.opt(o, "clip_planes")) obj.clipPlanes = parseClipPlanes(r, *x, child(op, "clip_planes"));
  if (const json* x = r.opt(o, "transform")) obj.worldFromObject = parseTransform(r, *x, child(op, "transform"));
  return spec;
}

Camera parseCamera(const Reader& r, const json& c, const std::string& ptr) {
  r.keys(c, ptr, {"projection", "position", "target", "up", "fov_degrees", "height_mm"});
  Camera cam;
  if (const json* x = r.opt(c, "projection")) {
    const std::string p = r.string(*x, child(ptr, "projection"));
    if (p == "perspective")
      cam.projection = Camera::Projection::Perspective;
    else if (p == "orthographic")
      cam.projection = Camera::Projection::Orthographic;
    else
      r.fail(child(ptr, "projection"), "unknown projection '" + p + "' (known: perspective, orthographic)");
  }
  if (const json* x = r.opt(c, "position")) cam.position = r.vec3(*x, child(ptr, "position"));
  if (const json* x = r.opt(c, "target")) cam.target = r.vec3(*x, child(ptr, "target"));
  if (const json* x = r.opt(c, "up")) cam.up = r.vec3(*x, child(ptr, "up"));
  if (const json* x = r.opt(c, "fov_degrees")) cam.fovDegrees = r.number(*x, child(ptr, "fov_degrees"));
  if (const json* x = r.opt(c, "height_mm")) cam.heightMm = r.number(*x, child(ptr, "height_mm"));
  if (const auto p = check(cam)) r.fail(child(ptr, p->key), p->message);
  return cam;
}

// "bookmarks": named scene states, [{"name": "...", "camera": {...}, "objects": {ID: {...}}}].
std::vector<CameraBookmark> parseBookmarks(const Reader& r, const json& b,
                                           const std::vector<ObjectSpec>& objects) {
  r.array(b, "/bookmarks");
  std::vector<CameraBookmark> out;
  for (std::size_t i = 0; i < b.size(); ++i) {
    const std::string bp = child("/bookmarks", i);
    r.keys(b[i], bp, {"name", "camera", "objects"});
    CameraBookmark m;
    m.name = r.string(r.req(b[i], bp, "name"), child(bp, "name"));
    if (m.name.empty()) r.fail(child(bp, "name"), "a bookmark needs a name");
    m.camera = parseCamera(r, r.req(b[i], bp, "camera"), child(bp, "camera"));
    if (const json* os = r.opt(b[i], "objects")) {
      const std::string osp = child(bp, "objects");
      r.object(*os, osp);
      for (auto it = os->begin(); it != os->end(); ++it) {
        const std::string op = child(osp, it.key());
        if (std::none_of(objects.begin(), objects.end(),
                         [&](const ObjectSpec& o) { return o.object.id == it.key(); }))
          r.fail(op, "no object with id '" + shown(it.key()) + "'");
        r.keys(*it, op, {"transfer", "opacity", "clip_planes", "visible"});
        ObjectState st;
        st.object = it.key();
        if (const json* x = r.opt(*it, "transfer")) st.transfer = parseTransfer(r, *x, child(op, "transfer"));
        if (const json* x = r.opt(*it, "opacity"))
          st.opacity = r.number(*x, child(op, "opacity"), 0.0, 1e6, "opacity");
        if (const json* x = r.opt(*it, "clip_planes"))
          st.clipPlanes = parseClipPlanes(r, *x, child(op, "clip_planes"));
        if (const json* x = r.opt(*it, "visible")) st.visible = r.boolean(*x, child(op, "visible"));
        m.objects.push_back(std::move(st));
      }
    }
    out.push_back(std::move(m));
  }
  return out;
}

// "presentation": {"fps", "easing": "smooth" | "linear", "steps": [{"bookmark", "transition", "hold"}]}.
Presentation parsePresentation(const Reader& r, const json& p, const std::vector<CameraBookmark>& bookmarks) {
  const std::string pp = "/presentation";
  r.keys(p, pp, {"fps", "easing", "steps"});
  Presentation out;
  if (const json* x = r.opt(p, "fps")) out.fps = r.number(*x, child(pp, "fps"), 1e-3, 1000.0, "fps");
  if (const json* x = r.opt(p, "easing")) {
    const std::string t = r.string(*x, child(pp, "easing"));
    if (t != "smooth" && t != "linear")
      r.fail(child(pp, "easing"), "unknown easing '" + shown(t) + "' (known: smooth, linear)");
    out.smooth = t == "smooth";
  }
  const std::string sp = child(pp, "steps");
  const json& steps = r.req(p, pp, "steps");
  r.array(steps, sp);
  if (steps.empty()) r.fail(sp, "a presentation needs at least one step");
  for (std::size_t i = 0; i < steps.size(); ++i) {
    const std::string ip = child(sp, i);
    r.keys(steps[i], ip, {"bookmark", "transition", "hold"});
    PresentationStep s;
    s.bookmark = r.string(r.req(steps[i], ip, "bookmark"), child(ip, "bookmark"));
    const auto named = std::count_if(bookmarks.begin(), bookmarks.end(),
                                     [&](const CameraBookmark& b) { return b.name == s.bookmark; });
    if (named == 0) r.fail(child(ip, "bookmark"), "no bookmark named '" + shown(s.bookmark) + "'");
    if (named > 1)
      r.fail(child(ip, "bookmark"), "several bookmarks are named '" + shown(s.bookmark) + "': rename one");
    s.transitionS = i == 0 ? 0.0 : s.transitionS;
    if (const json* x = r.opt(steps[i], "transition"))
      s.transitionS = r.number(*x, child(ip, "transition"), 0.0, 1e5, "transition seconds");
    if (const json* x = r.opt(steps[i], "hold"))
      s.holdS = r.number(*x, child(ip, "hold"), 0.0, 1e5, "hold seconds");
    out.steps.push_back(std::move(s));
  }
  return out;
}

std::vector<Light> parseLights(const Reader& r, const json& ls) {
  r.array(ls, "/lights");
  std::vector<Light> out;
  for (std::size_t i = 0; i < ls.size(); ++i) {
    const std::string lp = child("/lights", i);
    const json& l = ls[i];
    r.keys(l, lp, {"type", "direction", "color", "intensity"});
    Light light;
    const std::string t = r.string(r.req(l, lp, "type"), child(lp, "type"));
    if (t == "headlight") {
      light.type = Light::Type::Headlight;
      if (r.opt(l, "direction")) r.fail(child(lp, "direction"), "a headlight shines from the camera: no direction");
    } else if (t == "directional") {
      light.type = Light::Type::Directional;
      light.direction = r.nonZeroVec3(r.req(l, lp, "direction"), child(lp, "direction"), "light direction");
    } else {
      r.fail(child(lp, "type"), "unknown light type '" + t + "' (known: headlight, directional)");
    }
    if (const json* x = r.opt(l, "color")) light.color = r.color(*x, child(lp, "color"));
    if (const json* x = r.opt(l, "intensity"))
      light.intensity = float(r.number(*x, child(lp, "intensity"), 0.0, 1e6, "intensity"));
    out.push_back(light);
  }
  return out;
}

glm::vec4 parseBackground(const Reader& r, const json& b) {
  r.array(b, "/background");
  if (b.size() != 4 && b.size() != 3) r.fail("/background", "expected [r, g, b, a] or [r, g, b]");
  glm::vec4 out(1.0f);
  for (std::size_t c = 0; c < b.size(); ++c)
    out[int(c)] = float(r.number(b[c], child("/background", c), 0.0, 1.0, "background component"));
  return out;
}

// Types here, ranges in validate.h (the rule every front end applies).
// "slices": {"window", "level", "overlay_opacity"}, each optional (SliceDisplay's defaults).
SliceDisplay parseSlices(const Reader& r, const json& v) {
  const std::string ptr = "/slices";
  r.keys(v, ptr, {"window", "level", "overlay_opacity"});
  SliceDisplay d;
  if (const json* x = r.opt(v, "window")) {
    d.window = r.number(*x, ptr + "/window");
    if (!(d.window > 0.0)) r.fail(ptr + "/window", "window must be positive");
  }
  if (const json* x = r.opt(v, "level")) d.level = r.number(*x, ptr + "/level");
  if (const json* x = r.opt(v, "overlay_opacity"))
    d.overlayOpacity = r.number(*x, ptr + "/overlay_opacity", 0.0, 1.0, "overlay_opacity");
  return d;
}

RenderSettings parseRender(const Reader& r, const json& rs) {
  r.keys(rs, "/render",
         {"width", "height", "step_mm", "opacity_unit_mm", "early_termination", "exact_boundaries", "pre_integration",
          "pre_integration_size", "interaction"});
  RenderSettings s;
  for (const auto& [key, edge] : {std::pair{"width", &s.width}, std::pair{"height", &s.height}})
    if (const json* x = r.opt(rs, key)) {
      const long long v = r.integer(*x, child("/render", key), -(1LL << 53), 1LL << 53);
      if (const auto p = checkImageEdge(key, v)) r.fail(child("/render", key), p->message);
      *edge = int(v);
    }
  if (const json* x = r.opt(rs, "step_mm")) s.stepMm = r.number(*x, "/render/step_mm");
  if (const json* x = r.opt(rs, "opacity_unit_mm")) s.opacityUnitMm = r.number(*x, "/render/opacity_unit_mm");
  if (const json* x = r.opt(rs, "early_termination"))
    s.earlyTermination = float(r.number(*x, "/render/early_termination", -1e30, 1e30, "early_termination"));
  if (const json* x = r.opt(rs, "exact_boundaries"))
    s.exactBoundaries = r.boolean(*x, "/render/exact_boundaries");
  if (const json* x = r.opt(rs, "pre_integration"))
    s.preIntegration = r.boolean(*x, "/render/pre_integration");
  if (const json* x = r.opt(rs, "pre_integration_size")) {
    const long long v = r.integer(*x, "/render/pre_integration_size", -(1LL << 53), 1LL << 53);
    if (const auto p = checkPreIntegrationSize(v)) r.fail("/render/pre_integration_size", p->message);
    s.preIntegrationSize = int(v);
  }
  if (const json* x = r.opt(rs, "interaction")) {
    const std::string ptr = "/render/interaction";
    r.keys(*x, ptr, {"pixel_size", "step_scale", "budget_ms"});
    if (const json* v = r.opt(*x, "pixel_size")) {
      const long long n = r.integer(*v, ptr + "/pixel_size", -(1LL << 53), 1LL << 53);
      if (const auto p = checkLodPixelSize(n)) r.fail(ptr + "/pixel_size", p->message);
      s.interaction.pixelSize = int(n);
    }
    if (const json* v = r.opt(*x, "step_scale")) s.interaction.stepScale = r.number(*v, ptr + "/step_scale");
    if (const auto p = check(s.interaction)) r.fail(child(ptr, p->key), p->message);
    if (const json* v = r.opt(*x, "budget_ms")) {
      s.interactionBudgetMs = r.number(*v, ptr + "/budget_ms");
      if (const auto p = checkInteractionBudgetMs(s.interactionBudgetMs))
        r.fail(ptr + "/budget_ms", p->message);
    }
  }
  if (const auto p = check(s)) r.fail(child("/render", p->key), p->message);
  return s;
}

// -- building ------------------------------------------------------------------------------------

// Values already in body-weight SUV (g/ml): the generated PET and DICOM Units GML.
bool isSuvUnit(const std::string& unit) {
  return unit == "SUV" || unit == "SUVbw" || unit == "GML" || unit == "G/ML";
}

// The volume with its values in body-weight SUV: the loader's factor folded into the rescale, so
// transfer functions, min/max and bricks all see SUV and no voxel is rewritten. A copy (the
// resolver's volume is shared and immutable).
std::shared_ptr<const Volume> inSuv(const Reader& r, const SourceSpec& spec, std::shared_ptr<const Volume> v) {
  const VolumeMetadata& md = v->metadata;
  if (isSuvUnit(md.valueUnit)) return v;
  if (!md.suvFactor || !(*md.suvFactor > 0.0) || !std::isfinite(*md.suvFactor)) {
    const std::string from = spec.phantom ? "phantom '" + spec.phantom->generator + "'" : "'" + spec.path + "'";
    r.fail(child(spec.jsonPointer, "units"),
           "source '" + spec.id + "' asks for SUV but " + from + " has no SUV factor (unit '" + md.valueUnit +
               "'" + (md.suvReason.empty() ? std::string(")") : "; " + md.suvReason + ")"));
  }
  auto out = std::make_shared<Volume>(*v);
  out->rescaleSlope *= *md.suvFactor;
  out->rescaleIntercept *= *md.suvFactor;
  out->metadata.valueUnit = "SUVbw";
  out->metadata.suvFactor = 1.0;
  return out;
}

// Builds the volumes of one source: files through the resolver, phantoms generated; labels must
// sit on the volume's grid.
}  // namespace

std::shared_ptr<DataSource> detail::buildSource(const Reader& r, const SourceSpec& spec, const SourceResolver& resolver) {
  const std::string& sp = spec.jsonPointer;
  const auto resolve = [&](const SourceSpec& q, const std::string& ptr) -> std::shared_ptr<const Volume> {
    if (!resolver) r.fail(ptr, "source '" + spec.id + "' names a file but no loader is available");
    std::shared_ptr<const Volume> v;
    try {
      v = resolver(q);
    } catch (const Error& e) {
      r.fail(ptr, "source '" + spec.id + "': " + e.what());
    }
    if (!v) r.fail(ptr, "source '" + spec.id + "': nothing loaded from '" + q.resolved.string() + "'");
    return v;
  };
  const auto generate = [&](const synth::PhantomSpec& p, const std::string& ptr) {
    try {
      return std::make_shared<const Volume>(synth::makePhantom(p));
    } catch (const Error& e) {
      r.fail(ptr, e.message());
    }
  };
  std::shared_ptr<const Volume> volume =
      spec.phantom ? generate(*spec.phantom, child(sp, "phantom")) : resolve(spec, child(sp, "path"));
  if (spec.units == SourceSpec::Units::Suv) volume = inSuv(r, spec, std::move(volume));
  const std::string lp = child(sp, spec.labelPhantom ? "label_phantom" : "label_path");
  std::shared_ptr<const Volume> labels;
  if (spec.labelPhantom) {
    labels = generate(*spec.labelPhantom, lp);
  } else if (!spec.labelPath.empty()) {
    SourceSpec q = spec;
    q.role = SourceSpec::Role::Labels;
    q.path = spec.labelPath;
    q.resolved = spec.labelResolved;
    q.seriesUid.clear();
    q.timeIndex.reset();
    q.stack.reset();
    q.labelGrid = volume;
    labels = resolve(q, lp);
  }
  if (labels && labels->dims() == volume->dims()) {
    // Labels are looked up by voxel index: they must sit where the voxels sit (0.01 voxel).
    const dvec3 sp0 = volume->spacing();
    const double tol = 0.01 * std::min({sp0.x, sp0.y, sp0.z});
    const glm::ivec3 n = volume->dims() - 1;
    for (const dvec3 corner : {dvec3(0.0), dvec3(n.x, 0, 0), dvec3(0, n.y, 0), dvec3(0, 0, n.z)}) {
      const double d = glm::length(volume->worldPosition(corner) - labels->worldPosition(corner));
      if (!(d <= tol))
        r.fail(lp, "label volume is not on the volume's grid (voxel corner " + std::to_string(int(corner.x)) + "," +
                       std::to_string(int(corner.y)) + "," + std::to_string(int(corner.z)) + " is " +
                       std::to_string(d) + " mm away)");
    }
  }
  try {
    return std::make_shared<DataSource>(spec.id, volume, labels);
  } catch (const Error& e) {
    r.fail(lp, e.message());
  }
}

const char* toJsonName(VoxelType t) {
  switch (t) {
    case VoxelType::UInt8:
      return "uint8";
    case VoxelType::Int16:
      return "int16";
    case VoxelType::UInt16:
      return "uint16";
    case VoxelType::Float32:
      return "float32";
  }
  return "?";
}

SceneSpec parseSceneSpec(std::string_view text, const std::filesystem::path& file) {
  const Reader r(file);
  const json doc = parseJson(r, text, file);
  r.keys(doc, "",
         {"version", "description", "sources", "objects", "camera", "lights", "background", "render",
          "bookmarks", "animation", "presentation", "slices"});
  const long long version = r.integer(r.req(doc, "", "version"), "/version", 0, 1000000);
  if (version != sceneFormatVersion)
    r.fail("/version", "unsupported scene format version " + std::to_string(version) + " (this build reads " +
                           std::to_string(sceneFormatVersion) + ")");
  if (const json* d = r.opt(doc, "description")) r.string(*d, "/description");
  const std::filesystem::path base = file.has_parent_path() ? file.parent_path() : std::filesystem::path(".");

  SceneSpec spec;
  const json& sources = r.req(doc, "", "sources");
  r.array(sources, "/sources");
  std::set<std::string> ids;
  for (std::size_t i = 0; i < sources.size(); ++i) {
    SourceSpec s = parseSource(r, sources[i], child("/sources", i), base);
    if (!ids.insert(s.id).second) r.fail(child(s.jsonPointer, "id"), "duplicate source id '" + s.id + "'");
    spec.sources.push_back(std::move(s));
  }
  const json& objects = r.req(doc, "", "objects");
  r.array(objects, "/objects");
  ids.clear();
  for (std::size_t i = 0; i < objects.size(); ++i) {
    ObjectSpec o = parseObject(r, objects[i], child("/objects", i), spec.sources);
    if (!ids.insert(o.object.id).second)
      r.fail(child(o.jsonPointer, "id"), "duplicate object id '" + o.object.id + "'");
    spec.objects.push_back(std::move(o));
  }
  if (const json* x = r.opt(doc, "camera")) spec.camera = parseCamera(r, *x, "/camera");
  if (const json* x = r.opt(doc, "bookmarks")) spec.bookmarks = parseBookmarks(r, *x, spec.objects);
  if (const json* x = r.opt(doc, "presentation"))
    spec.presentation = parsePresentation(r, *x, spec.bookmarks);
  if (const json* x = r.opt(doc, "lights")) spec.lights = parseLights(r, *x);
  if (const json* x = r.opt(doc, "background")) spec.background = parseBackground(r, *x);
  if (const json* x = r.opt(doc, "render")) spec.render = parseRender(r, *x);
  if (const json* x = r.opt(doc, "animation")) spec.animation = parseAnimation(r, *x, spec.objects, spec.lights.size());
  if (const json* x = r.opt(doc, "slices")) spec.slices = parseSlices(r, *x);
  return spec;
}

LoadedScene buildScene(const SceneSpec& spec, const std::filesystem::path& file, const SourceResolver& resolver) {
  const Reader r(file);
  LoadedScene out;
  Scene& scene = out.scene;
  std::map<std::string, std::shared_ptr<DataSource>> byId;
  for (const SourceSpec& s : spec.sources) {
    scene.sources.push_back(buildSource(r, s, resolver));
    byId[s.id] = scene.sources.back();
  }
  out.sources = spec.sources;
  for (const ObjectSpec& o : spec.objects) {
    VObject obj = o.object;
    const auto it = byId.find(o.source);
    if (it == byId.end()) r.fail(child(o.jsonPointer, "source"), "no source with id '" + shown(o.source) + "'");
    obj.source = it->second;
    scene.objects.push_back(std::move(obj));
  }
  scene.camera = spec.camera;
  scene.lights = spec.lights;
  scene.background = spec.background;
  scene.render = spec.render;
  out.bookmarks = spec.bookmarks;
  out.animation = spec.animation;
  buildAnimationSources(r, out.animation, spec, scene.sources, resolver);
  out.presentation = spec.presentation;
  buildPresentationTracks(out.presentation, scene, out.bookmarks);
  out.slices = spec.slices;
  return out;
}

LoadedScene parseScene(std::string_view text, const std::filesystem::path& file, const SourceResolver& resolver) {
  return buildScene(parseSceneSpec(text, file), file, resolver);
}

LoadedScene loadScene(const std::filesystem::path& file, const SourceResolver& resolver) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw IoError("cannot open scene file", ErrorContext{file.string(), "", ""});
  std::ostringstream ss;
  ss << in.rdbuf();
  return parseScene(ss.str(), file, resolver);
}

// -- writing -------------------------------------------------------------------------------------

namespace {

json phantomJson(const synth::PhantomSpec& p) {
  json j;
  j["generator"] = p.generator;
  if (p.dims) j["dims"] = {p.dims->x, p.dims->y, p.dims->z};
  if (p.spacing) j["spacing"] = {p.spacing->x, p.spacing->y, p.spacing->z};
  if (p.type) j["type"] = toJsonName(*p.type);
  if (!p.params.empty()) {
    json params = json::object();
    for (const auto& [k, v] : p.params) params[k] = v;
    j["params"] = params;
  }
  return j;
}

json transferJson(const TransferFunction& tf) {
  json a = json::array();
  for (const TransferPoint& p : tf.points()) a.push_back({p.value, p.rgb.r, p.rgb.g, p.rgb.b, p.alpha});
  return a;
}

json materialJson(const Material& m) {
  return {{"ambient", m.ambient},
          {"diffuse", m.diffuse},
          {"specular", m.specular},
          {"shininess", m.shininess},
          {"emissive", {m.emissive.r, m.emissive.g, m.emissive.b}}};
}

json vecJson(const dvec3& v) {
  return {v.x, v.y, v.z};
}

json clipPlanesJson(const std::vector<ClipPlane>& planes) {
  json a = json::array();
  for (const ClipPlane& c : planes) a.push_back({{"normal", vecJson(c.normal)}, {"offset", c.offset}});
  return a;
}

json cameraJson(const Camera& c) {
  return {{"projection", c.projection == Camera::Projection::Perspective ? "perspective" : "orthographic"},
          {"position", vecJson(c.position)},
          {"target", vecJson(c.target)},
          {"up", vecJson(c.up)},
          {"fov_degrees", c.fovDegrees},
          {"height_mm", c.heightMm}};
}

}  // namespace

namespace {

// The "sources" array: every source the scene holds or an object shows, once, as its spec says.
json sourcesJson(const Scene& scene, const std::vector<SourceSpec>& specs) {
  const auto specOf = [&](const std::string& id) -> const SourceSpec& {
    for (const SourceSpec& s : specs)
      if (s.id == id) return s;
    throw ArgumentError("source '" + id + "' has no file or phantom description to write");
  };
  std::vector<const DataSource*> written;
  json sources = json::array();
  const auto addSource = [&](const DataSource& ds) {
    if (std::find(written.begin(), written.end(), &ds) != written.end()) return;
    for (const DataSource* w : written)
      if (w->id() == ds.id())
        throw ArgumentError("two different data sources share the id '" + ds.id() + "'");
    written.push_back(&ds);
    const SourceSpec& s = specOf(ds.id());
    json j;
    j["id"] = s.id;
    if (s.phantom)
      j["phantom"] = phantomJson(*s.phantom);
    else
      j["path"] = s.path;
    if (!s.seriesUid.empty()) j["series_uid"] = s.seriesUid;
    if (s.timeIndex) j["time_index"] = *s.timeIndex;
    if (s.stack) j["stack"] = *s.stack;
    if (s.units == SourceSpec::Units::Suv) j["units"] = "suv";
    if (s.labelPhantom)
      j["label_phantom"] = phantomJson(*s.labelPhantom);
    else if (!s.labelPath.empty())
      j["label_path"] = s.labelPath;
    if (!s.phantom && s.path.empty())
      throw ArgumentError("source '" + s.id + "' has neither path nor phantom");
    sources.push_back(j);
  };
  for (const auto& ds : scene.sources)
    if (ds) addSource(*ds);
  for (const VObject& o : scene.objects) {
    if (!o.source) throw ArgumentError("object '" + o.id + "' has no source");
    addSource(*o.source);
  }
  return sources;
}

json objectJson(const VObject& o) {
  json j;
  j["id"] = o.id;
  j["source"] = o.source->id();
  j["transfer"] = transferJson(o.transfer);
  j["material"] = materialJson(o.material);
  if (!o.regions.empty()) {
    json regions = json::array();
    for (const Region& r : o.regions)
      regions.push_back({{"label", r.label},
                         {"transfer", transferJson(r.transfer)},
                         {"material", materialJson(r.material)}});
    j["regions"] = regions;
  }
  j["shading"] = o.shading;
  if (!o.clipPlanes.empty()) j["clip_planes"] = clipPlanesJson(o.clipPlanes);
  if (o.worldFromObject != dmat4(1.0)) {
    json m = json::array();
    for (int row = 0; row < 4; ++row)
      for (int col = 0; col < 4; ++col) m.push_back(o.worldFromObject[col][row]);
    j["transform"] = {{"matrix", m}};
  }
  j["visible"] = o.visible;
  if (o.compositing == Compositing::Mip) j["compositing"] = "mip";
  return j;
}

json bookmarksJson(const std::vector<CameraBookmark>& bookmarks) {
  json marks = json::array();
  for (const CameraBookmark& b : bookmarks) {
    json m = {{"name", b.name}, {"camera", cameraJson(b.camera)}};
    if (!b.objects.empty()) {
      json os = json::object();
      for (const ObjectState& st : b.objects) {
        json o = json::object();
        if (st.transfer) o["transfer"] = transferJson(*st.transfer);
        if (st.opacity) o["opacity"] = *st.opacity;
        if (st.clipPlanes) o["clip_planes"] = clipPlanesJson(*st.clipPlanes);
        if (st.visible) o["visible"] = *st.visible;
        os[st.object] = o;
      }
      m["objects"] = os;
    }
    marks.push_back(m);
  }
  return marks;
}

json lightsJson(const std::vector<Light>& sceneLights) {
  json lights = json::array();
  for (const Light& l : sceneLights) {
    json j;
    j["type"] = l.type == Light::Type::Headlight ? "headlight" : "directional";
    if (l.type == Light::Type::Directional) j["direction"] = vecJson(l.direction);
    j["color"] = {l.color.r, l.color.g, l.color.b};
    j["intensity"] = l.intensity;
    lights.push_back(j);
  }
  return lights;
}

json renderJson(const RenderSettings& rs) {
  return {{"width", rs.width},
          {"height", rs.height},
          {"step_mm", rs.stepMm},
          {"opacity_unit_mm", rs.opacityUnitMm},
          {"early_termination", rs.earlyTermination},
          {"exact_boundaries", rs.exactBoundaries},
          {"pre_integration", rs.preIntegration},
          {"pre_integration_size", rs.preIntegrationSize},
          {"interaction",
           {{"pixel_size", rs.interaction.pixelSize},
            {"step_scale", rs.interaction.stepScale},
            {"budget_ms", rs.interactionBudgetMs}}}};
}

}  // namespace

std::string sceneToJson(const Scene& scene, const std::vector<SourceSpec>& specs,
                        const std::vector<CameraBookmark>& bookmarks, const Animation& animation,
                        const Presentation& presentation, const std::optional<SliceDisplay>& slices) {
  json doc;
  doc["version"] = sceneFormatVersion;
  doc["sources"] = sourcesJson(scene, specs);

  json objects = json::array();
  for (const VObject& o : scene.objects) objects.push_back(objectJson(o));
  doc["objects"] = objects;

  doc["camera"] = cameraJson(scene.camera);
  if (!bookmarks.empty()) doc["bookmarks"] = bookmarksJson(bookmarks);
  if (!presentation.empty()) {
    json steps = json::array();
    for (const PresentationStep& p : presentation.steps)
      steps.push_back({{"bookmark", p.bookmark}, {"transition", p.transitionS}, {"hold", p.holdS}});
    doc["presentation"] = {
        {"fps", presentation.fps}, {"easing", presentation.smooth ? "smooth" : "linear"}, {"steps", steps}};
  }
  doc["lights"] = lightsJson(scene.lights);
  if (!animation.text.empty()) doc["animation"] = json::parse(animation.text);
  if (slices)
    doc["slices"] = {{"window", slices->window}, {"level", slices->level}, {"overlay_opacity", slices->overlayOpacity}};
  doc["background"] = {scene.background.r, scene.background.g, scene.background.b, scene.background.a};
  doc["render"] = renderJson(scene.render);
  return doc.dump(2) + "\n";
}

void saveScene(const std::filesystem::path& file, const Scene& scene, const std::vector<SourceSpec>& sources,
               const std::vector<CameraBookmark>& bookmarks, const Animation& animation,
               const Presentation& presentation, const std::optional<SliceDisplay>& slices) {
  writeFileAtomically(file, sceneToJson(scene, sources, bookmarks, animation, presentation, slices));
}

}  // namespace vobj::render
