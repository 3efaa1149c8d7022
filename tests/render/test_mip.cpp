// Per-object maximum intensity projection (Compositing::Mip): the projected value is the maximum
// of the object's samples on the ray, both renderers give the same image, and a MIP object
// combines with DVR objects at its maximum's depth.
#include <gtest/gtest.h>

#include <cmath>

#include "vobj/core/error.h"
#include "vobj/render/phantoms/synthetic.h"
#include "vobj/render/renderers/reference_renderer.h"
#include "vobj/render/renderers/segmented_renderer.h"
#include "vobj/render/scene/scene_file.h"
#include "brute_force.h"

using namespace vobj;
using namespace vobj::render;
using vobj::render::test::maxAlpha;
using vobj::render::test::maxDiff;

namespace {

constexpr int kN = 24;            // voxels along x
constexpr double kSpacing = 2.0;  // mm
constexpr double kPeak = 7.3;     // voxel x of the tent's apex (not on a sample)

// Voxel x coordinate of world x on the centred grid.
double voxelX(double x) { return x / kSpacing + (kN - 1) / 2.0; }
// A tent along x, constant across, with its apex between voxel centres: the renderers
// interpolate its voxels linearly along x (reconstructed() below repeats that), so the largest
// sample is not simply the largest voxel.
double tent(double vx) { return 150.0 - 12.0 * std::abs(vx - kPeak); }

// Interpolated value of the tent's voxels at voxel x (clamped to the edge), as the renderers see it.
double reconstructed(double vx) {
  const double c = std::clamp(vx, 0.0, double(kN - 1));
  const double i = std::min(std::floor(c), double(kN - 2));
  const double f = c - i;
  return tent(i) * (1 - f) + tent(i + 1) * f;
}

Scene tentScene(double stepMm) {
  Scene s;
  Volume v = synth::makeVolume({kN, 10, 10}, {kSpacing, kSpacing, kSpacing}, VoxelType::Float32,
                               [](const dvec3& p) { return tent(voxelX(p.x)); });
  s.sources.push_back(synth::makeSource("tent", std::move(v)));
  VObject o;
  o.id = "mip";
  o.source = s.sources[0];
  // Colour and alpha grow with the value: the pixel tells which value was projected.
  o.transfer = TransferFunction({{0.0f, glm::vec3(0.0f), 0.0f}, {200.0f, glm::vec3(1.0f), 0.8f}});
  o.shading = false;
  o.compositing = Compositing::Mip;
  s.objects.push_back(o);
  s.camera = synth::orthographicCamera(dvec3(0.0), 18.0, {1, 0, 0});  // rays along +x, all inside
  s.lights.clear();
  s.render.width = 12;
  s.render.height = 12;
  s.render.stepMm = stepMm;
  s.render.opacityUnitMm = 1.0;
  return s;
}

}  // namespace

TEST(Mip, PixelIsTheTransferFunctionOfTheLargestSample) {
  for (const double step : {0.37, 1.0, 2.9}) {
    SCOPED_TRACE(step);
    const Scene scene = tentScene(step);
    // Every ray is parallel to x and starts 1000 mm before the target: sample k sits at world
    // x = -1000 + k * step. Its samples inside the box [-0.5, n - 0.5] in voxel x are the object's.
    double best = -1e30;
    for (std::int64_t k = 0; k < std::int64_t(3000 / step); ++k) {
      const double vx = voxelX(-1000.0 + double(k) * step);
      if (vx >= -0.5 && vx <= kN - 0.5) best = std::max(best, reconstructed(vx));
    }
    ASSERT_GT(best, 140.0);
    const float a = float(0.8 * best / 200.0);  // alpha as the function gives it: no step correction
    const glm::vec4 expected(glm::vec3(float(best / 200.0) * a), a);
    ReferenceRenderer ref;
    SegmentedRenderer seg;
    for (const Image& img : {ref.render(scene), seg.render(scene)})
      for (const glm::vec4& p : img.pixels)
        for (int c = 0; c < 4; ++c) EXPECT_NEAR(p[c], expected[c], 2e-4f) << c;
  }
}

TEST(Mip, DiffersFromDvrAndCountsEverySampleScanned) {
  Scene scene = tentScene(1.0);
  RenderStats mipStats, dvrStats;
  const Image mip = ReferenceRenderer().render(scene, &mipStats);
  scene.objects[0].compositing = Compositing::Dvr;
  const Image dvr = ReferenceRenderer().render(scene, &dvrStats);
  EXPECT_GT(maxDiff(mip, dvr), 0.05f);
  // The scan takes every sample of the object's interval: 48 mm at 1 mm, 48 or 49 samples per ray
  // (the box's faces fall on samples) for each of the 144 rays.
  EXPECT_EQ(mipStats.samplesPerObject[0] % 144u, 0u);
  EXPECT_GE(mipStats.samplesPerObject[0], 144u * 48u);
  EXPECT_LE(mipStats.samplesPerObject[0], 144u * 49u);
  RenderStats segStats;
  scene.objects[0].compositing = Compositing::Mip;
  SegmentedRenderer().render(scene, &segStats);
  EXPECT_EQ(segStats.samplesPerObject, mipStats.samplesPerObject);
}

