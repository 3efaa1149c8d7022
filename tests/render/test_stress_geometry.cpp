// Numerical stress suite, geometry (ctest label `stress`): coordinates far from the origin, tiny
// and huge spacings, anisotropic grids, near-singular and mirrored transforms, rays along brick
// faces, edges and corners and grazing a volume face, cameras inside, on and at the boundary of
// objects and clip planes, 1x1 and 8192x8192 images, every brick size and thread count. Each case
// asserts a correct image (a closed form or the double-precision ground truth) on top of
// stress_support.h's checks: finite, deterministic, both renderers agreeing.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

#include "stress_support.h"
#include "vobj/core/error.h"
#include "vobj/render/accel/brick_slots.h"

using namespace vobj;
using namespace vobj::render;
using namespace vobj::render::stress;
using vobj::render::test::maxDiff;

namespace {

// A slab of n voxels along z on a grid of spacing s, wide in x and y, centred on `centre`,
// seen along +z by an orthographic camera: every ray's chord is n * s.
Scene slabAlongZ(dvec3 spacing, int n, float alpha, dvec3 centre = dvec3(0.0)) {
  Scene s = constantObject(synth::makeSlab({12, 12, n}, spacing, 100.0), alpha, kRgb);
  s.objects[0].worldFromObject = translation(centre);
  s.camera = orthographic(
      centre + dvec3(0.1 * spacing.x, -0.2 * spacing.y, -(n * spacing.z) / 2.0 - 7.3 * spacing.z), {0, 0, 1},
      {0, 1, 0}, 4.0 * spacing.x);
  s.render.opacityUnitMm = spacing.z;  // the same optical thickness whatever the spacing
  return s;
}

// A shaded ball scene that can be moved and scaled as a whole (object, camera, step and opacity
// unit), for invariance checks.
Scene ballScene(double scale, dvec3 offset) {
  Scene s;
  s.sources.push_back(synth::makeSource("ball", synth::makeBall({20, 20, 20}, dvec3(1.0), 7.0)));
  VObject o;
  o.id = "ball";
  o.source = s.sources.back();
  o.transfer = synth::rampTransfer(40.0f, 160.0f, {0.9f, 0.6f, 0.3f}, 0.4f);
  o.worldFromObject = translation(offset) * scaling(dvec3(scale));
  s.objects.push_back(o);
  s.camera = synth::perspectiveCamera(offset, 45.0 * scale, glm::normalize(dvec3(0.3, 1.0, -0.2)), 35.0);
  s.render.width = 20;
  s.render.height = 16;
  s.render.stepMm = 0.5 * scale;
  s.render.opacityUnitMm = scale;
  s.render.earlyTermination = 1.0f;
  return s;
}

}  // namespace

TEST(StressGeometry, CoordinatesOneHundredMetresFromTheOrigin) {
  const dvec3 far = glm::normalize(dvec3(1.0, -1.0, 1.0)) * 1e5;
  // A slab over there: the closed form at every step.
  for (const double step : {2.0, 0.5, 0.25}) {
    Scene s = slabAlongZ(dvec3(1.3), 7, 0.2f, far);
    s.render.stepMm = step * 1.3;
    expectClosedForm(renderAgreeing(s, "slab 1e5 mm away, step " + std::to_string(step)), 0.2, 7.0, kRgb);
  }
  // A shaded ball there gives the image it gives at the origin: positions are taken relative to
  // the object, the ray's t from the camera.
  const Image near = renderAgreeing(ballScene(1.0, dvec3(0.0)), "ball at the origin");
  const Image there = renderAgreeing(ballScene(1.0, far), "ball 1e5 mm away");
  EXPECT_GT(test::maxAlpha(near), 0.3f);
  EXPECT_LE(maxDiff(near, there), 1e-4f);
}

