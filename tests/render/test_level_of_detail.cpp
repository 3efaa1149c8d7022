// Levels of detail (level_of_detail.h): a longer step keeps a slab's opacity (opacity correction,
// invariant 3), coarse rays are the full frame's rays through the block centres, upsampling is
// bilinear between those centres, full detail is the renderer's own frame; and a raised cancel
// flag stops a frame with RenderCancelled.
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <future>
#include <thread>

#include "vobj/core/error.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/renderers/level_of_detail.h"
#include "vobj/render/renderers/reference_renderer.h"
#include "vobj/render/renderers/segmented_renderer.h"
#include "vobj/render/scene/validate.h"

using namespace vobj;
using namespace vobj::render;

namespace {

// A constant slab kLayers voxels of kVoxelMm deep along z, seen orthographically along +z with the
// camera plane kGapMm before its front face, unshaded, alpha kAlpha per millimetre.
constexpr int kLayers = 9;
constexpr double kVoxelMm = 1.1;
constexpr double kGapMm = 2.345;  // no multiple of any step below: the grid falls inside the face's voxels
constexpr float kAlpha = 0.08f;
constexpr double kDepthMm = kLayers * kVoxelMm;

Scene slab(double stepMm, bool exactBoundaries) {
  Scene s;
  s.sources.push_back(synth::makeSource("slab", synth::makeSlab({16, 16, kLayers}, dvec3(kVoxelMm), 100.0)));
  VObject o;
  o.id = "slab";
  o.source = s.sources.back();
  o.transfer = synth::constantTransfer({1.0f, 0.5f, 0.25f}, kAlpha);
  o.shading = false;
  s.objects.push_back(o);
  s.camera.projection = Camera::Projection::Orthographic;
  s.camera.position = dvec3(0.3, -0.2, -0.5 * kDepthMm - kGapMm);
  s.camera.target = s.camera.position + dvec3(0.0, 0.0, 1.0);
  s.camera.up = dvec3(0.0, 1.0, 0.0);
  s.camera.heightMm = 4.0;
  s.render.width = 4;
  s.render.height = 4;
  s.render.stepMm = stepMm;
  s.render.opacityUnitMm = 1.0;
  s.render.earlyTermination = 1.0f;  // the whole slab
  s.render.exactBoundaries = exactBoundaries;
  s.render.threads = 1;
  return s;
}

double maxAbsDiff(const Image& a, const Image& b) {
  double m = 0.0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i)
    for (int c = 0; c < 4; ++c) m = std::max(m, double(std::abs(a.pixels[i][c] - b.pixels[i][c])));
  return m;
}

}  // namespace

// With opacity correction a sample at step d composites 1 - (1 - a)^(d / unit), so n samples
// leave (1 - a)^(n d / unit) of the light: at a coarser step the slab keeps its opacity, up to the
// count of samples that fall in it (n d rounds the depth to whole steps). With exact boundaries
// the first and last sample stand for the exact length, and every step gives (1 - a)^(L / unit).
TEST(LevelOfDetail, ALongerStepKeepsTheSlabsOpacity) {
  const double stepMm = 0.37;
  ReferenceRenderer ref;
  SegmentedRenderer seg;
  for (Renderer* r : {static_cast<Renderer*>(&ref), static_cast<Renderer*>(&seg)})
    for (const double scale : {1.0, 2.0, 3.7, 8.0})
      for (const bool exact : {false, true}) {
        SCOPED_TRACE(r->name() + " step scale " + std::to_string(scale) + (exact ? " exact" : ""));
        const Scene s = slab(stepMm, exact);
        const double d = stepMm * scale;
        // Samples t = k d on the ray inside [kGapMm, kGapMm + kDepthMm].
        const double n = std::floor((kGapMm + kDepthMm) / d) - std::ceil(kGapMm / d) + 1.0;
        const double length = exact ? kDepthMm : n * d;
        const double alpha = 1.0 - std::pow(1.0 - double(kAlpha), length / s.render.opacityUnitMm);
        const Image img = renderAtDetail(*r, s, LevelOfDetail{1, scale});
        ASSERT_EQ(img.width, 4);
        for (const glm::vec4& p : img.pixels) EXPECT_NEAR(p.a, alpha, 2e-5);
      }
  // Without the correction (alpha as is per sample: the opacity unit is the step), four times
  // fewer samples let far more light through: what the correction keeps.
  Scene perSample = slab(stepMm, true);
  perSample.render.opacityUnitMm = stepMm;
  const float fine = ref.render(perSample).pixels[0].a;
  perSample.render.stepMm = perSample.render.opacityUnitMm = 4.0 * stepMm;
  EXPECT_LT(ref.render(perSample).pixels[0].a, fine - 0.1f);
}