TEST(Mip, PetMipInShadedCtIsTheSameImageInBothRenderers) {
  Scene scene = synth::torsoScene({48, 32, 40}, {8.0, 8.0, 8.0}, 64, 64);
  scene.sources.push_back(synth::makeSource("pet", synth::makeTorsoPet({24, 16, 20}, {16, 16, 16})));
  VObject pet;
  pet.id = "pet";
  pet.source = scene.sources.back();
  pet.transfer = TransferFunction({{1.5f, {1.0f, 0.2f, 0.0f}, 0.0f}, {8.0f, {1.0f, 1.0f, 0.3f}, 0.9f}});
  pet.shading = false;
  pet.compositing = Compositing::Mip;
  // Between the torso's objects and after them: scene order decides at shared samples.
  scene.objects.insert(scene.objects.begin() + 1, pet);
  pet.id = "pet2";
  pet.worldFromObject = translation(dvec3(30.0, 0.0, 10.0));
  scene.objects.push_back(pet);
  const Image ref = ReferenceRenderer().render(scene);
  EXPECT_GT(maxAlpha(ref), 0.3f);
  for (const test::KernelVariant& v : test::kKernelVariants) {
    if (!v.runsHere()) continue;
    for (const int brick : {8, 32}) {
      RenderStats st;
      const Image seg = SegmentedRenderer(v.options(brick, 13)).render(scene, &st);
      EXPECT_LE(maxDiff(seg, ref), 1e-4f) << v.name << " brick " << brick;
    }
  }
  // The MIP objects change the picture where they overlap the CT.
  Scene without = scene;
  without.objects.erase(without.objects.begin() + 1);
  without.objects.pop_back();
  EXPECT_GT(maxDiff(ReferenceRenderer().render(without), ref), 0.1f);
}

TEST(Mip, OpaqueDvrInFrontHidesTheMaximumAndBehindItDoesNot) {
  // A MIP ball and an opaque slab, the slab either in front of the ball's centre or behind it.
  for (const double slabY : {-30.0, 30.0}) {
    Scene s;
    s.sources.push_back(synth::makeSource("ball", synth::makeBall({32, 32, 32}, {1, 1, 1}, 10.0, 200.0)));
    s.sources.push_back(synth::makeSource("slab", synth::makeSlab({40, 4, 40}, {1, 1, 1}, 100.0)));
    VObject ball;
    ball.id = "ball";
    ball.source = s.sources[0];
    ball.transfer = TransferFunction({{0.0f, {1, 0, 0}, 0.0f}, {200.0f, {1, 0, 0}, 1.0f}});
    ball.shading = false;
    ball.compositing = Compositing::Mip;
    VObject slab;
    slab.id = "slab";
    slab.source = s.sources[1];
    slab.transfer = synth::constantTransfer({0, 0, 1}, 1.0f);
    slab.shading = false;
    slab.worldFromObject = translation(dvec3(0.0, slabY, 0.0));
    s.objects = {ball, slab};
    s.camera = synth::orthographicCamera(dvec3(0.0), 60.0, {0, 1, 0});  // looking along +y
    s.lights.clear();
    s.render.width = s.render.height = 9;
    s.render.stepMm = 0.5;
    for (const Image& img : {ReferenceRenderer().render(s), SegmentedRenderer().render(s)}) {
      const glm::vec4 centre = img.at(4, 4);
      if (slabY < 0) {
        EXPECT_NEAR(centre.b, 1.0f, 1e-3f);  // the slab in front covers the ball
        EXPECT_NEAR(centre.r, 0.0f, 1e-3f);
      } else {
        EXPECT_GT(centre.r, 0.9f);  // the ball's maximum in front of the slab
        EXPECT_LT(centre.b, 0.1f);
      }
    }
  }
}

TEST(Mip, SceneFileKeyRoundTrips) {
  const std::string text = R"({"version": 1,
    "sources": [{"id": "b", "phantom": {"generator": "ball", "dims": [8, 8, 8]}}],
    "objects": [{"id": "o", "source": "b", "transfer": [[0, 1, 1, 1, 0], [200, 1, 1, 1, 1]], "compositing": "mip"},
                {"id": "d", "source": "b", "transfer": [], "compositing": "dvr"}]})";
  const LoadedScene l = parseScene(text, "/s.json");
  EXPECT_EQ(l.scene.objects[0].compositing, Compositing::Mip);
  EXPECT_EQ(l.scene.objects[1].compositing, Compositing::Dvr);
  const LoadedScene again = parseScene(sceneToJson(l.scene, l.sources), "/s.json");
  EXPECT_EQ(again.scene.objects[0].compositing, Compositing::Mip);
  try {
    parseScene(R"({"version": 1, "sources": [{"id": "b", "phantom": {"generator": "ball"}}],
      "objects": [{"id": "o", "source": "b", "transfer": [], "compositing": "max"}]})",
               "/s.json");
    FAIL() << "no error";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.context().jsonPointer, "/objects/0/compositing");
  }
}
