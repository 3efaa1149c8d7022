#pragma once
// Renderers turn a Scene into a premultiplied float image. Each call is independent: the same
// scene gives the same image for any thread count (invariant 5).
#include <memory>
#include <string>
#include <vector>

#include "vobj/render/image.h"
#include "vobj/render/kernels.h"
#include "vobj/render/scene.h"

namespace vobj::render {

class Renderer {
 public:
  virtual ~Renderer() = default;
  virtual std::string name() const = 0;
  // Throws GeometryError / ArgumentError for scenes that cannot be rendered (singular transforms,
  // degenerate cameras); never returns non-finite pixels.
  virtual Image render(const Scene& scene, RenderStats* stats = nullptr) = 0;
};

// "reference" or "segmented"; throws ArgumentError naming the known renderers otherwise.
std::unique_ptr<Renderer> makeRenderer(const std::string& name);
std::vector<std::string> rendererNames();

}  // namespace vobj::render