// Block (i, j) of pixel size p is rendered with the frame's ray through the block's centre: with
// p = 3 and margins of whole pixels that is the ray of one full pixel, so the upsampled image equals
// the full frame there (the weights of the other taps are exactly 0). 100 = 34 * 3 - 2: one pixel
// of margin on each side, block i's centre at pixel 3i; 90 = 30 * 3: block j's at 3j + 1.
TEST(LevelOfDetail, CoarseRaysAreTheFullFramesRaysThroughBlockCentres) {
  Scene s = synth::singleObjectScene(VoxelType::Float32, 32, 100, 90);
  s.render.threads = 2;
  for (const auto projection : {Camera::Projection::Perspective, Camera::Projection::Orthographic}) {
    s.camera.projection = projection;
    s.camera.heightMm = 40.0;
    SCOPED_TRACE(projection == Camera::Projection::Perspective ? "perspective" : "orthographic");
    ReferenceRenderer r;
    const Image full = r.render(s);
    const Scene coarse = coarseScene(s, LevelOfDetail{3, 1.0});
    EXPECT_EQ(coarse.render.width, 34);
    EXPECT_EQ(coarse.render.height, 30);
    const Image up = renderAtDetail(r, s, LevelOfDetail{3, 1.0});
    ASSERT_EQ(up.width, 100);
    ASSERT_EQ(up.height, 90);
    double covered = 0.0, worst = 0.0;
    for (int j = 0; j < 30; ++j)
      for (int i = 0; i < 34; ++i) {
        const int x = 3 * i, y = 3 * j + 1;
        if (x >= 100) continue;
        covered += full.at(x, y).a;
        for (int c = 0; c < 4; ++c) worst = std::max(worst, double(std::abs(up.at(x, y)[c] - full.at(x, y)[c])));
      }
    EXPECT_GT(covered, 50.0);  // the ball covers many of those pixels
    // Only the rays' round-off differs (another width and field of view in RayGenerator).
    EXPECT_LT(worst, 1e-4);
    // Between the block centres the image is interpolated, not the full frame's, and a ball's
    // edge differs: the test above would notice a shifted grid.
    EXPECT_GT(maxAbsDiff(up, full), 1e-3);
  }
}

// Premultiplied RGBA interpolated linearly between block centres: a coarse image that is linear in
// the block indices comes out linear in the pixel's position on the block grid, clamped to the
// outermost centres. 10 x 7 pixels at p = 4: 3 x 2 blocks, their centres at full-pixel coordinates
// 4i + 2 - 1 (margin (12 - 10) / 2) and 4j + 2 - 0.5 (margin (8 - 7) / 2).
TEST(LevelOfDetail, UpsamplingIsBilinearBetweenBlockCentres) {
  Scene s;
  s.render.width = 10;
  s.render.height = 7;
  const LevelOfDetail lod{4, 1.0};
  Image coarse(3, 2);
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 3; ++i) coarse.at(i, j) = glm::vec4(float(i), float(j), float(i) + 10.0f * float(j), 0.5f);
  const Image up = upsample(coarse, s, lod);
  ASSERT_EQ(up.width, 10);
  ASSERT_EQ(up.height, 7);
  for (int y = 0; y < 7; ++y)
    for (int x = 0; x < 10; ++x) {
      const double u = std::clamp((x + 0.5 - 1.0) / 4.0, 0.0, 2.0);  // centre of i at 4i + 1
      const double v = std::clamp((y + 0.5 - 1.5) / 4.0, 0.0, 1.0);  // centre of j at 4j + 1.5
      const glm::vec4 p = up.at(x, y);
      EXPECT_NEAR(p.r, u, 1e-6) << x << "," << y;
      EXPECT_NEAR(p.g, v, 1e-6) << x << "," << y;
      EXPECT_NEAR(p.b, u + 10.0 * v, 1e-5) << x << "," << y;
      EXPECT_EQ(p.a, 0.5f);
    }
  EXPECT_THROW(upsample(Image(2, 2), s, lod), ArgumentError);
}

