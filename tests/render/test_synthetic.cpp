// Procedural volumes and scenes: known values, every voxel type, determinism.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <map>

#include "vobj/core/error.h"
#include "vobj/core/voxel_ranges.h"
#include "vobj/render/kernels/prepared_object.h"
#include "vobj/render/phantoms/synthetic.h"

using namespace vobj;
using namespace vobj::render;

namespace {
const VoxelType kTypes[] = {VoxelType::UInt8, VoxelType::Int16, VoxelType::UInt16, VoxelType::Float32};
}

TEST(Synthetic, CenteredGridPutsTheCentreVoxelAtTheOrigin) {
  const dmat4 w = synth::centeredWorldFromVoxel({5, 7, 9}, {1.0, 2.0, 0.5});
  const dvec3 c = transformPoint(w, {2.0, 3.0, 4.0});
  EXPECT_NEAR(glm::length(c), 0.0, 1e-12);
  EXPECT_NEAR(transformPoint(w, {3.0, 3.0, 4.0}).x, 1.0, 1e-12);
  EXPECT_NEAR(transformPoint(w, {2.0, 4.0, 4.0}).y, 2.0, 1e-12);
}

TEST(Synthetic, BallHasInsideAtCentreAndOutsideFarAwayInEveryType) {
  for (VoxelType t : kTypes) {
    const Volume v = synth::makeBall({33, 33, 33}, dvec3(1.0), 10.0, 200.0, 0.0, 2.0, t);
    EXPECT_EQ(v.type(), t);
    EXPECT_DOUBLE_EQ(v.value(16, 16, 16), 200.0) << toString(t);
    EXPECT_DOUBLE_EQ(v.value(0, 0, 0), 0.0) << toString(t);
    EXPECT_DOUBLE_EQ(v.value(16, 16, 16 + 10), 100.0) << toString(t);
  }
}

TEST(Synthetic, LinearRampIsExactlyLinearInIndices) {
  for (VoxelType t : kTypes) {
    const Volume v = synth::makeLinearRamp({8, 6, 4}, {0.7, 1.3, 2.0}, {3.0, 5.0, 7.0, 2.0}, t);
    for (int k = 0; k < 4; ++k)
      for (int j = 0; j < 6; ++j)
        for (int i = 0; i < 8; ++i) ASSERT_DOUBLE_EQ(v.value(i, j, k), 3.0 * i + 5.0 * j + 7.0 * k + 2.0);
  }
}

TEST(Synthetic, VolumesAreDeterministic) {
  const Volume a = synth::makeTorsoCt({32, 24, 28}, {10, 10, 10});
  const Volume b = synth::makeTorsoCt({32, 24, 28}, {10, 10, 10});
  ASSERT_EQ(a.byteSize(), b.byteSize());
  EXPECT_EQ(0, std::memcmp(a.rawBytes().data(), b.rawBytes().data(), a.byteSize()));
  const Volume c = synth::makeTorsoCt({32, 24, 28}, {10, 10, 10}, VoxelType::Int16, 2);
  EXPECT_NE(0, std::memcmp(a.rawBytes().data(), c.rawBytes().data(), a.byteSize()));
}