TEST(StressGeometry, SpacingOfAHundredthOfAMillimetreAndOfTwentyMillimetres) {
  for (const double spacing : {0.01, 20.0})
    for (const double step : {2.0, 1.0, 0.5, 0.25}) {
      Scene s = slabAlongZ(dvec3(spacing), 7, 0.3f);
      s.render.stepMm = step * spacing;
      expectClosedForm(
          renderAgreeing(s, "spacing " + std::to_string(spacing) + ", step " + std::to_string(step)), 0.3,
          7.0, kRgb);
    }
  // The whole shaded scene scaled by 1/100 and by 20 (grid, camera, step, opacity unit): the image
  // of the 1 mm scene.
  const Image unit = renderAgreeing(ballScene(1.0, dvec3(0.0)), "1 mm");
  EXPECT_LE(maxDiff(renderAgreeing(ballScene(0.01, dvec3(0.0)), "0.01 mm"), unit), 1e-4f);
  EXPECT_LE(maxDiff(renderAgreeing(ballScene(20.0, dvec3(0.0)), "20 mm"), unit), 1e-4f);
}

namespace {

// A ramp along one voxel axis on an anisotropic (and possibly rotated or mirrored) grid, alpha
// constant, shaded: the world gradient is the ramp's axis carried through the grid, so every
// sample has the same normal, colour and opacity, and the ground truth (which carries the
// gradient with the inverse transpose in double) is exact.
Scene shadedRamp(dvec3 spacing, int axis, const dmat4& worldFromObject, dvec3 viewDir) {
  glm::dvec4 c(0.0);
  c[axis] = 10.0;
  Scene s;
  s.sources.push_back(synth::makeSource("ramp", synth::makeLinearRamp({10, 10, 10}, spacing, c)));
  VObject o;
  o.id = "ramp";
  o.source = s.sources.back();
  o.transfer = synth::constantTransfer({0.8f, 0.7f, 0.4f}, 0.15f);
  o.worldFromObject = worldFromObject;
  s.objects.push_back(o);
  const double r = 0.6 * glm::length(dvec3(10.0) * spacing);
  s.camera = synth::perspectiveCamera(transformPoint(worldFromObject, dvec3(0.0)), 3.0 * r, viewDir, 40.0);
  s.render.width = 14;
  s.render.height = 12;
  s.render.stepMm = 0.25 * std::min({spacing.x, spacing.y, spacing.z});
  s.render.opacityUnitMm = 1.0;
  s.render.earlyTermination = 1.0f;
  s.render.exactBoundaries = true;
  return s;
}

}  // namespace

TEST(StressGeometry, AnisotropicSpacingOneToTen) {
  const dvec3 view = glm::normalize(dvec3(0.4, 1.0, -0.3));
  for (const auto& [spacing, axis] : {std::pair{dvec3(0.5, 0.5, 5.0), 2}, std::pair{dvec3(5.0, 0.5, 0.5), 0},
                                      std::pair{dvec3(0.5, 5.0, 0.5), 2}}) {
    for (const dmat4& m : {dmat4(1.0), rotation(glm::normalize(dvec3(1, 2, 3)), 35.0)}) {
      const Scene s = shadedRamp(spacing, axis, m, view);
      const std::string what = "spacing " + std::to_string(spacing.x) + " " + std::to_string(spacing.y) +
                               " " + std::to_string(spacing.z) + ", ramp along axis " + std::to_string(axis);
      const Image img = renderAgreeing(s, what);
      EXPECT_GT(test::maxAlpha(img), 0.2f) << what;
      EXPECT_LE(groundTruthError(s, img), 1e-4f) << what;
    }
  }
}

