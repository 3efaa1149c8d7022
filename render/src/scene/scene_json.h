#pragma once
// Reading scene-file JSON: the Reader (every failure a SceneError naming the file and the JSON
// pointer) and the value parsers shared by the scene (scene_file.cpp) and its animation
// (animation_file.cpp). Internal to render/.
#include <cmath>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "vobj/core/error.h"
#include "vobj/render/scene/animation.h"
#include "vobj/render/scene/scene.h"
#include "vobj/render/scene/scene_file.h"

namespace vobj::render::detail {

using nlohmann::json;

inline std::string escapeToken(const std::string& key) {
  std::string out;
  for (char c : key) {
    if (c == '~')
      out += "~0";
    else if (c == '/')
      out += "~1";
    else
      out += c;
  }
  return out;
}
// A name as error messages show it: at most 64 characters (a 100 000-character key must not make
// a 200 kB error line).
inline std::string shown(const std::string& name) {
  return name.size() <= 64 ? name : name.substr(0, 64) + "... (" + std::to_string(name.size()) + " characters)";
}

inline std::string child(const std::string& ptr, const std::string& key) {
  return ptr + "/" + escapeToken(shown(key));
}
inline std::string child(const std::string& ptr, std::size_t i) {
  return ptr + "/" + std::to_string(i);
}

inline const char* typeName(const json& v) {
  switch (v.type()) {
    case json::value_t::null:
      return "null";
    case json::value_t::boolean:
      return "a boolean";
    case json::value_t::string:
      return "a string";
    case json::value_t::array:
      return "an array";
    case json::value_t::object:
      return "an object";
    case json::value_t::number_integer:
    case json::value_t::number_unsigned:
      return "an integer";
    case json::value_t::number_float:
      return "a number";
    default:
      return "an unsupported value";
  }
}

// Parsing helpers bound to one document: every failure names the file and the JSON pointer.
class Reader {
 public:
  explicit Reader(std::filesystem::path file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& ptr, const std::string& msg) const {
    throw SceneError(msg, ErrorContext{file_.string(), "", ptr.empty() ? "/" : ptr});
  }

  void object(const json& v, const std::string& ptr) const {
    if (!v.is_object()) fail(ptr, std::string("expected an object, found ") + typeName(v));
  }
  void array(const json& v, const std::string& ptr) const {
    if (!v.is_array()) fail(ptr, std::string("expected an array, found ") + typeName(v));
  }
  void keys(const json& v, const std::string& ptr, std::initializer_list<const char*> allowed) const {
    object(v, ptr);
    for (auto it = v.begin(); it != v.end(); ++it) {
      bool ok = false;
      for (const char* a : allowed) ok = ok || it.key() == a;
      if (!ok) {
        std::string list;
        for (const char* a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
        fail(child(ptr, it.key()), "unknown key '" + shown(it.key()) + "' (allowed: " + list + ")");
      }
    }
  }
  const json* opt(const json& obj, const char* key) const {
    const auto it = obj.find(key);
    return it == obj.end() ? nullptr : &*it;
  }
  const json& req(const json& obj, const std::string& ptr, const char* key) const {
    const json* v = opt(obj, key);
    if (!v) fail(ptr, std::string("missing required key '") + key + "'");
    return *v;
  }
  double number(const json& v, const std::string& ptr) const {
    if (!v.is_number()) fail(ptr, std::string("expected a number, found ") + typeName(v));
    const double d = v.get<double>();
    if (!std::isfinite(d)) fail(ptr, "number is not finite");
    return d;
  }
  double number(const json& v, const std::string& ptr, double lo, double hi, const char* what) const {
    const double d = number(v, ptr);
    if (d < lo || d > hi) {
      std::ostringstream s;
      s << what << " " << d << " outside [" << lo << ", " << hi << "]";
      fail(ptr, s.str());
    }
    return d;
  }
  long long integer(const json& v, const std::string& ptr, long long lo, long long hi) const {
    if (!v.is_number_integer() && !(v.is_number_float() && std::floor(v.get<double>()) == v.get<double>()))
      fail(ptr, std::string("expected an integer, found ") + typeName(v));
    const double d = v.get<double>();
    if (d < double(lo) || d > double(hi))
      fail(ptr, "integer " + std::to_string((long long)d) + " outside [" + std::to_string(lo) + ", " +
                    std::to_string(hi) + "]");
    return (long long)d;
  }
  bool boolean(const json& v, const std::string& ptr) const {
    if (!v.is_boolean()) fail(ptr, std::string("expected true or false, found ") + typeName(v));
    return v.get<bool>();
  }
  std::string string(const json& v, const std::string& ptr) const {
    if (!v.is_string()) fail(ptr, std::string("expected a string, found ") + typeName(v));
    return v.get<std::string>();
  }
  std::vector<double> numbers(const json& v, const std::string& ptr, std::size_t n) const {
    array(v, ptr);
    if (v.size() != n)
      fail(ptr, "expected " + std::to_string(n) + " numbers, found " + std::to_string(v.size()));
    std::vector<double> out;
    for (std::size_t i = 0; i < n; ++i) out.push_back(number(v[i], child(ptr, i)));
    return out;
  }
  dvec3 vec3(const json& v, const std::string& ptr) const {
    const auto n = numbers(v, ptr, 3);
    return {n[0], n[1], n[2]};
  }
  dvec3 nonZeroVec3(const json& v, const std::string& ptr, const char* what) const {
    const dvec3 d = vec3(v, ptr);
    if (!(glm::length(d) > 0.0)) fail(ptr, std::string(what) + " must not be the zero vector");
    return d;
  }
  glm::vec3 color(const json& v, const std::string& ptr) const {
    array(v, ptr);
    if (v.size() != 3) fail(ptr, "expected 3 numbers [r, g, b], found " + std::to_string(v.size()));
    glm::vec3 c;
    for (int i = 0; i < 3; ++i)
      c[i] = float(number(v[std::size_t(i)], child(ptr, std::size_t(i)), 0.0, 1e6, "colour"));
    return c;
  }

 private:
  std::filesystem::path file_;
};

TransferFunction parseTransfer(const Reader& r, const json& v, const std::string& ptr);
// Keys not given keep their value in `base` (a region's material starts from its object's).
Material parseMaterial(const Reader& r, const json& v, const std::string& ptr, Material base = {});
dmat4 parseTransform(const Reader& r, const json& v, const std::string& ptr);
std::vector<ClipPlane> parseClipPlanes(const Reader& r, const json& planes, const std::string& cp);
// The DataSource of one source entry: its files through the resolver, or its phantom.
std::shared_ptr<DataSource> buildSource(const Reader& r, const SourceSpec& spec, const SourceResolver& resolver);

// The scene's "animation": tracks checked against the parsed objects and the number of lights.
Animation parseAnimation(const Reader& r, const json& animation, const std::vector<ObjectSpec>& objects,
                         std::size_t lightCount);
// The DataSource of every time point the TimeIndex tracks name (`built`: spec.sources' DataSources,
// reused for a track's time point that is the source's own).
void buildAnimationSources(const Reader& r, Animation& animation, const SceneSpec& spec,
                           const std::vector<std::shared_ptr<DataSource>>& built, const SourceResolver& resolver);

// The presentation's tracks: keys at tau = 0 (the scene) and tau = i + 1 (step i's bookmark) for the
// camera and every object property a bookmark of it sets (presentation.h).
void buildPresentationTracks(Presentation& presentation, const Scene& scene,
                             const std::vector<CameraBookmark>& bookmarks);

}  // namespace vobj::render::detail
