#include "vobj/render/renderer.h"

#include "vobj/core/error.h"
#if __has_include("vobj/render/reference_renderer.h")
#include "vobj/render/reference_renderer.h"
#define VOBJ_HAVE_REFERENCE 1
#endif
#if __has_include("vobj/render/segmented_renderer.h")
#include "vobj/render/segmented_renderer.h"
#define VOBJ_HAVE_SEGMENTED 1
#endif

namespace vobj::render {

std::vector<std::string> rendererNames() {
  std::vector<std::string> n;
#ifdef VOBJ_HAVE_SEGMENTED
  n.push_back("segmented");
#endif
#ifdef VOBJ_HAVE_REFERENCE
  n.push_back("reference");
#endif
  return n;
}

std::unique_ptr<Renderer> makeRenderer(const std::string& name) {
#ifdef VOBJ_HAVE_REFERENCE
  if (name == "reference") return std::make_unique<ReferenceRenderer>();
#endif
#ifdef VOBJ_HAVE_SEGMENTED
  if (name == "segmented") return std::make_unique<SegmentedRenderer>();
#endif
  std::string known;
  for (const auto& n : rendererNames()) known += (known.empty() ? "" : ", ") + n;
  throw ArgumentError("unknown renderer '" + name + "' (known: " + known + ")");
}

}  // namespace vobj::render