TEST(StressGeometry, MirroredTransformsGiveTheMirroredImage) {
  const dvec3 view = glm::normalize(dvec3(0.4, 1.0, -0.3));
  for (const dvec3& mirror : {dvec3(-1, 1, 1), dvec3(1, -1, 1), dvec3(1, 1, -1), dvec3(-1, -1, -1)}) {
    const Scene s = shadedRamp(dvec3(0.5, 0.5, 2.0), 2, rotation({0, 0, 1}, 20.0) * scaling(mirror), view);
    const std::string what = "mirror " + std::to_string(mirror.x) + " " + std::to_string(mirror.y) + " " +
                             std::to_string(mirror.z);
    const Image img = renderAgreeing(s, what);
    EXPECT_GT(test::maxAlpha(img), 0.3f) << what;
    EXPECT_LE(groundTruthError(s, img), 1e-4f) << what;
  }
  // A reflected grid direction in the source itself (negative spacing along x, as a DICOM row
  // direction may give) is the same object as the mirrored transform.
  Scene a =
      constantObject(identityVolume({9, 6, 5}, [](const dvec3& p) { return p.x < 3.0 ? 100.0 : 0.0; }), 0.3f);
  a.objects[0].transfer = synth::rampTransfer(0.0f, 100.0f, kRgb, 0.3f);
  a.objects[0].worldFromObject = scaling({-1, 1, 1});
  a.camera = orthographic({-4.0, 2.5, -10.0}, {0, 0, 1}, {0, 1, 0}, 12.0);
  a.render.width = a.render.height = 24;
  const Image mirrored = renderAgreeing(a, "mirrored object");
  Scene b = a;
  b.objects[0].worldFromObject = dmat4(1.0);
  b.camera.position.x = 4.0;  // the unmirrored object, seen from the mirrored position
  b.camera.target.x = 4.0;
  b.camera.up = {0, 1, 0};
  const Image plain = renderAgreeing(b, "plain object");
  // Image right is forward x up = -x for both cameras, so mirrored pixel x is plain pixel
  // width - 1 - x.
  float worst = 0.0f;
  for (int y = 0; y < a.render.height; ++y)
    for (int x = 0; x < a.render.width; ++x)
      for (int ch = 0; ch < 4; ++ch)
        worst = std::max(worst, std::abs(mirrored.at(x, y)[ch] - plain.at(a.render.width - 1 - x, y)[ch]));
  EXPECT_GT(test::maxAlpha(plain), 0.3f);
  EXPECT_LE(worst, 1e-4f);
}

TEST(StressGeometry, NearSingularTransformsGiveTheirSheetOrATypedError) {
  // Determinant +-1e-9: a squash of z (the slab becomes a sheet 7e-9 mm thick) and a shear that
  // makes two grid axes almost parallel. Both are still invertible (relative determinant above
  // 1e-12): the image is that of the sheet, transparent to 1e-4, as the ground truth says.
  const dmat4 shear = dmat4(dvec4(1, 0, 0, 0), dvec4(0, 1, 0, 0), dvec4(1, 1e-9, 1e-9, 0), dvec4(0, 0, 0, 1));
  for (const auto& [name, m] :
       {std::pair{"squash +1e-9", scaling({1, 1, 1e-9})}, std::pair{"squash -1e-9", scaling({-1, 1, 1e-9})},
        std::pair{"shear", shear}}) {
    Scene s = slabAlongZ(dvec3(1.0), 7, 0.5f);
    s.objects[0].worldFromObject = m;
    s.camera = synth::perspectiveCamera(dvec3(0.0), 40.0, glm::normalize(dvec3(0.2, 0.3, 1.0)), 40.0);
    s.render.exactBoundaries = false;
    EXPECT_LE(test::maxAlpha(renderAgreeing(s, name)), 1e-4f) << name;
    s.render.exactBoundaries = true;
    const Image img = renderAgreeing(s, std::string(name) + ", exact boundaries");
    EXPECT_LE(groundTruthError(s, img), 1e-4f) << name;
  }
  // Determinant 1e-9 by an isotropic scale of 1e-3 is a well-conditioned micrometre object: its
  // closed form.
  Scene tiny = slabAlongZ(dvec3(0.001), 7, 0.3f);
  tiny.render.stepMm = 0.001;
  expectClosedForm(renderAgreeing(tiny, "1 um voxels"), 0.3, 7.0, kRgb);
  // Below a relative determinant of 1e-12 (columns this close to parallel; a scale alone, however
  // small, is a regular grid) both renderers refuse the object by name.
  Scene singular = slabAlongZ(dvec3(1.0), 7, 0.5f);
  singular.objects[0].id = "flat";
  singular.objects[0].worldFromObject =
      dmat4(dvec4(1, 0, 0, 0), dvec4(0, 1, 0, 0), dvec4(1, 1e-13, 1e-13, 0), dvec4(0, 0, 0, 1));
  for (const std::string& name : rendererNames()) {
    try {
      makeRenderer(name)->render(singular);
      ADD_FAILURE() << name << ": no error for a singular transform";
    } catch (const GeometryError& e) {
      EXPECT_NE(std::string(e.what()).find("'flat'"), std::string::npos) << e.what();
    }
  }
}

