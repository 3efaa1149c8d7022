#include "vobj/gui/view_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "vobj/core/error.h"
#include "vobj/gui/presets.h"
#include "vobj/render/scene/validate.h"

namespace vobj::gui {

namespace {
constexpr std::size_t kUnreachable = std::numeric_limits<std::size_t>::max();

std::string str(int i) { return std::to_string(i); }

// The transfer function an edit of (object, region) addresses.
render::TransferFunction& transferOf(render::VObject& o, int region) {
  if (region == kObjectTransfer) return o.transfer;
  if (region < 0 || region >= int(o.regions.size()))
    throw ArgumentError("object '" + o.id + "' has no region " + str(region) + " (it has " +
                        str(int(o.regions.size())) + ")");
  return o.regions[std::size_t(region)].transfer;
}
render::Material& materialOf(render::VObject& o, int region) {
  if (region == kObjectTransfer) return o.material;
  transferOf(o, region);  // range check
  return o.regions[std::size_t(region)].material;
}
void checkPointIndex(const render::VObject& o, const render::TransferFunction& tf, int point) {
  if (point < 0 || point >= int(tf.points().size()))
    throw ArgumentError("object '" + o.id + "': transfer function has no point " + str(point) + " (it has " +
                        str(int(tf.points().size())) + ")");
}
void checkPlaneIndex(const render::VObject& o, int plane) {
  if (plane < 0 || plane >= int(o.clipPlanes.size()))
    throw ArgumentError("object '" + o.id + "' has no clip plane " + str(plane) + " (it has " +
                        str(int(o.clipPlanes.size())) + ")");
}
// The centre of the object's voxel box in object space (the source's world space), about which
// the properties panel turns, scales and tilts.
dvec3 objectCentre(const render::VObject& o) {
  const Volume& v = o.source->volume();
  return transformPoint(v.worldFromVoxel(), (dvec3(v.dims()) - 1.0) * 0.5);
}
std::pair<dvec3, dvec3> boundsOf(const std::vector<render::VObject>& objects) {
  dvec3 lo(std::numeric_limits<double>::infinity()), hi(-std::numeric_limits<double>::infinity());
  bool any = false;
  for (const auto& o : objects) {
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

// `c` looking along viewDir at the box [lo, hi], its bounding sphere filling the view.
render::Camera framing(render::Camera c, const std::pair<dvec3, dvec3>& box, const dvec3& viewDir, const dvec3& up) {
  const auto [lo, hi] = box;
  const dvec3 centre = 0.5 * (lo + hi);
  const double radius = std::max(0.5 * glm::length(hi - lo), 1.0);
  double distance;
  if (c.projection == render::Camera::Projection::Perspective) {
    distance = radius / std::sin(glm::radians(c.fovDegrees) * 0.5);
  } else {
    c.heightMm = 2.0 * radius;
    distance = 2.0 * radius;
  }
  c.target = centre;
  c.position = centre - glm::normalize(viewDir) * distance;
  c.up = up;
  return c;
}

void checkFinite(const render::Material& m) {
  const float values[] = {m.ambient, m.diffuse, m.specular, m.shininess, m.emissive.x, m.emissive.y, m.emissive.z};
  for (float v : values)
    if (!std::isfinite(v) || v < 0.0f) throw ArgumentError("material values must be finite and not negative");
}
}  // namespace

dvec3 normalFromAngles(double azimuthDegrees, double elevationDegrees) {
  const double az = glm::radians(azimuthDegrees), el = glm::radians(elevationDegrees);
  return {std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
}

glm::dvec2 anglesOfNormal(const dvec3& normal) {
  const dvec3 n = glm::normalize(normal);
  const double horizontal = std::hypot(n.x, n.y);
  const double azimuth = horizontal > 1e-12 ? glm::degrees(std::atan2(n.y, n.x)) : 0.0;
  return {azimuth, glm::degrees(std::atan2(n.z, horizontal))};
}

ViewModel::ViewModel(render::Scene scene, std::vector<render::SourceSpec> sources) {
  setScene(std::move(scene), std::move(sources));
}

// ---- Document ---------------------------------------------------------------------------------

void ViewModel::setScene(render::Scene scene, std::vector<render::SourceSpec> sources, std::filesystem::path file,
                         std::vector<CameraBookmark> bookmarks) {
  scene_ = std::move(scene);
  // Keep one spec per source, in the order of scene_.sources, so saving finds each by id.
  specs_.clear();
  for (const auto& ds : scene_.sources) {
    const auto it = std::find_if(sources.begin(), sources.end(),
                                 [&](const render::SourceSpec& s) { return ds && s.id == ds->id(); });
    render::SourceSpec spec;
    if (it != sources.end()) {
      spec = *it;
    } else if (ds) {
      spec.id = ds->id();  // no file behind it: save() refuses it by name
    }
    specs_.push_back(std::move(spec));
  }
  bookmarks_ = std::move(bookmarks);
  animation_ = {};
  presentation_ = {};
  windowLevel_ = {};
  overlayOpacity_ = render::SliceDisplay{}.overlayOpacity;
  file_ = std::move(file);
  selected_ = -1;
  undo_.clear();
  redo_.clear();
  cleanDepth_ = 0;
  mergeOpen_ = false;
  const auto [lo, hi] = visibleBounds();
  cursor_ = 0.5 * (lo + hi);
  changed();
}

void ViewModel::setScene(render::LoadedScene loaded, std::filesystem::path file) {
  render::Animation animation = std::move(loaded.animation);
  render::Presentation presentation = std::move(loaded.presentation);
  const render::SliceDisplay slices = loaded.slices.value_or(render::SliceDisplay{});
  setScene(std::move(loaded.scene), std::move(loaded.sources), std::move(file), std::move(loaded.bookmarks));
  animation_ = std::move(animation);
  presentation_ = std::move(presentation);
  windowLevel_ = {slices.window, slices.level};
  overlayOpacity_ = slices.overlayOpacity;
}

void ViewModel::load(const std::filesystem::path& file, const render::SourceResolver& resolver) {
  setScene(render::loadScene(file, resolver), file);
}

void ViewModel::save(const std::filesystem::path& file) {
  const std::filesystem::path folder = std::filesystem::absolute(file).parent_path();
  const auto relative = [&](const std::filesystem::path& p) {
    if (p.empty()) return std::string();
    const std::filesystem::path r = std::filesystem::absolute(p).lexically_relative(folder);
    return (r.empty() ? std::filesystem::absolute(p) : r).generic_string();
  };
  std::vector<render::SourceSpec> specs = specs_;
  for (auto& s : specs) {
    if (!s.phantom && !s.resolved.empty()) s.path = relative(s.resolved);
    if (!s.labelPhantom && !s.labelResolved.empty()) s.labelPath = relative(s.labelResolved);
  }
  render::saveScene(file, scene_, specs, bookmarks_, animation_, presentation_,
                    render::SliceDisplay{windowLevel_.window, windowLevel_.level, overlayOpacity_});
  specs_ = std::move(specs);
  file_ = file;
  cleanDepth_ = undo_.size();
  mergeOpen_ = false;
  for (auto& l : listeners_) l();  // the title shows the clean state; the image is unchanged
}

// ---- Selection --------------------------------------------------------------------------------

void ViewModel::checkIndex(int index) const {
  if (index < 0 || index >= objectCount())
    throw ArgumentError("object index " + str(index) + " out of range (scene has " + str(objectCount()) +
                        " objects)");
}

const render::VObject& ViewModel::object(int index) const {
  checkIndex(index);
  return scene_.objects[std::size_t(index)];
}

int ViewModel::indexOf(const std::string& id) const {
  for (int i = 0; i < objectCount(); ++i)
    if (scene_.objects[std::size_t(i)].id == id) return i;
  return -1;
}

void ViewModel::changed() {
  ++revision_;
  for (auto& l : listeners_) l();
}

void ViewModel::select(int index) {
  if (index != -1) checkIndex(index);
  if (selected_ == index) return;
  selected_ = index;
  for (auto& l : listeners_) l();
}

// ---- Commands ---------------------------------------------------------------------------------

ViewModel::State ViewModel::state() const {
  return {scene_.sources, specs_,        scene_.objects, scene_.lights,  scene_.background,
          scene_.render,  scene_.camera, bookmarks_,     animation_,     presentation_,
          selected_,      windowLevel_,  overlayOpacity_};
}

void ViewModel::restore(const State& s) {
  scene_.sources = s.sources;
  specs_ = s.specs;
  scene_.objects = s.objects;
  scene_.lights = s.lights;
  scene_.background = s.background;
  scene_.render = s.render;
  scene_.camera = s.camera;
  bookmarks_ = s.bookmarks;
  animation_ = s.animation;
  presentation_ = s.presentation;
  selected_ = std::min(s.selected, objectCount() - 1);
  windowLevel_ = s.windowLevel;
  overlayOpacity_ = s.overlayOpacity;
}

void ViewModel::edit(const std::string& text, const std::function<void(State&)>& change, const std::string& mergeKey) {
  State next = state();
  change(next);  // throws before anything is stored
  for (const auto& o : next.objects) render::validate(o);
  render::Scene shown = scene_;
  shown.objects = next.objects;
  render::buildPresentation(next.presentation, shown, next.bookmarks);
  if (const auto p = render::check(next.render)) throw ArgumentError("render " + p->message);
  render::validate(next.camera);

  // A drag continues the command on top unless that would change the saved (clean) state.
  const bool merge = mergeOpen_ && !mergeKey.empty() && !undo_.empty() && undo_.back().mergeKey == mergeKey &&
                     redo_.empty() && cleanDepth_ != undo_.size();
  if (merge) {
    undo_.back().after = next;
  } else {
    if (cleanDepth_ > undo_.size()) cleanDepth_ = kUnreachable;  // the clean state was undone and is now lost
    undo_.push_back({text, state(), next, mergeKey});
  }
  redo_.clear();
  mergeOpen_ = !mergeKey.empty();
  restore(next);
  changed();
}

void ViewModel::undo() {
  if (undo_.empty()) return;
  Command c = std::move(undo_.back());
  undo_.pop_back();
  restore(c.before);
  redo_.push_back(std::move(c));
  mergeOpen_ = false;
  changed();
}

void ViewModel::redo() {
  if (redo_.empty()) return;
  Command c = std::move(redo_.back());
  redo_.pop_back();
  restore(c.after);
  undo_.push_back(std::move(c));
  mergeOpen_ = false;
  changed();
}

// ---- Objects ----------------------------------------------------------------------------------

std::string ViewModel::uniqueObjectId(const std::string& base, int ignore) const {
  const std::string stem = base.empty() ? "object" : base;
  const auto taken = [&](const std::string& id) {
    for (int i = 0; i < objectCount(); ++i)
      if (i != ignore && scene_.objects[std::size_t(i)].id == id) return true;
    return false;
  };
  if (!taken(stem)) return stem;
  for (int n = 2;; ++n)
    if (!taken(stem + "-" + str(n))) return stem + "-" + str(n);
}

std::string ViewModel::uniqueSourceId(const std::string& base) const {
  const std::string stem = base.empty() ? "source" : base;
  const auto taken = [&](const std::string& id) {
    return std::any_of(specs_.begin(), specs_.end(), [&](const render::SourceSpec& s) { return s.id == id; });
  };
  if (!taken(stem)) return stem;
  for (int n = 2;; ++n)
    if (!taken(stem + "-" + str(n))) return stem + "-" + str(n);
}

int ViewModel::addVolume(std::shared_ptr<const Volume> volume, render::SourceSpec spec, render::TransferFunction transfer) {
  if (!volume) throw ArgumentError("addVolume: no volume");
  spec.id = uniqueSourceId(spec.id);
  if (!spec.resolved.empty()) spec.resolved = std::filesystem::absolute(spec.resolved).lexically_normal();
  if (!spec.labelResolved.empty()) spec.labelResolved = std::filesystem::absolute(spec.labelResolved).lexically_normal();
  auto source = std::make_shared<render::DataSource>(spec.id, volume);
  if (transfer.empty()) transfer = defaultTransfer(*volume, histogramOf(*source));
  render::VObject o;
  o.id = uniqueObjectId(spec.id);
  o.source = source;
  o.transfer = std::move(transfer);
  const int index = objectCount();
  edit("Add " + o.id, [&](State& s) {
    // The first volume of an empty document is framed as fitCamera() frames (in the same step).
    if (s.objects.empty()) {
      dvec3 dir = s.camera.target - s.camera.position;
      if (!(glm::length(dir) > 0.0)) dir = dvec3(0.0, 1.0, 0.0);
      s.camera = framing(s.camera, boundsOf({o}), dir, s.camera.up);
    }
    s.sources.push_back(source);
    s.specs.push_back(spec);
    s.objects.push_back(o);
    s.selected = index;
  });
  return index;
}

int ViewModel::duplicateObject(int index) {
  checkIndex(index);
  render::VObject copy = scene_.objects[std::size_t(index)];
  copy.id = uniqueObjectId(copy.id);
  edit("Duplicate " + scene_.objects[std::size_t(index)].id, [&](State& s) {
    s.objects.insert(s.objects.begin() + index + 1, copy);
    s.selected = index + 1;
  });
  return index + 1;
}

void ViewModel::removeObject(int index) {
  checkIndex(index);
  const std::string id = scene_.objects[std::size_t(index)].id;
  edit("Remove " + id, [&](State& s) {
    const auto source = s.objects[std::size_t(index)].source;
    s.objects.erase(s.objects.begin() + index);
    s.animation = render::dropObjectTracks(s.animation, id, index);
    for (CameraBookmark& b : s.bookmarks)
      std::erase_if(b.objects, [&](const render::ObjectState& o) { return o.object == id; });
    const bool used = std::any_of(s.objects.begin(), s.objects.end(), [&](const auto& o) { return o.source == source; });
    if (!used)
      for (std::size_t i = 0; i < s.sources.size(); ++i)
        if (s.sources[i] == source) {
          s.sources.erase(s.sources.begin() + std::ptrdiff_t(i));
          s.specs.erase(s.specs.begin() + std::ptrdiff_t(i));
          break;
        }
    if (s.selected == index) s.selected = -1;
    else if (s.selected > index) --s.selected;
  });
}

void ViewModel::renameObject(int index, const std::string& id) {
  checkIndex(index);
  const std::string before = scene_.objects[std::size_t(index)].id;
  if (id == before) return;
  if (id.empty()) throw ArgumentError("an object needs a name");
  if (uniqueObjectId(id, index) != id) throw ArgumentError("another object is already called '" + id + "'");
  edit("Rename " + before + " to " + id, [&](State& s) {
    s.objects[std::size_t(index)].id = id;
    // Tracks and bookmarks name objects by id: they follow the new name.
    s.animation = render::renameObjectTracks(s.animation, before, id);
    for (CameraBookmark& b : s.bookmarks)
      for (render::ObjectState& o : b.objects)
        if (o.object == before) o.object = id;
  });
}

void ViewModel::moveObject(int from, int to) {
  checkIndex(from);
  checkIndex(to);
  if (from == to) return;
  edit("Move " + scene_.objects[std::size_t(from)].id + " to position " + str(to + 1), [&](State& s) {
    render::VObject o = s.objects[std::size_t(from)];
    s.objects.erase(s.objects.begin() + from);
    s.objects.insert(s.objects.begin() + to, std::move(o));
    s.animation = render::moveObjectTracks(s.animation, from, to);
    if (s.selected == from) s.selected = to;
  });
}

void ViewModel::editObject(int index, const std::string& text, const std::function<void(render::VObject&)>& change,
                           const std::string& mergeKey) {
  checkIndex(index);
  edit(text, [&](State& s) { change(s.objects[std::size_t(index)]); }, mergeKey);
}

void ViewModel::setVisible(int index, bool visible) {
  checkIndex(index);
  if (scene_.objects[std::size_t(index)].visible == visible) return;
  editObject(index, (visible ? "Show " : "Hide ") + scene_.objects[std::size_t(index)].id,
             [&](render::VObject& o) { o.visible = visible; });
}

void ViewModel::setShading(int index, bool shading) {
  checkIndex(index);
  if (scene_.objects[std::size_t(index)].shading == shading) return;
  editObject(index, (shading ? "Shade " : "Unshade ") + scene_.objects[std::size_t(index)].id,
             [&](render::VObject& o) { o.shading = shading; });
}

void ViewModel::setCompositing(int index, render::Compositing mode) {
  checkIndex(index);
  if (scene_.objects[std::size_t(index)].compositing == mode) return;
  editObject(index, std::string(mode == render::Compositing::Mip ? "MIP for " : "DVR for ") + scene_.objects[std::size_t(index)].id,
             [&](render::VObject& o) { o.compositing = mode; });
}

void ViewModel::setWorldFromObject(int index, const dmat4& m) {
  checkIndex(index);
  editObject(index, "Move " + scene_.objects[std::size_t(index)].id, [&](render::VObject& o) { o.worldFromObject = m; },
             "transform:" + str(index));
}

dvec3 ViewModel::objectScale(int index) const {
  return decompose(object(index).worldFromObject).scale;
}

void ViewModel::setObjectScale(int index, const dvec3& scale) {
  const render::VObject& o = object(index);
  for (int a = 0; a < 3; ++a)
    if (!std::isfinite(scale[a]) || scale[a] == 0.0)
      throw ArgumentError(std::string("scale ") + "xyz"[a] + " of object '" + o.id + "' must be finite and non-zero");
  AffineParts parts = decompose(o.worldFromObject);
  parts.scale = scale;
  dmat4 m = recompose(parts);
  const dvec3 centre = objectCentre(o);
  m = translation(transformPoint(o.worldFromObject, centre) - transformPoint(m, centre)) * m;
  editObject(index, "Scale " + o.id, [&](render::VObject& v) { v.worldFromObject = m; }, "transform:" + str(index));
}

void ViewModel::translateObject(int index, const dvec3& delta) {
  checkIndex(index);
  setWorldFromObject(index, translation(delta) * scene_.objects[std::size_t(index)].worldFromObject);
}

// ---- Transfer functions, regions, materials -------------------------------------------------------

const render::TransferFunction& ViewModel::transfer(int index, int region) const {
  checkIndex(index);
  return transferOf(const_cast<render::VObject&>(scene_.objects[std::size_t(index)]), region);
}

void ViewModel::setTransfer(int index, int region, render::TransferFunction tf) {
  transfer(index, region);
  editObject(index, "Transfer function of " + scene_.objects[std::size_t(index)].id,
             [&](render::VObject& o) { transferOf(o, region) = tf; });
}

int ViewModel::addTransferPoint(int index, int region, const render::TransferPoint& p) {
  auto points = transfer(index, region).points();
  points.push_back(p);
  const render::TransferFunction tf(points);  // sorts; refuses NaN and alpha outside [0, 1]
  editObject(index, "Add transfer point to " + scene_.objects[std::size_t(index)].id,
             [&](render::VObject& o) { transferOf(o, region) = tf; });
  // The new point is the last one of equal value (a stable sort keeps it after its equals).
  int found = -1;
  for (int i = 0; i < int(tf.points().size()); ++i)
    if (tf.points()[std::size_t(i)].value == p.value) found = i;
  return found;
}

int ViewModel::setTransferPoint(int index, int region, int point, const render::TransferPoint& value) {
  const auto& current = transfer(index, region);
  checkPointIndex(scene_.objects[std::size_t(index)], current, point);
  auto points = current.points();
  points.erase(points.begin() + point);
  // Insert at its sorted place ourselves, so we know where it went.
  const auto at = std::upper_bound(points.begin(), points.end(), value.value,
                                   [](float v, const render::TransferPoint& q) { return v < q.value; });
  const int newIndex = int(at - points.begin());
  points.insert(at, value);
  const render::TransferFunction tf(points);
  editObject(index, "Edit transfer point of " + scene_.objects[std::size_t(index)].id,
             [&](render::VObject& o) { transferOf(o, region) = tf; },
             "tf:" + str(index) + ":" + str(region));
  return newIndex;
}

void ViewModel::removeTransferPoint(int index, int region, int point) {
  const auto& current = transfer(index, region);
  checkPointIndex(scene_.objects[std::size_t(index)], current, point);
  auto points = current.points();
  points.erase(points.begin() + point);
  const render::TransferFunction tf(points);
  editObject(index, "Remove transfer point of " + scene_.objects[std::size_t(index)].id,
             [&](render::VObject& o) { transferOf(o, region) = tf; });
}

int ViewModel::addRegion(int index, int label) {
  checkIndex(index);
  const render::VObject& o = scene_.objects[std::size_t(index)];
  if (!o.source->labels()) throw ArgumentError("object '" + o.id + "' has no label volume");
  for (const auto& r : o.regions)
    if (r.label == label) throw ArgumentError("object '" + o.id + "' has a region for label " + str(label) + " already");
  editObject(index, "Add region " + str(label) + " to " + o.id, [&](render::VObject& v) {
    v.regions.push_back({label, v.transfer, v.material});
  });
  return int(scene_.objects[std::size_t(index)].regions.size()) - 1;
}

void ViewModel::removeRegion(int index, int region) {
  transfer(index, region);
  if (region == kObjectTransfer) throw ArgumentError("the object's own transfer function is no region");
  editObject(index, "Remove region of " + scene_.objects[std::size_t(index)].id,
             [&](render::VObject& o) { o.regions.erase(o.regions.begin() + region); });
}

void ViewModel::setMaterial(int index, int region, const render::Material& material) {
  transfer(index, region);
  checkFinite(material);
  editObject(index, "Material of " + scene_.objects[std::size_t(index)].id,
             [&](render::VObject& o) { materialOf(o, region) = material; },
             "material:" + str(index) + ":" + str(region));
}

// ---- Clip planes ------------------------------------------------------------------------------------

int ViewModel::addClipPlane(int index, const render::ClipPlane& plane) {
  checkIndex(index);
  editObject(index, "Add clip plane to " + scene_.objects[std::size_t(index)].id,
             [&](render::VObject& o) { o.clipPlanes.push_back(plane); });
  return int(scene_.objects[std::size_t(index)].clipPlanes.size()) - 1;
}

void ViewModel::setClipPlane(int index, int plane, const render::ClipPlane& value) {
  checkIndex(index);
  checkPlaneIndex(scene_.objects[std::size_t(index)], plane);
  editObject(index, "Move clip plane of " + scene_.objects[std::size_t(index)].id,
             [&](render::VObject& o) { o.clipPlanes[std::size_t(plane)] = value; },
             "clip:" + str(index) + ":" + str(plane));
}

void ViewModel::setClipPlaneNormal(int index, int plane, const dvec3& normal) {
  checkIndex(index);
  const render::VObject& o = scene_.objects[std::size_t(index)];
  checkPlaneIndex(o, plane);
  const render::ClipPlane& c = o.clipPlanes[std::size_t(plane)];
  render::ClipPlane turned{normal, 0.0};
  if (!render::check(turned)) {
    // The plane keeps its signed distance from the data's centre, so turning it back restores it.
    const dvec3 centre = objectCentre(o);
    const double distance = glm::dot(c.normal, centre) / glm::length(c.normal) - c.offset / glm::length(c.normal);
    turned.normal = glm::normalize(normal);
    turned.offset = glm::dot(turned.normal, centre) - distance;
  }  // else validate() refuses the normal as given, with its message
  editObject(index, "Turn clip plane of " + o.id, [&](render::VObject& v) { v.clipPlanes[std::size_t(plane)] = turned; },
             "clip:" + str(index) + ":" + str(plane));
}

void ViewModel::flipClipPlane(int index, int plane) {
  checkIndex(index);
  checkPlaneIndex(scene_.objects[std::size_t(index)], plane);
  editObject(index, "Flip clip plane of " + scene_.objects[std::size_t(index)].id, [&](render::VObject& o) {
    auto& c = o.clipPlanes[std::size_t(plane)];
    c = {-c.normal, -c.offset};
  });
}

void ViewModel::removeClipPlane(int index, int plane) {
  checkIndex(index);
  checkPlaneIndex(scene_.objects[std::size_t(index)], plane);
  editObject(index, "Remove clip plane of " + scene_.objects[std::size_t(index)].id,
             [&](render::VObject& o) { o.clipPlanes.erase(o.clipPlanes.begin() + plane); });
}

// ---- Scene settings and bookmarks -------------------------------------------------------------------

void ViewModel::setRenderSettings(const render::RenderSettings& settings) {
  edit("Rendering settings", [&](State& s) {
    const int w = s.render.width, h = s.render.height, threads = s.render.threads;
    s.render = settings;
    s.render.width = w;  // the view's size, not a setting of the document
    s.render.height = h;
    s.render.threads = threads;
  }, "settings");
}

void ViewModel::setStep(double stepMm) {
  if (const auto p = render::checkStepMm(stepMm)) throw ArgumentError(p->message);
  if (stepMm == scene_.render.stepMm) return;
  render::RenderSettings s = scene_.render;
  s.stepMm = stepMm;
  setRenderSettings(s);
}

void ViewModel::setBackground(const glm::vec4& rgba) {
  for (int i = 0; i < 4; ++i)
    if (!(rgba[i] >= 0.0f && rgba[i] <= 1.0f)) throw ArgumentError("background components must lie in [0, 1]");
  edit("Background", [&](State& s) { s.background = rgba; }, "background");
}

int ViewModel::addBookmark(const std::string& name) {
  if (name.empty()) throw ArgumentError("a bookmark needs a name");
  edit("Bookmark " + name, [&](State& s) { s.bookmarks.push_back({name, scene_.camera, {}}); });
  return int(bookmarks_.size()) - 1;
}

void ViewModel::removeBookmark(int b) {
  if (b < 0 || b >= int(bookmarks_.size())) throw ArgumentError("no bookmark " + str(b));
  const std::string name = bookmarks_[std::size_t(b)].name;
  edit("Remove bookmark " + name, [&](State& s) {
    s.bookmarks.erase(s.bookmarks.begin() + b);
    // A step of the presentation showing it goes with it (another bookmark of that name keeps it).
    if (std::none_of(s.bookmarks.begin(), s.bookmarks.end(),
                     [&](const CameraBookmark& m) { return m.name == name; }))
      std::erase_if(s.presentation.steps,
                    [&](const render::PresentationStep& p) { return p.bookmark == name; });
  });
}

void ViewModel::renameBookmark(int b, const std::string& name) {
  if (b < 0 || b >= int(bookmarks_.size())) throw ArgumentError("no bookmark " + str(b));
  if (name.empty()) throw ArgumentError("a bookmark needs a name");
  const std::string before = bookmarks_[std::size_t(b)].name;
  if (name == before) return;
  edit("Rename bookmark " + before, [&](State& s) {
    s.bookmarks[std::size_t(b)].name = name;
    const bool unique = std::count_if(s.bookmarks.begin(), s.bookmarks.end(),
                                      [&](const CameraBookmark& m) { return m.name == before; }) == 0;
    if (unique)
      for (render::PresentationStep& p : s.presentation.steps)
        if (p.bookmark == before) p.bookmark = name;
  });
}

void ViewModel::goToBookmark(int b) {
  if (b < 0 || b >= int(bookmarks_.size())) throw ArgumentError("no bookmark " + str(b));
  setCamera(bookmarks_[std::size_t(b)].camera, "Go to " + bookmarks_[std::size_t(b)].name);
}

// ---- Slices -----------------------------------------------------------------------------------------

void ViewModel::setCursor(const dvec3& world) {
  if (!std::isfinite(world.x) || !std::isfinite(world.y) || !std::isfinite(world.z))
    throw ArgumentError("the cursor needs finite coordinates");
  if (world == cursor_) return;
  cursor_ = world;
  for (auto& l : listeners_) l();  // the image of the 3D view does not change: no new revision
}

void ViewModel::setWindowLevel(const WindowLevel& wl) {
  if (!(wl.window > 0.0) || !std::isfinite(wl.window) || !std::isfinite(wl.level))
    throw ArgumentError("window must be positive and level finite");
  edit("Window/level", [&](State& s) { s.windowLevel = wl; }, "windowLevel");
}

void ViewModel::setOverlayOpacity(double opacity) {
  if (!(opacity >= 0.0 && opacity <= 1.0)) throw ArgumentError("overlay opacity must lie in [0, 1]");
  edit("Overlay opacity", [&](State& s) { s.overlayOpacity = opacity; }, "overlayOpacity");
}

// ---- Camera -----------------------------------------------------------------------------------------

void ViewModel::setCamera(const render::Camera& camera, const std::string& text) {
  edit(text.empty() ? "Camera" : text, [&](State& s) { s.camera = camera; });
}

void ViewModel::moveCamera(const std::string& text, const std::function<void(render::Camera&)>& change,
                           const std::string& mergeKey) {
  edit(text, [&](State& s) { change(s.camera); }, mergeKey);
}

void ViewModel::orbit(double yawDegrees, double pitchDegrees) {
  moveCamera("Orbit", [&](render::Camera& c) {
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
  }, "camera:orbit");
}

void ViewModel::zoom(double factor) {
  if (!(factor > 0.0) || !std::isfinite(factor)) throw ArgumentError("zoom factor must be positive");
  moveCamera("Zoom", [&](render::Camera& c) {
    if (c.projection == render::Camera::Projection::Orthographic) c.heightMm /= factor;
    c.position = c.target + (c.position - c.target) / factor;
  }, "camera:zoom");
}

void ViewModel::pan(double rightMm, double upMm) {
  moveCamera("Pan", [&](render::Camera& c) {
    const dvec3 forward = glm::normalize(c.target - c.position);
    const dvec3 right = glm::normalize(glm::cross(forward, c.up));
    const dvec3 up = glm::cross(right, forward);
    const dvec3 d = right * rightMm + up * upMm;
    c.position += d;
    c.target += d;
  }, "camera:pan");
}


std::pair<dvec3, dvec3> ViewModel::visibleBounds() const { return boundsOf(scene_.objects); }

void ViewModel::frame(const std::string& text, const dvec3& viewDir, const dvec3& up) {
  setCamera(framing(scene_.camera, visibleBounds(), viewDir, up), text);
}

void ViewModel::fitCamera() {
  const render::Camera& c = scene_.camera;
  dvec3 dir = c.target - c.position;
  if (!(glm::length(dir) > 0.0)) dir = dvec3(0.0, 1.0, 0.0);
  frame("Fit camera", dir, c.up);
}

void ViewModel::standardView(StandardView v) {
  // LPS: +x is the patient's left, +y posterior, +z superior. "Anterior" looks from the front.
  switch (v) {
    case StandardView::Anterior: return frame("View from the front", {0, 1, 0}, {0, 0, 1});
    case StandardView::Posterior: return frame("View from the back", {0, -1, 0}, {0, 0, 1});
    case StandardView::Left: return frame("View from the left", {-1, 0, 0}, {0, 0, 1});
    case StandardView::Right: return frame("View from the right", {1, 0, 0}, {0, 0, 1});
    case StandardView::Superior: return frame("View from above", {0, 0, -1}, {0, -1, 0});
    case StandardView::Inferior: return frame("View from below", {0, 0, 1}, {0, -1, 0});
  }
}

}  // namespace vobj::gui
