// `vobj scene fan SERIES --steps 0,2,4 -o SCENE.json`: scene builders that write a scene file a
// person can edit (docs/scene-format.md). `fan` lays the time steps of a 4D series side by side or
// on an arc, with time mapped to colour or opacity (Grimm et al. 2004, section 4.2: "fanning in
// time"), or plays them back in place (--playback: a time_index track). `ghost` moves a region
// (a threshold range's largest connected piece, or a label) out of the body by an animated
// transform while a transparent copy stays in place (section 4.1). `fusion` overlays a PET in
// SUV on its CT (section 4.1, "multimodal data"), placed by the scanners' shared patient frame,
// a `vobj register` result, or a registration run here when the Frames of Reference differ.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include <fstream>
#include <optional>

#include <nlohmann/json.hpp>

#include "command.h"
#include "fusion_scene.h"
#include "vobj/core/atomic_file.h"
#include "vobj/core/error.h"

#if defined(VOBJ_HAVE_RENDER) && defined(VOBJ_HAVE_IO)
#include "vobj/io/load.h"
#include "vobj/io/nifti.h"
#include "vobj/io/segment.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/scene/presets.h"
#include "vobj/render/scene/registration_file.h"
#include "vobj/render/scene/scene_file.h"
#if defined(VOBJ_HAVE_REGISTRATION)
#include "vobj/registration/register.h"
#endif

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct FanOptions {
  std::string series;
  std::string steps = "0";
  std::string axis = "x";
  std::string mapping = "color";
  std::string output;
  std::string seriesUid;
  double gapMm = 20.0;
  double arcDegrees = 20.0;
  double playbackS = 0.1;
  bool playback = false;
};

std::vector<int> parseSteps(const std::string& s) {
  std::vector<int> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const long v = std::strtol(item.c_str(), &end, 10);
    if (item.empty() || *end != '\0' || v < 0 || v > (1 << 20))
      throw vobj::ArgumentError("--steps: '" + s + "' is not a list of time points such as 0,2,4");
    out.push_back(int(v));
  }
  if (out.empty()) throw vobj::ArgumentError("--steps: no time point given");
  return out;
}