// Full detail is the renderer's frame bit for bit; a level's frame is the coarse scene's, upsampled,
// with its stats.
TEST(LevelOfDetail, FullDetailIsTheRenderersFrame) {
  const Scene s = synth::overlappingPair(0.25, VoxelType::Int16, 32, 64, 48);
  SegmentedRenderer seg;
  RenderStats st;
  EXPECT_EQ(renderAtDetail(seg, s, LevelOfDetail{}, &st).pixels, seg.render(s).pixels);
  EXPECT_EQ(st.rays, 64u * 48u);
  const Image img = renderAtDetail(seg, s, LevelOfDetail{2, 2.0}, &st);
  EXPECT_EQ(img.width, 64);
  EXPECT_EQ(st.rays, 32u * 24u);
  const Scene coarse = coarseScene(s, LevelOfDetail{2, 2.0});
  EXPECT_EQ(coarse.render.stepMm, 2.0 * s.render.stepMm);
  EXPECT_EQ(coarse.camera.fovDegrees, s.camera.fovDegrees);  // 2 divides 64 and 48: the same view
  EXPECT_EQ(img.pixels, upsample(seg.render(coarse), s, LevelOfDetail{2, 2.0}).pixels);
  bool named = false;
  for (const auto& [k, v] : st.counters) named = named || (k == "lod_pixel_size" && v == 2.0);
  EXPECT_TRUE(named);
  // The step stays within what a renderer accepts.
  Scene far = s;
  far.render.stepMm = 900.0;
  EXPECT_EQ(coarseScene(far, LevelOfDetail{1, 4.0}).render.stepMm, kMaxStepMm);
}

TEST(LevelOfDetail, InvalidLevelsAreRefused) {
  const Scene s = synth::singleObjectScene(VoxelType::Float32, 16, 16, 16);
  ReferenceRenderer r;
  for (const LevelOfDetail bad : {LevelOfDetail{0, 1.0}, LevelOfDetail{kMaxLodPixelSize + 1, 1.0},
                                  LevelOfDetail{2, 0.5}, LevelOfDetail{2, std::nan("")},
                                  LevelOfDetail{2, kMaxLodStepScale * 2.0}}) {
    const auto p = check(bad);
    ASSERT_TRUE(p);
    try {
      renderAtDetail(r, s, bad);
      ADD_FAILURE() << "accepted " << p->message;
    } catch (const ArgumentError& e) {
      EXPECT_EQ(e.message(), "level of detail " + p->message);
    }
    Scene withBad = s;
    withBad.render.interaction = bad;
    const auto q = check(withBad.render);
    ASSERT_TRUE(q);
    EXPECT_EQ(q->key, "interaction");
    EXPECT_EQ(q->message, "interaction " + p->message);
  }
  EXPECT_FALSE(check(LevelOfDetail{}));
  EXPECT_FALSE(check(RenderSettings{}.interaction));
}

// A raised flag stops a frame before its work (both renderers), or at the next screen tile when
// raised while it runs; lowered, the same renderer renders as before.
TEST(LevelOfDetail, ARaisedCancelFlagStopsTheFrame) {
  const Scene s = synth::overlappingPair(0.25, VoxelType::Int16, 32, 48, 48);
  std::atomic<bool> cancel{true};
  ReferenceRenderer ref;
  SegmentedRenderer seg;
  for (Renderer* r : {static_cast<Renderer*>(&ref), static_cast<Renderer*>(&seg)}) {
    SCOPED_TRACE(r->name());
    const Image expected = r->render(s);
    r->setCancelFlag(&cancel);
    cancel = true;
    EXPECT_THROW(r->render(s), RenderCancelled);
    EXPECT_THROW(renderAtDetail(*r, s, LevelOfDetail{2, 2.0}), RenderCancelled);
    cancel = false;
    EXPECT_EQ(r->render(s).pixels, expected.pixels);
    // A frame of many tiles at a very fine step (minutes to the end): raised while it runs, the
    // flag ends it at the next tile.
    Scene slow = s;
    slow.render.width = slow.render.height = 1024;
    slow.render.stepMm = 0.01;
    slow.render.threads = 2;
    auto frame = std::async(std::launch::async, [&] { return r->render(slow); });
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    cancel = true;
    EXPECT_THROW(frame.get(), RenderCancelled);
    r->setCancelFlag(nullptr);
    EXPECT_EQ(r->render(s).pixels, expected.pixels);  // no flag: never cancelled
  }
}

namespace {
// A drag's settings: 800 x 600, the scene's level 2 x 1.5, a budget of 100 ms.
RenderSettings dragSettings() {
  RenderSettings rs;
  rs.width = 800;
  rs.height = 600;
  rs.interaction = {2, 1.5};
  rs.interactionBudgetMs = 100.0;
  return rs;
}
}  // namespace

TEST(LevelOfDetail, ADragStartsFromTheFullFramesTime) {
  // The full frame shown before the drag took 1200 ms for 800 x 600 rays (2.5 us a ray): the first
  // coarse frame gets the finest pixel size whose share of it fits 100 ms, 4 (200 x 150 rays,
  // 75 ms; 3: 267 x 200, 133 ms), not the scene's 2.
  RenderSettings rs = dragSettings();
  InteractiveDetail d(rs);
  d.startFromFullFrame(1200.0);
  EXPECT_EQ(d.next(), (LevelOfDetail{4, 1.5}));
  // A cheap full frame: the scene's level, never finer.
  InteractiveDetail cheap(rs);
  cheap.startFromFullFrame(20.0);
  EXPECT_EQ(cheap.next().pixelSize, 2);
  // Once a drag's frames are recorded they alone decide: a later full frame changes nothing.
  InteractiveDetail later(rs);
  later.record(later.next(), 50.0);
  const LevelOfDetail before = later.next();
  later.startFromFullFrame(100000.0);
  EXPECT_EQ(later.next(), before);
  // No budget: the scene's level whatever the full frame took.
  rs.interactionBudgetMs = 0.0;
  InteractiveDetail fixed(rs);
  fixed.startFromFullFrame(1200.0);
  EXPECT_EQ(fixed.next(), rs.interaction);
}

