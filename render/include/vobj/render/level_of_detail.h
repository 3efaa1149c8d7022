#pragma once
// Frames at a level of detail (LevelOfDetail, RenderSettings::interaction): one ray per block of
// pixelSize x pixelSize pixels and a step of stepMm * stepScale, the coarse image then brought to
// the frame's size by bilinear interpolation. Both reductions keep what a frame shows: the opacity
// correction of invariant 3 keeps each object's opacity at the longer step, and the coarse rays are
// exactly the full frame's rays through the centres of the blocks (the view is widened to whole
// blocks when pixelSize does not divide the image), so the upsampled image is registered with the
// full one pixel for pixel. `vobj bench interaction` measures each level's time and error.
#include "vobj/render/image.h"
#include "vobj/render/renderer.h"
#include "vobj/render/scene.h"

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

}  // namespace vobj::render