namespace {

// Column data on the identity grid: 100 where i >= 8 and j >= 8, else 0, constant along z, over
// 24 x 24 x 20 voxels; bricks of 8 (and 4) put brick faces at x, y = 8 and 16 and brick corners
// at every (8 a, 8 b, 8 c).
double quadrant(int i, int j) {
  return i >= 8 && j >= 8 ? 100.0 : 0.0;
}

}  // namespace

TEST(StressGeometry, RaysAlongBrickFacesEdgesAndCornersAndGrazingAVolumeFace) {
  Scene s = constantObject(
      identityVolume({24, 24, 20}, [](const dvec3& p) { return quadrant(int(p.x), int(p.y)); }), 0.5f);
  s.objects[0].transfer = synth::rampTransfer(0.0f, 100.0f, kRgb, 0.5f);
  // 64 x 64 orthographic rays along +z, 0.5 mm apart, at x and y = -8 .. 23.5 exactly (the ray
  // generator's arithmetic is exact for these numbers): rays on the brick faces x or y = 8, 16, on
  // brick edges (both), through brick corners (at z = 8, 16), and on the volume's faces x or y =
  // -0.5 and 23.5, grazing them.
  s.render.width = s.render.height = 64;
  s.camera = orthographic({11.75, 7.75, -3.0}, {0, 0, 1}, {0, 1, 0}, 32.0);
  const RayGenerator rays(s.camera, 64, 64);
  ASSERT_EQ(rays.ray(0, 0).origin.x, 27.5);
  ASSERT_EQ(rays.ray(24, 0).origin.x, 15.5);
  ASSERT_EQ(rays.ray(0, 0).origin.y, 23.5);
  for (const bool exact : {true, false}) {
    s.render.exactBoundaries = exact;
    const Image img = renderAgreeing(s, exact ? "exact boundaries" : "plain", {4, 8, 16});
    // Each ray sees one value along its whole chord (20 voxels): the bilinear column value at
    // its (x, y), indices clamped at the edge.
    for (int y = 0; y < 64; ++y)
      for (int x = 0; x < 64; ++x) {
        const dvec3 o = rays.ray(x, y).origin;
        double expected = 0.0;
        if (o.x >= -0.5 && o.x <= 23.5 && o.y >= -0.5 && o.y <= 23.5) {
          const auto cl = [](int i) { return std::clamp(i, 0, 23); };
          const int i = int(std::floor(o.x)), j = int(std::floor(o.y));
          const double fx = o.x - i, fy = o.y - j;
          const double v0 =
              quadrant(cl(i), cl(j)) + (quadrant(cl(i + 1), cl(j)) - quadrant(cl(i), cl(j))) * fx;
          const double v1 =
              quadrant(cl(i), cl(j + 1)) + (quadrant(cl(i + 1), cl(j + 1)) - quadrant(cl(i), cl(j + 1))) * fx;
          const double alpha = 0.5 * (v0 + (v1 - v0) * fy) / 100.0;
          // The chord is 20 mm; without exact boundaries its samples at 0.5 mm: 40 of them (the
          // faces at z = -0.5 and 19.5 lie 2.5 and 22.5 mm from the camera plane: on the grid,
          // both samples taken).
          expected = 1.0 - std::pow(1.0 - alpha, exact ? 20.0 : 41.0 * 0.5);
        }
        ASSERT_NEAR(img.at(x, y).a, expected, 1e-4) << "ray at " << o.x << ", " << o.y;
      }
  }
  // A perspective eye on the volume's diagonal: the central rays pass through the brick corners
  // (8, 8, 8) and (16, 16, 16). The sharp quadrant edge makes the sampled image differ from the
  // ground truth by sampling error only (a skipped brick would remove a third of a chord).
  s.camera = synth::perspectiveCamera(dvec3(8.0), 40.0, glm::normalize(dvec3(1.0, 1.0, 1.0)), 20.0);
  s.render.width = s.render.height = 15;  // odd: the centre pixel's ray is the diagonal
  s.render.stepMm = 0.05;
  s.render.exactBoundaries = true;
  const Image img = renderAgreeing(s, "diagonal through brick corners", {4, 8});
  EXPECT_GT(test::maxAlpha(img), 0.5f);
  EXPECT_LE(groundTruthError(s, img), 0.02f);
}