// InteractiveDetail against frames whose time is a known function of their rays (a fixed part and
// a cost per coarse ray, as a renderer's frame has): from the scene's level it coarsens until the
// frames are within the budget, stays there (no swing between two levels), refines when frames get
// cheaper, never goes finer than the scene's level, does not coarsen without end when the fixed
// part alone is over the budget, and holds every frame at the scene's level without a budget.
TEST(LevelOfDetail, InteractiveFramesAreHeldToTheBudget) {
  RenderSettings rs = dragSettings();
  const auto rays = [&](int p) { return double((rs.width + p - 1) / p) * double((rs.height + p - 1) / p); };
  double usPerRay = 3.0;  // 360 ms at 400 x 300 rays
  const auto frameMs = [&](const LevelOfDetail& l) { return 8.0 + usPerRay * 1e-3 * rays(l.pixelSize); };

  InteractiveDetail d(rs);
  EXPECT_EQ(d.next(), rs.interaction) << "the first frame is at the scene's level";
  EXPECT_LT(d.predictedMs(2), 0.0);
  std::vector<int> sizes;
  for (int f = 0; f < 12; ++f) {
    const LevelOfDetail l = d.next();
    EXPECT_EQ(l.stepScale, 1.5);
    d.record(l, frameMs(l));
    sizes.push_back(d.next().pixelSize);
  }
  // The finest pixel size within 100 ms for this cost is 4 (200 x 150 rays: 98 ms; 3: 168 ms).
  ASSERT_LE(frameMs({4, 1.5}), 100.0);
  ASSERT_GT(frameMs({3, 1.5}), 100.0);
  for (std::size_t f = 2; f < sizes.size(); ++f) EXPECT_EQ(sizes[f], 4) << "frame " << f;
  EXPECT_GT(d.predictedMs(4), 0.0);

  // Cheaper frames (a simpler view): back to the scene's level, not finer.
  usPerRay = 0.1;
  for (int f = 0; f < 6; ++f) d.record(d.next(), frameMs(d.next()));
  EXPECT_EQ(d.next().pixelSize, 2);

  // Dearer frames: coarsens at the first frame over the budget.
  usPerRay = 20.0;
  d.record(d.next(), frameMs(d.next()));
  EXPECT_GT(d.next().pixelSize, 4);
  for (int f = 0; f < 6; ++f) d.record(d.next(), frameMs(d.next()));
  EXPECT_LE(frameMs(d.next()), 100.0);
  EXPECT_GT(frameMs({d.next().pixelSize - 1, 1.5}), InteractiveDetail::kRefineMargin * 100.0)
      << "a finer level would have been within the refinement margin";

  // A fixed part over the budget (a busy machine): no pixel size can meet it, so the rays get a
  // quarter of the budget on top of it rather than the coarsest level. 150 ms + 1 us per ray: the
  // finest pixel size whose rays take at most 25 ms is 5 (160 x 120 rays; 4: 200 x 150).
  usPerRay = 1.0;
  const auto busyMs = [&](const LevelOfDetail& l) { return 150.0 + usPerRay * 1e-3 * rays(l.pixelSize); };
  d.reset(rs);
  for (int f = 0; f < 12; ++f) d.record(d.next(), busyMs(d.next()));
  EXPECT_EQ(d.next().pixelSize, 5);
  EXPECT_NEAR(d.fixedMs(), 150.0, 1.0);

  // No budget: the scene's level whatever the frames take.
  rs.interactionBudgetMs = 0.0;
  d.reset(rs);
  for (int f = 0; f < 4; ++f) {
    d.record(d.next(), 5000.0);
    EXPECT_EQ(d.next(), rs.interaction);
  }
  // A bad budget is refused with the scene file's rule.
  rs.interactionBudgetMs = -3.0;
  EXPECT_THROW(d.reset(rs), ArgumentError);
  ASSERT_TRUE(checkInteractionBudgetMs(-3.0));
  EXPECT_TRUE(checkInteractionBudgetMs(std::nan("")));
  EXPECT_FALSE(checkInteractionBudgetMs(0.0));
  EXPECT_FALSE(checkInteractionBudgetMs(RenderSettings{}.interactionBudgetMs));
}