// The torso volumes are the torso phantom (torso_phantom.h) sampled on their grid: at every voxel
// the label volume holds the phantom's label and the CT its HU within the +-10 HU noise, so labels
// and values agree by construction with each other and with vobj-phantoms' DICOM studies.
TEST(Synthetic, TorsoVolumesSampleTheOnePhantom) {
  const glm::ivec3 dims{48, 32, 40};
  const dvec3 sp{8, 8, 8};
  const Volume ct = synth::makeTorsoCt(dims, sp);
  const Volume lab = synth::makeTorsoLabels(dims, sp);
  const Volume pet = synth::makeTorsoPet(dims, sp);
  EXPECT_EQ(ct.type(), VoxelType::Int16);
  EXPECT_EQ(lab.type(), VoxelType::UInt8);
  const synth::LeftVentricle ed = synth::LeftVentricle::atPhase(0.0), mid = synth::LeftVentricle::atPhase(0.3);
  int counts[8] = {};
  for (int k = 0; k < dims.z; ++k)
    for (int j = 0; j < dims.y; ++j)
      for (int i = 0; i < dims.x; ++i) {
        const dvec3 q = synth::torsoPhantomPoint(ct.worldPosition(dvec3(i, j, k)), dims, sp);
        const synth::Tissue t = synth::torsoTissue(q, &ed);
        const int l = int(lab.value(i, j, k));
        ASSERT_EQ(l, int(t.label)) << i << " " << j << " " << k;
        ++counts[l];
        const double hu = ct.value(i, j, k);
        if (l == synth::kTorsoAir)
          ASSERT_EQ(hu, -1000.0);
        else
          ASSERT_NEAR(hu, t.hu, 10.5);  // noise in [-10, 10], rounded to int16
        ASSERT_FLOAT_EQ(float(pet.value(i, j, k)), synth::torsoTissue(q, &mid).suv);
      }
  for (int l = 0; l < 8; ++l) EXPECT_GT(counts[l], 0) << synth::torsoLabelName(l);
  // The phantom's box fills the grid: its corners map to the grid's outer voxel faces.
  const dvec3 lo = synth::torsoPhantomPoint(-0.5 * dvec3(dims) * sp, dims, sp);
  const dvec3 hi = synth::torsoPhantomPoint(0.5 * dvec3(dims) * sp, dims, sp);
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(lo[a], synth::kTorsoLo[a], 1e-9);
    EXPECT_NEAR(hi[a], synth::kTorsoHi[a], 1e-9);
  }
}

// The lesion parameter of the PET scales every lesion of the phantom alike, nothing else.
TEST(Synthetic, TorsoPetLesionUptakeScales) {
  const glm::ivec3 dims{48, 32, 40};
  const dvec3 sp{8, 8, 8};
  const Volume a = synth::makeTorsoPet(dims, sp, VoxelType::Float32, 8.0);
  const Volume b = synth::makeTorsoPet(dims, sp, VoxelType::Float32, 16.0);
  std::size_t differing = 0;
  for (std::size_t i = 0; i < std::size_t(a.voxelCount()); ++i)
    if (a.storedValue(i) != b.storedValue(i)) {
      ++differing;
      EXPECT_EQ(b.storedValue(i), 2.0 * a.storedValue(i));  // a lesion voxel: twice the uptake
    }
  EXPECT_GT(differing, 0u);
  EXPECT_LT(differing, std::size_t(a.voxelCount()) / 100);  // only the lesions
}

TEST(Synthetic, CardiacCavityShrinksTowardsMidCycle) {
  const Volume a = synth::makeCardiacPhase(0, 10);
  const Volume b = synth::makeCardiacPhase(5, 10);
  double sa = 0.0, sb = 0.0;
  for (std::size_t i = 0; i < std::size_t(a.voxelCount()); ++i) {
    sa += a.storedValue(i) > 200.0;
    sb += b.storedValue(i) > 200.0;
  }
  EXPECT_GT(sa, sb * 1.3);  // radius -25 % -> volume about -58 %
  EXPECT_EQ(b.metadata.timeIndex, 5);
  EXPECT_THROW(synth::makeCardiacPhase(10, 10), ArgumentError);
}