TEST(StressGeometry, CameraInsideOnTheBoundaryOfAVolumeAndOnAClipPlane) {
  const float a = 0.3f;
  Scene s = constantObject(identityVolume({16, 16, 12}, [](const dvec3&) { return 100.0; }), a);
  // Inside: a wide perspective view in all directions from within; each ray's chord from t = 0.
  s.camera = synth::perspectiveCamera(dvec3(7.3, 6.1, 4.4), 1.0, glm::normalize(dvec3(0.3, 1.0, 0.4)), 100.0);
  s.render.width = 16;
  s.render.height = 12;
  Image img = renderAgreeing(s, "eye inside");
  EXPECT_GT(test::maxAlpha(img), 0.5f);
  EXPECT_LE(groundTruthError(s, img), 1e-4f);
  // On the box's face z = -0.5, looking in (orthographic and perspective) and looking out.
  s.render.width = s.render.height = 6;
  s.camera = orthographic({7.0, 7.0, -0.5}, {0, 0, 1}, {0, 1, 0}, 4.0);
  expectClosedForm(renderAgreeing(s, "plane on the face, looking in"), a, 12.0, kRgb);
  s.camera = synth::perspectiveCamera(dvec3(7.0, 7.0, -0.5) + dvec3(0, 0, 1), 1.0, {0, 0, 1}, 60.0);
  s.camera.up = {0, 1, 0};
  img = renderAgreeing(s, "eye on the face, looking in");
  EXPECT_LE(groundTruthError(s, img), 1e-4f);
  s.camera = orthographic({7.0, 7.0, -0.5}, {0, 0, -1}, {0, 1, 0}, 4.0);
  // Looking out the ray only touches the box at t = 0: nothing with exact boundaries (a chord of
  // length 0); without, its one sample on the closed box's face.
  expectClosedForm(renderAgreeing(s, "plane on the face, looking out"), a, 0.0, kRgb);
  s.render.exactBoundaries = false;
  expectClosedForm(renderAgreeing(s, "plane on the face, looking out, plain"), a, 0.5, kRgb, 1e-6);
  s.render.exactBoundaries = true;
  // On a clip plane z <= 5.25 (object space): looking -z the kept part lies ahead (5.25 + 0.5 mm
  // to the face), looking +z only the plane itself.
  s.objects[0].clipPlanes = {{dvec3(0, 0, 1), 5.25}};
  s.camera = orthographic({7.0, 7.0, 5.25}, {0, 0, -1}, {0, 1, 0}, 4.0);
  expectClosedForm(renderAgreeing(s, "on the clip plane, looking at the kept part"), a, 5.75, kRgb);
  s.camera = orthographic({7.0, 7.0, 5.25}, {0, 0, 1}, {0, 1, 0}, 4.0);
  expectClosedForm(renderAgreeing(s, "on the clip plane, looking at the clipped part"), a, 0.0, kRgb);
  // A perspective eye on the plane looking into the kept part: every ray starts on the plane.
  s.camera = Camera{};
  s.camera.position = dvec3(7.0, 7.0, 5.25);
  s.camera.target = s.camera.position + dvec3(0.1, -0.2, -1.0);
  s.camera.up = {0, 1, 0};
  s.camera.fovDegrees = 70.0;
  s.render.width = s.render.height = 9;
  img = renderAgreeing(s, "eye on the clip plane, perspective");
  EXPECT_LE(groundTruthError(s, img), 1e-4f);
}

TEST(StressGeometry, OneByOneImage) {
  for (const bool perspective : {false, true}) {
    Scene s = slabAlongZ(dvec3(1.3), 7, 0.4f);
    s.render.width = s.render.height = 1;
    if (perspective) {  // the one ray is the view direction, through the slab's thickness
      s.camera.projection = Camera::Projection::Perspective;
      s.camera.fovDegrees = 10.0;
    }
    expectClosedForm(renderAgreeing(s, perspective ? "perspective 1x1" : "orthographic 1x1"), 0.4, 7.0, kRgb);
  }
}

