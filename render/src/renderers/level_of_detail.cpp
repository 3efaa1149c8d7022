#include "vobj/render/renderers/level_of_detail.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include "vobj/core/error.h"
#include "vobj/core/parallel.h"
#include "vobj/render/scene/validate.h"

namespace vobj::render {

namespace {

struct Blocks {
  int width = 0, height = 0;  // coarse image
  // Full-frame pixels the coarse image's blocks reach past the frame on each side (half of what
  // whole blocks add), horizontally and vertically.
  double marginX = 0.0, marginY = 0.0;
};

Blocks blocksOf(const RenderSettings& rs, int pixelSize) {
  Blocks b;
  b.width = (rs.width + pixelSize - 1) / pixelSize;
  b.height = (rs.height + pixelSize - 1) / pixelSize;
  b.marginX = 0.5 * double(b.width * pixelSize - rs.width);
  b.marginY = 0.5 * double(b.height * pixelSize - rs.height);
  return b;
}

void validateLod(const LevelOfDetail& lod) {
  if (const auto p = check(lod)) throw ArgumentError("level of detail " + p->message);
}

}  // namespace

Scene coarseScene(const Scene& scene, const LevelOfDetail& lod) {
  validateLod(lod);
  Scene s = scene;
  if (lod.pixelSize > 1) {
    const Blocks b = blocksOf(scene.render, lod.pixelSize);
    // The coarse view spans b.height blocks of pixelSize rows where the frame spans height rows.
    const double widen = double(b.height * lod.pixelSize) / double(scene.render.height);
    s.render.width = b.width;
    s.render.height = b.height;
    Camera& c = s.camera;
    if (widen == 1.0) {
      // Whole blocks: the frame's own view, not one recomputed with round-off.
    } else if (c.projection == Camera::Projection::Perspective)
      c.fovDegrees = glm::degrees(2.0 * std::atan(std::tan(glm::radians(c.fovDegrees) * 0.5) * widen));
    else
      c.heightMm *= widen;
  }
  s.render.stepMm = std::min(scene.render.stepMm * lod.stepScale, kMaxStepMm);
  return s;
}

Image upsample(const Image& coarse, const Scene& scene, const LevelOfDetail& lod) {
  validateLod(lod);
  const RenderSettings& rs = scene.render;
  if (lod.pixelSize == 1 && coarse.width == rs.width && coarse.height == rs.height) return coarse;
  const Blocks b = blocksOf(rs, lod.pixelSize);
  if (coarse.width != b.width || coarse.height != b.height)
    throw ArgumentError("upsample: the coarse image is " + std::to_string(coarse.width) + "x" +
                        std::to_string(coarse.height) + ", the level of detail's is " + std::to_string(b.width) +
                        "x" + std::to_string(b.height));
  // Pixel x's centre lies at x + 0.5 + marginX on the coarse view, in full pixels; block i's
  // centre at (i + 0.5) * pixelSize.
  struct Tap {
    int i0, i1;
    float w1;  // weight of i1
  };
  const auto axis = [&](int full, double margin, int blocks) {
    std::vector<Tap> taps(static_cast<std::size_t>(full));
    for (int x = 0; x < full; ++x) {
      const double u = std::clamp((double(x) + 0.5 + margin) / double(lod.pixelSize) - 0.5, 0.0, double(blocks - 1));
      const int i0 = std::min(int(u), blocks - 1);
      taps[std::size_t(x)] = {i0, std::min(i0 + 1, blocks - 1), float(u - double(i0))};
    }
    return taps;
  };
  const auto tx = axis(rs.width, b.marginX, b.width);
  const auto ty = axis(rs.height, b.marginY, b.height);
  Image out;
  out.width = rs.width;
  out.height = rs.height;
  out.pixels.resize(std::size_t(rs.width) * std::size_t(rs.height));
  // Rows of pixels between the same two block rows share their vertical blend: blend those two
  // rows once (b.width pixels), then interpolate along x (one mix per pixel, not three).
  parallelFor(
      0, rs.height,
      [&](std::int64_t y) {
        const Tap& v = ty[std::size_t(y)];
        std::vector<glm::vec4> row(static_cast<std::size_t>(b.width));
        for (int i = 0; i < b.width; ++i) row[std::size_t(i)] = glm::mix(coarse.at(i, v.i0), coarse.at(i, v.i1), v.w1);
        glm::vec4* dst = &out.at(0, int(y));
        for (int x = 0; x < rs.width; ++x) {
          const Tap& u = tx[std::size_t(x)];
          dst[x] = glm::mix(row[std::size_t(u.i0)], row[std::size_t(u.i1)], u.w1);
        }
      },
      rs.threads, 16);
  return out;
}

Image renderAtDetail(Renderer& renderer, const Scene& scene, const LevelOfDetail& lod, RenderStats* stats) {
  const auto t0 = std::chrono::steady_clock::now();
  const auto ms = [](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
  };
  if (lod == LevelOfDetail{}) return renderer.render(scene, stats);
  const Scene coarse = coarseScene(scene, lod);
  const Image low = renderer.render(coarse, stats);
  const auto t1 = std::chrono::steady_clock::now();
  Image img = upsample(low, scene, lod);
  if (stats) {
    stats->phaseMs.emplace_back("upsample", ms(t1));
    stats->counters.emplace_back("lod_pixel_size", double(lod.pixelSize));
    stats->counters.emplace_back("lod_step_scale", lod.stepScale);
    stats->totalMs = ms(t0);
  }
  return img;
}

void InteractiveDetail::reset(const RenderSettings& rs) {
  validateLod(rs.interaction);
  if (const auto p = checkInteractionBudgetMs(rs.interactionBudgetMs))
    throw ArgumentError("interaction " + p->message);
  base_ = rs.interaction;
  width_ = rs.width;
  height_ = rs.height;
  budgetMs_ = rs.interactionBudgetMs;
  pixelSize_ = base_.pixelSize;
  sw_ = sx_ = sy_ = sxx_ = sxy_ = 0.0;
  fixedMs_ = 0.0;
  msPerRay_ = -1.0;
}

double InteractiveDetail::raysAt(int pixelSize) const {
  RenderSettings rs;
  rs.width = width_;
  rs.height = height_;
  const Blocks b = blocksOf(rs, pixelSize);
  return double(b.width) * double(b.height);
}

double InteractiveDetail::predictedMs(int pixelSize) const {
  return msPerRay_ < 0.0 ? -1.0 : fixedMs_ + msPerRay_ * raysAt(pixelSize);
}

void InteractiveDetail::fit() {
  // Least squares of y = a + b x; a spread of the rays under 1 % of their mean fits the cost per
  // ray alone (a = 0). Neither part may be negative: the other then takes all of the time.
  const double mean = sx_ / sw_;
  const double var = sxx_ / sw_ - mean * mean;
  if (var > 1e-4 * mean * mean) {
    const double b = (sxy_ / sw_ - mean * (sy_ / sw_)) / var;
    const double a = sy_ / sw_ - b * mean;
    if (a >= 0.0 && b >= 0.0) {
      fixedMs_ = a;
      msPerRay_ = b;
      return;
    }
    if (b < 0.0) {
      fixedMs_ = sy_ / sw_;
      msPerRay_ = 0.0;
      return;
    }
  }
  fixedMs_ = 0.0;
  msPerRay_ = sy_ / sx_;
}

void InteractiveDetail::startFromFullFrame(double wallMs) {
  if (!(budgetMs_ > 0.0) || !(wallMs >= 0.0) || !std::isfinite(wallMs) || sw_ > 0.0) return;
  const double perRay = wallMs / raysAt(1);
  int p = base_.pixelSize;
  while (p < kMaxLodPixelSize && perRay * raysAt(p) > budgetMs_) ++p;
  pixelSize_ = p;
}
void InteractiveDetail::record(const LevelOfDetail& used, double wallMs) {
  if (!(budgetMs_ > 0.0) || !(wallMs >= 0.0) || !std::isfinite(wallMs)) return;
  if (const auto p = check(used)) throw ArgumentError("level of detail " + p->message);
  const double x = raysAt(used.pixelSize);
  // Each new frame weighs as much as all before it (the sums halve), so the model follows a
  // change of view or load within a few frames.
  sw_ = 0.5 * sw_ + 1.0;
  sx_ = 0.5 * sx_ + x;
  sy_ = 0.5 * sy_ + wallMs;
  sxx_ = 0.5 * sxx_ + x * x;
  sxy_ = 0.5 * sxy_ + x * wallMs;
  fit();
  const double limit = fixedMs_ < 0.75 * budgetMs_ ? budgetMs_ : fixedMs_ + 0.25 * budgetMs_;
  const auto finest = [&](double limitMs) {
    int p = base_.pixelSize;
    while (p < kMaxLodPixelSize && predictedMs(p) > limitMs) ++p;
    return p;
  };
  const int coarsen = finest(limit);
  if (coarsen > pixelSize_) {
    pixelSize_ = coarsen;
    return;
  }
  pixelSize_ = std::min(pixelSize_, finest(fixedMs_ + kRefineMargin * (limit - fixedMs_)));
}

}  // namespace vobj::render
