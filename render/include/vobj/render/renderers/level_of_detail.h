#pragma once
// Frames at a level of detail (LevelOfDetail, RenderSettings::interaction): one ray per block of
// pixelSize x pixelSize pixels and a step of stepMm * stepScale, the coarse image then brought to
// the frame's size by bilinear interpolation. Both reductions keep what a frame shows: the opacity
// correction of invariant 3 keeps each object's opacity at the longer step, and the coarse rays are
// exactly the full frame's rays through the centres of the blocks (the view is widened to whole
// blocks when pixelSize does not divide the image), so the upsampled image is registered with the
// full one pixel for pixel. `vobj bench interaction` measures each level's time and error.
#include "vobj/render/image/image.h"
#include "vobj/render/renderers/renderer.h"
#include "vobj/render/scene/scene.h"

namespace vobj::render {

// The scene a frame at `lod` renders: width and height ceil(size / pixelSize); the camera's field
// of view (perspective) or height (orthographic) widened to those whole blocks, centred as the
// frame is; step stepMm * stepScale, at most kMaxStepMm. Throws ArgumentError for an invalid lod.
Scene coarseScene(const Scene& scene, const LevelOfDetail& lod);

// `coarse`, rendered from coarseScene(scene, lod), at scene.render.width x height: each pixel
// interpolated bilinearly in premultiplied RGBA between the four nearest block centres (the edge
// blocks' values beyond the outer centres). Throws ArgumentError when `coarse` has another size.
Image upsample(const Image& coarse, const Scene& scene, const LevelOfDetail& lod);

// renderer.render(coarseScene(scene, lod)) upsampled; exactly renderer.render(scene) at
// pixel_size 1 and step_scale 1. The stats are the coarse frame's (rays, samples, counters) with
// counters lod_pixel_size and lod_step_scale, phase upsample, totalMs the whole call.
Image renderAtDetail(Renderer& renderer, const Scene& scene, const LevelOfDetail& lod, RenderStats* stats = nullptr);

// The level of each frame while the camera moves, held to a wall-time budget
// (RenderSettings::interactionBudgetMs). The step scale is the scene's; the pixel size starts at
// the scene's interaction.pixelSize (the finest it goes) and follows the frames' measured times.
// A frame's time is modelled as a fixed part (upsampling to the full image, set-up, and on a busy
// machine the wait for a core) plus a cost per coarse ray, fitted by least squares to the frames
// so far with each new frame weighing as much as all before it (one level alone gives no fixed
// part: the time is then taken as proportional to the rays). The next frame gets the finest pixel
// size whose predicted time is within the budget. When the fixed part alone takes most of the
// budget no pixel size can meet it, and coarser levels would only lose detail: then the rays may
// take a quarter of the budget on top of the fixed part. It refines only when the finer level's
// prediction is within kRefineMargin of that limit, so that it does not swing between two levels
// whose times straddle it; it coarsens at once when a frame was over. Without a budget every frame
// is at the scene's level.
class InteractiveDetail {
 public:
  static constexpr double kRefineMargin = 0.8;
  InteractiveDetail() = default;
  explicit InteractiveDetail(const RenderSettings& rs) { reset(rs); }
  // Starts over for a scene (its size, level and budget), as when a drag begins on another scene.
  void reset(const RenderSettings& rs);
  // The level for the next frame.
  LevelOfDetail next() const { return {pixelSize_, base_.stepScale}; }
  // A full frame (pixel size 1, the full step) took `wallMs`: until the first interactive frame is
  // recorded, the first one starts at the finest pixel size whose share of those rays fits the
  // budget, so that a drag's first frame is within it too. A coarse frame costs at most its rays'
  // share of the full frame (its step is as long or longer); afterwards only record() decides.
  void startFromFullFrame(double wallMs);
  // A frame at `used` took `wallMs` from request to image (renderAtDetail's whole call).
  void record(const LevelOfDetail& used, double wallMs);
  // Predicted wall time of a frame at pixel size p (negative before the first record).
  double predictedMs(int pixelSize) const;
  // The model's fixed part in ms (0 until frames at two levels are recorded).
  double fixedMs() const { return fixedMs_; }

 private:
  double raysAt(int pixelSize) const;
  void fit();
  LevelOfDetail base_{};
  int width_ = 1, height_ = 1;
  double budgetMs_ = 0.0;
  int pixelSize_ = 1;
  // Weighted sums of the records (rays x, time y in ms): w, x, y, xx, xy.
  double sw_ = 0.0, sx_ = 0.0, sy_ = 0.0, sxx_ = 0.0, sxy_ = 0.0;
  double fixedMs_ = 0.0, msPerRay_ = -1.0;
};

}  // namespace vobj::render