namespace {

// The process's resident memory now (Linux /proc/self/statm), bytes.
std::size_t residentBytes() {
  std::ifstream f("/proc/self/statm");
  std::size_t pages = 0, resident = 0;
  f >> pages >> resident;
  return resident * 4096u;
}

// Resets the peak resident memory to the current one (Linux 4.0+); false when not possible.
bool resetPeakResident() {
  std::ofstream f("/proc/self/clear_refs");
  f << "5";
  f.flush();
  return bool(f);
}

}  // namespace

TEST(StressGeometry, EightThousandSquaredImageWithBoundedMemory) {
  // 8192 x 8192 rays of 1 mm (orthographic), a 4 x 4 x 4 mm slab covering 4 x 4 pixels: the
  // image itself is 1 GiB of float RGBA; everything else a renderer holds must stay small
  // (tiles' scratch, not per-pixel state).
  Scene s = constantObject(identityVolume({4, 4, 4}, [](const dvec3&) { return 100.0; }), 0.4f);
  const int n = 8192;
  s.render.width = s.render.height = n;
  s.camera = orthographic({1.5, 1.5, -10.0}, {0, 0, 1}, {0, 1, 0}, double(n));
  const std::size_t imageBytes = std::size_t(n) * n * sizeof(glm::vec4);
  for (const std::string& name : rendererNames()) {
    SCOPED_TRACE(name);
    const bool reset = resetPeakResident();
    const std::size_t before = reset ? residentBytes() : peakResidentBytes();
    Image img = makeRenderer(name)->render(s);
    const std::size_t peak = peakResidentBytes();
    RecordProperty("peak_growth_mib_" + name, int((peak - std::min(peak, before)) >> 20));
    // The image, plus 1/8 of it for a sanitizer's shadow memory, plus 256 MiB for everything
    // else (libraries, thread stacks, the sanitizer's own state).
    EXPECT_LE(peak - std::min(peak, before), imageBytes + imageBytes / 8 + (std::size_t(256) << 20))
        << "peak resident grew by " << (peak - std::min(peak, before)) / 1048576 << " MiB";
    // Pixel centres at 0.5 + m mm from the view's edge: the slab's 4 x 4 pixels have the closed
    // form, every other pixel is exactly empty.
    const double alpha = 1.0 - std::pow(0.6, 4.0);
    std::size_t covered = 0, wrong = 0;
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) {
        const glm::vec4& p = img.at(x, y);
        if (p.a != 0.0f || p.r != 0.0f) {
          ++covered;
          wrong += !(std::abs(double(p.a) - alpha) <= 1e-4) || !std::isfinite(p.r);
        }
      }
    EXPECT_EQ(covered, 16u);
    EXPECT_EQ(wrong, 0u);
  }
}

TEST(StressGeometry, SameImageForEveryBrickSizeAndThreadCount) {
  Scene s = synth::manyObjects(3, VoxelType::Int16, 24, 20, 16);
  s.objects[1].clipPlanes.push_back({dvec3(0.3, 1.0, 0.0), 1.0});
  const Image ref = renderAgreeing(s, "reference");
  EXPECT_GT(test::maxAlpha(ref), 0.3f);
  for (int brick = 2; brick <= 256; brick *= 2)
    for (const test::KernelVariant& v : {test::kKernelVariants[0], test::kKernelVariants[2]}) {
      SCOPED_TRACE(std::string(v.name) + ", brick " + std::to_string(brick));
      SegmentedOptions o = v.options(brick, 8);
      o.leafSize = std::min(brick, 4);
      SegmentedRenderer seg(o);
      s.render.threads = 1;
      const Image one = seg.render(s);
      EXPECT_LE(maxDiff(one, ref), 1e-4f);
      for (const int threads : {2, 3, 4}) {
        s.render.threads = threads;
        EXPECT_TRUE(sameBits(seg.render(s), one)) << threads << " threads";
      }
    }
}
