#pragma once
// Renderers turn a Scene into a premultiplied float image. Each call is independent: the same
// scene gives the same image for any thread count (invariant 5).
#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "vobj/core/error.h"
#include "vobj/render/image/image.h"
#include "vobj/render/kernels/shading.h"
#include "vobj/render/renderers/render_stats.h"
#include "vobj/render/scene/scene.h"

namespace vobj::render {

// A frame given up because its caller raised the renderer's cancel flag (Renderer::setCancelFlag):
// asked for, not a fault of the scene.
class RenderCancelled : public Error {
 public:
  RenderCancelled() : Error("frame cancelled") {}
  const char* kind() const override { return "render cancelled"; }
};

class Renderer {
 public:
  virtual ~Renderer() = default;
  virtual std::string name() const = 0;
  // Throws GeometryError / ArgumentError for scenes that cannot be rendered (singular transforms,
  // degenerate cameras); never returns non-finite pixels. Throws RenderCancelled when the cancel
  // flag is raised before the frame's last screen tile starts.
  virtual Image render(const Scene& scene, RenderStats* stats = nullptr) = 0;

  // A frame in progress stops at its next screen tile once *flag is true, so a viewer can drop a
  // frame that a camera move made stale instead of waiting for it. The flag is only read; it must
  // outlive every render() that sees it. Null (the default): frames always run to the end.
  void setCancelFlag(const std::atomic<bool>* flag) { cancel_ = flag; }

 protected:
  // Renderers call this before each screen tile (and before preparing a frame).
  void throwIfCancelled() const {
    if (cancel_ && cancel_->load(std::memory_order_relaxed)) throw RenderCancelled();
  }

 private:
  const std::atomic<bool>* cancel_ = nullptr;
};

// "reference" or "segmented"; throws ArgumentError naming the known renderers otherwise.
std::unique_ptr<Renderer> makeRenderer(const std::string& name);
std::vector<std::string> rendererNames();

}  // namespace vobj::render
