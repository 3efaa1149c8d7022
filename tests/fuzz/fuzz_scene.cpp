// Scene JSON (parseScene). File sources resolve to a small generated volume, so no file is read;
// inputs whose phantoms would be larger than 2^19 voxels are skipped (generating them is slow and
// tested elsewhere). Oracle: a typed error, or a scene that writes (sceneToJson) to text which
// parses again to the same text.
#include <nlohmann/json.hpp>

#include <memory>

#include "fuzz_support.h"
#include "vobj/core/error.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/scene/scene_file.h"

namespace {

bool phantomsSmall(const nlohmann::json& doc) {
  if (!doc.is_object() || !doc.contains("sources") || !doc["sources"].is_array()) return true;
  for (const auto& s : doc["sources"]) {
    if (!s.is_object()) continue;
    for (const char* key : {"phantom", "label_phantom"}) {
      if (!s.contains(key) || !s[key].is_object()) continue;
      const auto& p = s[key];
      if (!p.contains("dims")) continue;  // a generator's default size: at most 96 x 64 x 80
      const auto& d = p["dims"];
      if (!d.is_array() || d.size() != 3) continue;
      double n = 1.0;
      for (const auto& x : d) n *= x.is_number() ? std::abs(x.get<double>()) : 1.0;
      if (n > double(1 << 19)) return false;
    }
  }
  return true;
}

std::shared_ptr<const vobj::Volume> smallVolume(const vobj::render::SourceSpec& spec) {
  vobj::render::synth::PhantomSpec p;
  p.generator = spec.role == vobj::render::SourceSpec::Role::Labels ? "torso_labels" : "ball";
  p.dims = glm::ivec3(8, 8, 8);
  return std::make_shared<const vobj::Volume>(vobj::render::synth::makePhantom(p));
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const nlohmann::json doc = nlohmann::json::parse(text, nullptr, false);
  if (!doc.is_discarded() && !phantomsSmall(doc)) return 0;
  const std::filesystem::path file = "/fuzz/scene.json";
  std::string written;
  try {
    const vobj::render::LoadedScene s = vobj::render::parseScene(text, file, smallVolume);
    written = vobj::render::sceneToJson(s.scene, s.sources);
  } catch (const vobj::Error&) {
    return 0;
  }
  // What we write, we read back: the same scene, so the same text.
  const vobj::render::LoadedScene again = vobj::render::parseScene(written, file, smallVolume);
  VOBJ_FUZZ_CHECK(vobj::render::sceneToJson(again.scene, again.sources) == written, "scene text round trip");
  return 0;
}