// World bounding box of a volume (the outer faces of its edge voxels).
std::pair<vobj::dvec3, vobj::dvec3> worldBox(const vobj::Volume& v) {
  const glm::ivec3 n = v.dims();
  vobj::dvec3 lo(1e300), hi(-1e300);
  for (int c = 0; c < 8; ++c) {
    const vobj::dvec3 ijk((c & 1) ? n.x - 0.5 : -0.5, (c & 2) ? n.y - 0.5 : -0.5, (c & 4) ? n.z - 0.5 : -0.5);
    const vobj::dvec3 p = v.worldPosition(ijk);
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  return {lo, hi};
}

// Colour of time fraction f in [0, 1]: blue (early) through green to red (late).
glm::vec3 timeColour(double f) {
  const double h = (1.0 - f) * 240.0 / 60.0;  // hue in sextants, 4 (blue) to 0 (red)
  const double x = 1.0 - std::abs(std::fmod(h, 2.0) - 1.0);
  if (h >= 3.0) return {0.0f, float(x), 1.0f};
  if (h >= 2.0) return {0.0f, 1.0f, float(x)};
  if (h >= 1.0) return {float(x), 1.0f, 0.0f};
  return {1.0f, float(x), 0.0f};
}

json transferFor(const vobj::Volume& v, const glm::vec3& rgb, double alpha) {
  double lo, hi;
  if (v.metadata.valueUnit == "HU") {
    lo = 150.0, hi = 400.0;  // contrast-filled blood and bone above soft tissue
  } else {
    const auto [mn, mx] = v.valueRange();
    lo = mn + 0.6 * (mx - mn), hi = mn + 0.95 * (mx - mn);
  }
  return json::array({json::array({lo, rgb.r, rgb.g, rgb.b, 0.0}), json::array({hi, rgb.r, rgb.g, rgb.b, alpha})});
}

json matrixJson(const vobj::dmat4& m) {
  json a = json::array();
  for (int row = 0; row < 4; ++row)
    for (int col = 0; col < 4; ++col) a.push_back(std::abs(m[col][row]) < 1e-12 ? 0.0 : m[col][row]);
  return a;
}

int runFan(const FanOptions& o) {
  using namespace vobj;
  if (o.output.empty()) throw ArgumentError("give -o SCENE.json");
  if (o.axis != "x" && o.axis != "arc") throw ArgumentError("--axis: '" + o.axis + "' is not one of x|arc");
  if (o.mapping != "color" && o.mapping != "opacity")
    throw ArgumentError("--by: '" + o.mapping + "' is not one of color|opacity");
  if (!(o.gapMm >= 0.0 && o.gapMm < 1e5)) throw ArgumentError("--gap: a distance from 0 to 100000 mm");
  if (!(o.arcDegrees > 0.0 && o.arcDegrees <= 90.0)) throw ArgumentError("--arc-degrees: from 0 (exclusive) to 90");
  if (!(o.playbackS > 0.0 && o.playbackS <= 60.0)) throw ArgumentError("--seconds-per-step: from 0 (exclusive) to 60 s");
  const std::vector<int> steps = parseSteps(o.steps);
  refuseOutputOverInput(o.output, {o.series});
  // One time point for the geometry, the unit and the number of time points; the scene loads the rest.
  const Volume first = io::loadOne(o.series, {o.seriesUid, steps.front(), std::nullopt, false});
  for (const int s : steps)
    if (s >= first.metadata.timeCount)
      throw ArgumentError("--steps: time point " + std::to_string(s) + " does not exist ('" + o.series + "' has " +
                          std::to_string(first.metadata.timeCount) + ")");
  const auto [lo, hi] = worldBox(first);
  const dvec3 centre = 0.5 * (lo + hi), size = hi - lo;
  const fs::path folder = fs::absolute(o.output).parent_path();
  const std::string path = fs::absolute(o.series).lexically_relative(folder).generic_string();
  const int n = o.playback ? 1 : int(steps.size());
  const double pitch = size.x + o.gapMm;
  // Arc: the steps on a circle about a vertical axis behind the series, one pitch apart along it.
  const double arc = glm::radians(o.arcDegrees), radius = pitch / arc;

  json doc;
  doc["version"] = render::sceneFormatVersion;
  doc["description"] = std::string("Time steps ") + o.steps + " of " + o.series + (o.playback ? ", played back in place" :
      std::string(", ") + (o.axis == "x" ? "side by side along x" : "on an arc") + ", " + (o.mapping == "color" ? "colour" : "opacity") +
      " by time") + " (vobj scene fan)";
  json sources = json::array(), objects = json::array();
  for (int i = 0; i < n; ++i) {
    const int step = steps[std::size_t(i)];
    json s = {{"id", "t" + std::to_string(step)}, {"path", path}, {"time_index", step}};
    if (!o.seriesUid.empty()) s["series_uid"] = o.seriesUid;
    sources.push_back(s);
    const double f = n > 1 ? double(i) / double(n - 1) : 1.0;
    const glm::vec3 rgb = o.mapping == "color" && !o.playback ? timeColour(f) : glm::vec3(1.0f, 0.85f, 0.75f);
    const double alpha = o.mapping == "opacity" && !o.playback ? 0.15 + 0.65 * f : 0.6;
    json obj = {{"id", "time" + std::to_string(step)}, {"source", s["id"]}, {"transfer", transferFor(first, rgb, alpha)}};
    const double c = double(i) - 0.5 * double(n - 1);  // position in the fan, 0 in the middle
    dmat4 m(1.0);
    if (o.axis == "x") {
      m = translation(dvec3(c * pitch, 0.0, 0.0));
    } else {
      const dvec3 pivot = centre + dvec3(0.0, radius, 0.0);  // behind the series seen from the front (-y)
      m = translation(pivot) * rotation(dvec3(0.0, 0.0, 1.0), c * o.arcDegrees) * translation(-pivot);
    }
    if (!o.playback && m != dmat4(1.0)) obj["transform"] = {{"matrix", matrixJson(m)}};
    objects.push_back(obj);
  }
  doc["sources"] = sources;
  doc["objects"] = objects;
  // A perspective camera in front (-y) that frames the whole fan.
  const double width = o.playback ? size.x : pitch * n, height = std::max(size.z, 0.5 * width);
  const double distance = 0.6 * std::max(width, height) / std::tan(glm::radians(15.0)) + 0.5 * size.y;
  doc["camera"] = {{"projection", "perspective"},
                   {"position", {centre.x, centre.y - distance, centre.z}},
                   {"target", {centre.x, centre.y, centre.z}},
                   {"up", {0, 0, 1}},
                   {"fov_degrees", 30}};
  doc["lights"] = json::array({{{"type", "headlight"}}});
  doc["render"] = {{"width", 512}, {"height", int(std::clamp(512.0 * height / std::max(width, 1e-9), 64.0, 1024.0))},
                   {"step_mm", std::max(0.25, 0.5 * std::min({first.spacing().x, first.spacing().y, first.spacing().z}))}};
  if (o.playback) {
    json keys = json::array();
    for (std::size_t k = 0; k < steps.size(); ++k) keys.push_back({{"time", double(k) * o.playbackS}, {"value", steps[k]}});
    doc["animation"] = {{"fps", 1.0 / o.playbackS},
                        // Half a step after the last key: one frame per step at the track's fps.
                        {"duration", (double(steps.size()) - 0.5) * o.playbackS},
                        {"tracks", json::array({{{"object", objects[0]["id"]}, {"property", "time_index"}, {"keys", keys}}})}};
  }
  const std::string text = doc.dump(2) + "\n";
  render::parseSceneSpec(text, o.output);  // what is written must read back
  writeFileAtomically(o.output, text);
  std::printf("%s: %zu time step%s of %s%s\n", o.output.c_str(), steps.size(), steps.size() == 1 ? "" : "s", o.series.c_str(),
              o.playback ? ", played back" : (o.axis == "x" ? ", side by side" : ", on an arc"));
  return 0;
}

struct GhostOptions {
  std::string ct;
  std::string threshold;
  std::string labels;
  int label = -1;
  std::string move;
  std::string output;
  double seconds = 2.0;
};

std::pair<double, double> parseRange(const std::string& s) {
  const auto c = s.find(':', s.empty() ? 0 : 1);  // a leading '-' belongs to the number
  char* end = nullptr;
  if (c != std::string::npos) {
    const double lo = std::strtod(s.c_str(), &end);
    if (end == s.c_str() + c) {
      const double hi = std::strtod(s.c_str() + c + 1, &end);
      if (*end == '\0' && end != s.c_str() + c + 1 && std::isfinite(lo) && std::isfinite(hi) && lo <= hi) return {lo, hi};
    }
  }
  throw vobj::ArgumentError("--threshold: '" + s + "' is not LO:HI with LO <= HI (e.g. 300:2000)");
}

vobj::dvec3 parseVec3(const std::string& s, const char* what) {
  vobj::dvec3 v;
  char* end = nullptr;
  const char* p = s.c_str();
  for (int i = 0; i < 3; ++i) {
    v[i] = std::strtod(p, &end);
    if (end == p || !std::isfinite(v[i]) || (i < 2 ? *end != ',' : *end != '\0'))
      throw vobj::ArgumentError(std::string(what) + ": '" + s + "' is not X,Y,Z in mm");
    p = end + 1;
  }
  return v;
}

// World box and voxel count of the voxels labelled `label`.
struct LabelRegion {
  vobj::dvec3 lo, hi;
  long long voxels = 0;
};
LabelRegion labelBox(const vobj::Volume& labels, int label) {
  const glm::ivec3 n = labels.dims();
  glm::ivec3 lo(n), hi(-1);
  long long count = 0;
  for (int k = 0; k < n.z; ++k)
    for (int j = 0; j < n.y; ++j)
      for (int i = 0; i < n.x; ++i)
        if (int(labels.value(i, j, k)) == label) {
          lo = glm::min(lo, glm::ivec3(i, j, k));
          hi = glm::max(hi, glm::ivec3(i, j, k));
          ++count;
        }
  if (hi.x < 0) throw vobj::ArgumentError("no voxel has label " + std::to_string(label));
  vobj::dvec3 wlo(1e300), whi(-1e300);
  for (int c = 0; c < 8; ++c) {
    const vobj::dvec3 ijk((c & 1) ? hi.x + 0.5 : lo.x - 0.5, (c & 2) ? hi.y + 0.5 : lo.y - 0.5, (c & 4) ? hi.z + 0.5 : lo.z - 0.5);
    const vobj::dvec3 p = labels.worldPosition(ijk);
    wlo = glm::min(wlo, p);
    whi = glm::max(whi, p);
  }
  return {wlo, whi, count};
}

int runGhost(const GhostOptions& o) {
  using namespace vobj;
  if (o.output.empty()) throw ArgumentError("give -o SCENE.json");
  if (o.threshold.empty() == o.labels.empty())
    throw ArgumentError("give either --threshold LO:HI or --labels FILE --label N");
  if (!o.labels.empty() && o.label < 0) throw ArgumentError("--labels needs --label N (the region's label)");
  if (!(o.seconds > 0.0 && o.seconds <= 600.0)) throw ArgumentError("--seconds: from 0 (exclusive) to 600");
  refuseOutputOverInput(o.output, {o.ct, o.labels});
  const fs::path folder = fs::absolute(o.output).parent_path();
  const auto relative = [&](const fs::path& p) { return fs::absolute(p).lexically_relative(folder).generic_string(); };
  const Volume ct = io::loadOne(o.ct);
  std::string labelPath;
  int label = o.label;
  double lo = -1e30, hi = 1e30;
  Volume labels = [&] {
    if (!o.threshold.empty()) {
      std::tie(lo, hi) = parseRange(o.threshold);
      io::ThresholdRegions r = io::thresholdRegions(ct, lo, hi, 1);
      const fs::path out = fs::path(o.output).replace_extension("").string() + "_region.nii.gz";
      refuseOutputOverInput(out, {o.ct});
      io::writeNifti(r.labels, out);
      labelPath = relative(out);
      label = 1;
      std::printf("%s: %lld voxels in %s to %s, the largest of %lld pieces\n", out.string().c_str(),
                  static_cast<long long>(r.voxels.at(0)), o.threshold.substr(0, o.threshold.find(':', 1)).c_str(),
                  o.threshold.substr(o.threshold.find(':', 1) + 1).c_str(), static_cast<long long>(r.components));
      return std::move(r.labels);
    }
    labelPath = relative(o.labels);
    return io::loadLabels(o.labels, ct);  // a DICOM SEG is mapped onto the CT's grid
  }();
  if (labels.dims() != ct.dims()) throw ArgumentError("--labels: '" + o.labels + "' is not on the CT's grid");
  const auto [rlo, rhi, regionVoxels] = labelBox(labels, label);
  std::string labelName;
  for (const LabelName& n : labels.metadata.labelNames)
    if (n.value == label) labelName = n.name;
  if (o.threshold.empty())
    std::printf("%s: label %d%s: %lld voxels\n", o.labels.c_str(), label,
                labelName.empty() ? "" : (" ('" + labelName + "')").c_str(), regionVoxels);
  const dvec3 size = rhi - rlo;
  const dvec3 move = o.move.empty() ? dvec3(-(1.2 * size.x + 40.0), -0.3 * size.y, 0.0) : parseVec3(o.move, "--move");
  const auto [blo, bhi] = worldBox(ct);
  const dvec3 centre = 0.5 * (blo + bhi) + 0.5 * move;
  const dvec3 extent = (bhi - blo) + glm::abs(move);

  const bool hu = ct.metadata.valueUnit == "HU";
  // The region's own values: the threshold range, or (labels) the soft-tissue-to-bone range of a CT.
  const double rlo2 = !o.threshold.empty() ? lo : (hu ? 20.0 : ct.valueRange().first);
  const double rhi2 = !o.threshold.empty() ? std::min(hi, ct.valueRange().second) : (hu ? 400.0 : ct.valueRange().second);
  const double ramp = rlo2 + 0.25 * (rhi2 - rlo2);
  json context = {{"id", "context"}, {"source", "ct"}};
  context["transfer"] = hu ? json::parse("[[-300, 0.8, 0.8, 0.8, 0], [-100, 0.8, 0.8, 0.8, 0.002], [150, 0.8, 0.8, 0.8, 0.002], "
                                         "[250, 1, 1, 0.95, 0], [400, 1, 1, 0.95, 0.4]]")
                           : transferFor(ct, glm::vec3(0.8f), 0.2);
  context["regions"] = json::array({{{"label", label},
                                     {"transfer", json::array({json::array({rlo2, 0.5, 0.7, 1.0, 0.0}),
                                                               json::array({ramp, 0.5, 0.7, 1.0, 0.015})})},
                                     {"material", {{"ambient", 1.0}, {"diffuse", 0.0}, {"specular", 0.0},
                                                   {"emissive", {0.0, 0.03, 0.08}}}}}});
  json region = {{"id", "region"}, {"source", "ct"}, {"transfer", json::array()}};
  region["regions"] = json::array({{{"label", label},
                                    {"transfer", json::array({json::array({rlo2, 0.9, 0.5, 0.35, 0.0}),
                                                              json::array({ramp, 0.9, 0.5, 0.35, 0.35})})},
                                    {"material", {{"specular", 0.4}, {"shininess", 20}}}}});
  json doc;
  doc["version"] = render::sceneFormatVersion;
  doc["description"] =
      "A region of " + o.ct +
      (o.threshold.empty() ? " (label " + std::to_string(label) +
                                 (labelName.empty() ? "" : " '" + labelName + "'") + " of " + o.labels + ")"
                           : " (values " + o.threshold + ", largest connected piece)") +
      " moved out of the body by an animated transform while a transparent ghost of it stays in place (vobj "
      "scene ghost)";
  doc["sources"] = json::array({{{"id", "ct"}, {"path", relative(o.ct)}, {"label_path", labelPath}}});
  doc["objects"] = json::array({context, region});
  const double distance = 0.6 * std::max(extent.x, extent.z) / std::tan(glm::radians(14.0)) + 0.5 * extent.y;
  doc["camera"] = {{"projection", "perspective"},
                   {"position", {centre.x, centre.y - distance, centre.z}},
                   {"target", {centre.x, centre.y, centre.z}},
                   {"up", {0, 0, 1}},
                   {"fov_degrees", 28}};
  doc["lights"] = json::parse(R"([{"type": "headlight", "intensity": 0.85}, {"type": "directional", "direction": [1, 1, -1], "intensity": 0.35}])");
  doc["background"] = {0.04, 0.04, 0.06, 1};
  doc["render"] = {{"width", 384},
                   {"height", int(std::clamp(384.0 * extent.z / std::max(extent.x, 1e-9), 64.0, 768.0))},
                   {"step_mm", std::max(1.0, 0.5 * std::min({ct.spacing().x, ct.spacing().y, ct.spacing().z}))},
                   {"early_termination", 0.98}};
  const double t0 = 0.2 * o.seconds, t1 = 0.9 * o.seconds;
  doc["animation"] = {{"fps", 12},
                      {"duration", o.seconds},
                      {"tracks", json::array({{{"object", "region"},
                                               {"property", "transform"},
                                               {"interpolation", "smooth"},
                                               {"keys", json::array({{{"time", t0}, {"value", json::object()}},
                                                                     {{"time", t1}, {"value", {{"translate", {move.x, move.y, move.z}}}}}})}}})}};
  const std::string text = doc.dump(2) + "\n";
  render::parseSceneSpec(text, o.output);  // what is written must read back
  writeFileAtomically(o.output, text);
  std::printf("%s: region of %.0f x %.0f x %.0f mm, moved by (%.0f, %.0f, %.0f) mm from %.2f s to %.2f s\n", o.output.c_str(),
              size.x, size.y, size.z, move.x, move.y, move.z, t0, t1);
  return 0;
}

struct FusionOptions {
  std::string ct, pet, output;
  std::string ctSeries, petSeries;
  std::string mode = "intermixed";
  std::string place = "auto";
  std::string registration;
  int levels = 3, samples = 2000, iterations = 200;
};

// Where the PET goes in the CT's patient space, and why (printed and kept in the description).
struct Placement {
  vobj::dmat4 ctFromPet{1.0};
  std::string how;
};

Placement placePet(const FusionOptions& o, const vobj::Volume& ct, const vobj::Volume& pet) {
  using namespace vobj;
  const std::string& ctFrame = ct.metadata.frameOfReferenceUid;
  const bool shared = !ctFrame.empty() && ctFrame == pet.metadata.frameOfReferenceUid;
  if (!o.registration.empty())
    return {vobj::render::readRegistrationResult(o.registration), "placed by the registration " + o.registration};
  if (o.place == "frame" || (o.place == "auto" && shared))
    return {dmat4(1.0), shared ? "one Frame of Reference: the scanners' patient frame"
                               : "the scanners' patient coordinates, as asked (--place frame)"};
#if defined(VOBJ_HAVE_REGISTRATION)
  namespace reg = vobj::registration;
  reg::RegistrationParams p;
  p.levels = reg::defaultLevels(o.levels);
  p.samples = o.samples;
  p.maxIterations = o.iterations;
  p.refineSameFrame = true;  // asked for, or the frames differ
  std::fprintf(stderr,
               "scene fusion: %s, registering the PET onto the CT (rigid, Mattes mutual information)\n",
               shared ? "--place register" : "the Frames of Reference differ or are unknown");
  // Started from the scanners' coordinates and from the bodies' centres of mass, the better
  // final metric kept: a NIfTI pair keeps the scanner frame (the centres of mass of a CT and a PET
  // body can lie centimetres apart), two scanners' frames need not overlap at all.
  std::optional<reg::RegistrationResult> best;
  for (const reg::Init init : {reg::Init::Frame, reg::Init::Moments}) {
    p.init = init;
    reg::RegistrationResult r;
    try {
      r = reg::registerVolumes(ct, pet, p);
    } catch (const reg::RegistrationError& e) {
      std::fprintf(stderr, "scene fusion: from the %s initialisation: %s\n", reg::toString(init), e.what());
      continue;
    }
    std::fprintf(stderr, "scene fusion: from the %s initialisation: final metric %.6g, %.1f s\n",
                 reg::toString(init), r.finalMetric, r.seconds);
    if (!best || r.finalMetric < best->finalMetric) best = std::move(r);
  }
  if (!best)
    throw ArgumentError(
        "the PET could not be registered onto the CT (above): give --registration T.json (vobj register) "
        "or --place frame",
        {o.pet});
  for (const auto& w : best->warnings) std::fprintf(stderr, "scene fusion: warning: %s\n", w.c_str());
  char b[160];
  std::snprintf(b, sizeof b, "registered here (rigid, from the %s initialisation, final metric %.4g)",
                reg::toString(best->init.method), best->finalMetric);
  return {best->fixedFromMoving, b};
#else
  throw ArgumentError(
      "the PET and CT do not share a Frame of Reference and this build has no registration: give "
      "--registration T.json (vobj register) or --place frame");
#endif
}

int runFusion(const FusionOptions& o) {
  using namespace vobj;
  if (o.output.empty()) throw ArgumentError("give -o SCENE.json");
  if (o.mode != "intermixed" && o.mode != "mip")
    throw ArgumentError("--mode: '" + o.mode + "' is not one of intermixed|mip");
  if (o.place != "auto" && o.place != "frame" && o.place != "register")
    throw ArgumentError("--place: '" + o.place + "' is not one of auto|frame|register");
  if (!o.registration.empty() && o.place != "auto")
    throw ArgumentError("--registration places the PET: leave --place out");
  refuseOutputOverInput(o.output, {o.ct, o.pet, o.registration});
  if (!o.registration.empty()) vobj::render::readRegistrationResult(o.registration);  // a bad file is said before anything loads
  const Volume ct = io::loadOne(o.ct, {o.ctSeries, std::nullopt, std::nullopt, false});
  const Volume pet = io::loadOne(o.pet, {o.petSeries, std::nullopt, std::nullopt, false});
  // NIfTI keeps no unit: a CT from it is taken as HU (dcm2niix writes HU); a known other unit is refused.
  if (!ct.metadata.valueUnit.empty() && ct.metadata.valueUnit != "HU")
    throw ArgumentError("the CT's values are not in HU (unit '" + ct.metadata.valueUnit + "', modality '" +
                            ct.metadata.modality + "'): the CT preset would misclassify them",
                        {o.ct});
  if (ct.metadata.valueUnit.empty())
    std::fprintf(stderr, "scene fusion: %s names no unit (NIfTI): its values are taken as HU\n",
                 o.ct.c_str());
  if (!pet.metadata.suvFactor)
    throw ArgumentError("the PET has no SUV factor (unit '" + pet.metadata.valueUnit + "'; " +
                            pet.metadata.suvReason + "): its transfer function is in SUV",
                        {o.pet});
  const double suvFactor = *pet.metadata.suvFactor;
  const Placement place = placePet(o, ct, pet);

  const fs::path folder = fs::absolute(o.output).parent_path();
  const auto relative = [&](const std::string& p) {
    return fs::absolute(p).lexically_relative(folder).generic_string();
  };
  render::SourceSpec ctSpec, petSpec;
  ctSpec.id = "ct", ctSpec.path = relative(o.ct), ctSpec.seriesUid = o.ctSeries;
  petSpec.id = "pet", petSpec.path = relative(o.pet), petSpec.seriesUid = o.petSeries;
  petSpec.units = render::SourceSpec::Units::Suv;
  const auto [suvLo, suvHi] = pet.valueRange();
  const render::Scene scene =
      vobj::apps::fusionScene(std::make_shared<render::DataSource>("ct", std::make_shared<const Volume>(ct)),
                              std::make_shared<render::DataSource>("pet", std::make_shared<const Volume>(pet)),
                              place.ctFromPet, o.mode == "mip");
  json doc = json::parse(render::sceneToJson(scene, {ctSpec, petSpec}));
  char range[160];
  std::snprintf(range, sizeof range, "SUV %.2f to %.2f (SUVbw factor %.6g ml/Bq)", suvLo * suvFactor,
                suvHi * suvFactor, suvFactor);
  doc["description"] = "CT/PET fusion of " + o.ct + " and " + o.pet +
                       ": CT bone and faint soft tissue, PET in " + range + " with hot iron" +
                       (o.mode == "mip" ? " as a maximum intensity projection" : ", intermixed") + "; " +
                       place.how + " (vobj scene fusion)";
  const std::string text = doc.dump(2) + "\n";
  render::parseSceneSpec(text, o.output);  // what is written must read back
  writeFileAtomically(o.output, text);
  const dvec3 shift(place.ctFromPet[3]);
  std::printf("%s: CT %dx%dx%d, PET %dx%dx%d in %s, %s; the PET's translation (%.2f, %.2f, %.2f) mm\n",
              o.output.c_str(), ct.dims().x, ct.dims().y, ct.dims().z, pet.dims().x, pet.dims().y,
              pet.dims().z, range, place.how.c_str(), shift.x, shift.y, shift.z);
  return 0;
}

vobj::cli::Registrar reg{
    "scene",
    "Write scene files: fan (time steps of a 4D series), ghost (a region moved out), "
    "fusion (CT/PET)",
    [](CLI::App& sub) {
      sub.require_subcommand(1);
      auto o = std::make_shared<FanOptions>();
      CLI::App* fan =
          sub.add_subcommand("fan", "Time steps of a 4D series side by side, on an arc, or played back");
      fan->add_option("series", o->series, "4D series: DICOM folder or NIfTI file")->required();
      fan->add_option("--steps", o->steps, "Time points, e.g. 0,2,4,6,8 (default 0)");
      fan->add_option("--axis", o->axis, "x: side by side along x (default); arc: on an arc");
      fan->add_option("--by", o->mapping, "Time mapped to color (default) or opacity");
      fan->add_option("--gap", o->gapMm, "Space between neighbouring steps, mm (default 20)");
      fan->add_option("--arc-degrees", o->arcDegrees, "Angle between neighbours on the arc (default 20)");
      fan->add_flag("--playback", o->playback, "One object whose time point is animated instead");
      fan->add_option("--seconds-per-step", o->playbackS, "Playback: seconds per time step (default 0.1)");
      fan->add_option("--series-uid", o->seriesUid, "SeriesInstanceUID when the folder holds several");
      fan->add_option("-o,--output", o->output, "Scene file to write")->required();
      auto g = std::make_shared<GhostOptions>();
      CLI::App* ghost = sub.add_subcommand(
          "ghost", "A region moved out by an animated transform, a transparent ghost of it in place");
      ghost->add_option("ct", g->ct, "Volume: DICOM folder or NIfTI file")->required();
      ghost->add_option("--threshold", g->threshold,
                        "LO:HI: the largest connected piece of values in the range (ITK)");
      ghost->add_option(
          "--labels", g->labels,
          "Label volume on the same grid (NIfTI or DICOM), or a DICOM SEG of the CT (mapped onto its grid)");
      ghost->add_option("--label", g->label, "The region's label in --labels (a DICOM SEG's Segment Number)");
      ghost->add_option("--move", g->move, "X,Y,Z mm the region moves (default: out to the right)");
      ghost->add_option("--seconds", g->seconds, "Length of the animation (default 2 s)");
      ghost->add_option("-o,--output", g->output, "Scene file to write")->required();
      auto f = std::make_shared<FusionOptions>();
      CLI::App* fusion = sub.add_subcommand("fusion", "A PET in SUV over its CT, aligned");
      fusion->add_option("ct", f->ct, "CT: DICOM folder or NIfTI file (HU)")->required();
      fusion->add_option("pet", f->pet, "PET: DICOM folder or NIfTI file with an SUV factor")->required();
      fusion->add_option("--mode", f->mode,
                         "intermixed: PET and CT composited together (default); mip: the PET as a maximum "
                         "intensity projection");
      fusion->add_option("--registration", f->registration,
                         "fixedFromMoving of vobj register CT PET -o T.json places the PET");
      fusion->add_option("--place", f->place,
                         "auto: the patient frame when both share a Frame of Reference, else registered here "
                         "(default); frame; register");
      fusion->add_option("--levels", f->levels, "Registration here: pyramid levels (default 3)")
          ->check(CLI::Range(1, 8));
      fusion
          ->add_option("--samples", f->samples, "Registration here: metric samples per iteration (default 2000)")
          ->check(CLI::Range(200, 100000000));
      fusion
          ->add_option("--iterations", f->iterations,
                       "Registration here: largest number of iterations per level (default 200)")
          ->check(CLI::Range(1, 100000));
      fusion->add_option("--ct-series", f->ctSeries,
                         "SeriesInstanceUID of the CT when its folder holds several");
      fusion->add_option("--pet-series", f->petSeries,
                         "SeriesInstanceUID of the PET when its folder holds several");
      fusion->add_option("-o,--output", f->output, "Scene file to write")->required();
      return [o, fan, g, ghost, f, fusion] {
        if (fan->parsed()) return runFan(*o);
        if (ghost->parsed()) return runGhost(*g);
        if (fusion->parsed()) return runFusion(*f);
        return 2;
      };
    }};

}  // namespace
namespace vobj::apps {

render::Scene fusionScene(std::shared_ptr<render::DataSource> ctSource, std::shared_ptr<render::DataSource> petSource,
                          const dmat4& ctFromPet, bool mip) {
  const Volume& ct = ctSource->volume();
  const auto [lo, hi] = worldBox(ct);
  const dvec3 centre = 0.5 * (lo + hi), size = hi - lo;
  render::Scene scene;
  const render::Histogram none;
  render::VObject c;
  c.id = "ct", c.source = ctSource, c.transfer = render::makePreset("CT fusion", none);
  c.material = {0.35f, 0.65f, 0.2f, 24.0f, glm::vec3(0.0f)};
  render::VObject p;
  p.id = "pet", p.source = petSource,
  p.transfer = render::makePreset("PET hot iron", none);  // SUV: the source's units
  // Uptake glows in its own colour: unshaded, so a lesion reads the same from every side.
  p.material = {1.0f, 0.0f, 0.0f, 1.0f, glm::vec3(0.1f, 0.02f, 0.0f)};
  p.shading = false;
  p.worldFromObject = ctFromPet;
  p.compositing = mip ? render::Compositing::Mip : render::Compositing::Dvr;
  scene.objects = {c, p};
  scene.camera = render::synth::framingCamera(centre, 0.5 * std::max(size.x, size.z));
  scene.background = {0.0f, 0.0f, 0.0f, 1.0f};
  scene.render.width = 384;
  scene.render.height = int(std::clamp(384.0 * size.z / std::max(size.x, 1e-9), 64.0, 768.0));
  scene.render.stepMm =
      std::clamp(0.5 * std::min({ct.spacing().x, ct.spacing().y, ct.spacing().z}), 1.0, 4.0);
  scene.render.earlyTermination = 0.98f;
  return scene;
}

}  // namespace vobj::apps
#endif
