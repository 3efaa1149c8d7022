#include "vobj/render/renderers/renderer.h"

#include "vobj/core/error.h"
#include "vobj/render/renderers/reference_renderer.h"
#include "vobj/render/renderers/segmented_renderer.h"

namespace vobj::render {

std::vector<std::string> rendererNames() { return {"segmented", "reference"}; }

std::unique_ptr<Renderer> makeRenderer(const std::string& name) {
  if (name == "reference") return std::make_unique<ReferenceRenderer>();
  if (name == "segmented") return std::make_unique<SegmentedRenderer>();
  std::string known;
  for (const auto& n : rendererNames()) known += (known.empty() ? "" : ", ") + n;
  throw ArgumentError("unknown renderer '" + name + "' (known: " + known + ")");
}

}  // namespace vobj::render