// makeCardiacPhase fills the constant spans of each row and evaluates only the voxels near the
// cavity's and the wall's surfaces: every voxel must be what evaluating it gives, on grids where
// the wall is thick, thinner than its smooth edges, and where the cavity's edge reaches the centre,
// anisotropic and of odd sizes, in every type (uint8 clamps the 300 HU cavity).
TEST(Synthetic, CardiacSpansEqualEvaluatingEveryVoxel) {
  struct Grid {
    glm::ivec3 dims;
    dvec3 spacing;
  };
  const Grid grids[] = {{{64, 64, 64}, {1.5, 1.5, 1.5}},
                        {{37, 29, 23}, {0.7, 1.1, 0.9}},
                        {{12, 12, 12}, {3.0, 3.0, 3.0}},
                        {{6, 7, 6}, {4.0, 4.0, 4.0}},
                        {{1, 9, 9}, {1.0, 1.0, 1.0}}};
  for (const Grid& g : grids)
    for (const VoxelType type : {VoxelType::Int16, VoxelType::UInt8, VoxelType::Float32})
      for (int phase = 0; phase < 8; phase += 3) {
        SCOPED_TRACE(testing::Message() << g.dims.x << "x" << g.dims.y << "x" << g.dims.z << " "
                                        << toString(type) << " phase " << phase);
        const Volume spans = synth::makeCardiacPhase(phase, 8, g.dims, g.spacing, type);
        const Volume each = synth::makeVolume(g.dims, g.spacing, type, [&](const dvec3& p) {
          return synth::cardiacPhaseValue(p, phase, 8, g.dims, g.spacing);
        });
        std::size_t differing = 0;
        for (std::size_t i = 0; i < std::size_t(each.voxelCount()); ++i)
          differing += spans.storedValue(i) != each.storedValue(i);
        EXPECT_EQ(differing, 0u);
        ASSERT_NE(spans.ranges(), nullptr);
        EXPECT_EQ(spans.ranges()->lo(), each.ranges()->lo());
        EXPECT_EQ(spans.ranges()->hi(), each.ranges()->hi());
      }
  // The large grid has all three plateaus and the shells between them, so the spans are used.
  const Volume v = synth::makeCardiacPhase(0, 8, {64, 64, 64}, {1.5, 1.5, 1.5});
  std::map<double, std::size_t> count;
  for (std::size_t i = 0; i < std::size_t(v.voxelCount()); ++i) ++count[v.storedValue(i)];
  EXPECT_GT(count[300.0], 1000u);
  EXPECT_GT(count[100.0], 1000u);
  EXPECT_GT(count[40.0], 1000u);
  EXPECT_GT(count.size(), 20u);  // values between the plateaus
}

TEST(Synthetic, PhantomByNameValidatesParameters) {
  synth::PhantomSpec s;
  s.generator = "ball";
  s.dims = glm::ivec3(16);
  s.params["radius_mm"] = 4.0;
  s.type = VoxelType::UInt16;
  const Volume v = synth::makePhantom(s);
  EXPECT_EQ(v.type(), VoxelType::UInt16);
  EXPECT_EQ(v.dims(), glm::ivec3(16));
  s.params["radius"] = 4.0;
  EXPECT_THROW(synth::makePhantom(s), ArgumentError);
  s.params.clear();
  s.generator = "nope";
  EXPECT_THROW(synth::makePhantom(s), ArgumentError);
  for (const auto& g : synth::phantomGenerators()) {
    synth::PhantomSpec p;
    p.generator = g;
    p.dims = glm::ivec3(12, 10, 8);
    EXPECT_NO_THROW(synth::makePhantom(p)) << g;
  }
}

TEST(Synthetic, ScenesPrepareAndFrameTheirObjects) {
  for (VoxelType t : kTypes) {
    std::vector<Scene> scenes;
    scenes.push_back(synth::singleObjectScene(t, 24, 16, 16));
    scenes.push_back(synth::overlappingPair(0.5, t, 24, 16, 16));
    scenes.push_back(synth::manyObjects(5, t, 16, 16, 16));
    for (const Scene& s : scenes) {
      const auto prepared = prepareObjects(s);
      ASSERT_EQ(prepared.size(), s.objects.size());
      const RayGenerator rg(s.camera, s.render.width, s.render.height);
      // The centre ray hits at least one object.
      bool hit = false;
      for (const auto& p : prepared) hit = hit || !intersect(p, rg.ray(8, 8), s.render.stepMm).empty();
      EXPECT_TRUE(hit);
    }
  }
  const Scene pair = synth::overlappingPair(0.25);
  EXPECT_NE(pair.objects[0].source, pair.objects[1].source);
  const Scene torso = synth::torsoScene({24, 16, 20}, {16, 16, 16});
  EXPECT_EQ(prepareObjects(torso).front().regions.size(), 7u);
}
