// Registration on synthetic volumes: known transforms recovered, every bad input a typed error.
#include <gtest/gtest.h>

#include <atomic>
#include <cmath>

#include "vobj/core/error.h"
#include "vobj/registration/evaluation.h"
#include "vobj/registration/register.h"

using namespace vobj;
using namespace vobj::registration;
using Reason = RegistrationError::Reason;

namespace {

double smoothStep(double signedDistanceMm) { return 1.0 / (1.0 + std::exp(signedDistanceMm / 1.5)); }

// A body without symmetries: an ellipsoid trunk (100) holding two spheres (220, 30) and a rod
// (320) along an oblique axis, soft edges, in air (0). 72 x 64 x 56 voxels of 3 x 3 x 3.5 mm
// centred near the origin, so rotations of a few degrees keep it inside the grid.
const dmat4 kGrid = translation({-106.5, -94.5, -96.25}) * scaling({3.0, 3.0, 3.5});

Volume body(double (*remap)(double) = nullptr, const dmat4& worldFromVoxel = kGrid) {
  const glm::ivec3 n{72, 64, 56};
  Volume v(n, VoxelType::Float32, worldFromVoxel);
  auto s = v.voxels<float>();
  for (int k = 0; k < n.z; ++k)
    for (int j = 0; j < n.y; ++j)
      for (int i = 0; i < n.x; ++i) {
        const dvec3 p = v.worldPosition({i, j, k});
        const dvec3 e = p / dvec3(75.0, 55.0, 80.0);
        double val = 100.0 * smoothStep((glm::length(e) - 1.0) * 55.0);
        val += 120.0 * smoothStep(glm::length(p - dvec3(30, 12, 25)) - 16.0);
        val -= 70.0 * smoothStep(glm::length(p - dvec3(-28, -18, -30)) - 11.0);
        const dvec3 axis = glm::normalize(dvec3(0.3, 1.0, 0.4)), q = p - dvec3(-30, 0, 35);
        const double radial = glm::length(q - glm::dot(q, axis) * axis);
        if (std::abs(glm::dot(q, axis)) < 40.0) val += 220.0 * smoothStep(radial - 7.0);
        s[v.index(i, j, k)] = float(remap ? remap(val) : val);
      }
  v.metadata.frameOfReferenceUid = "1.2.826.0.1.3680043.10.9999.0";
  return v;
}

// Another modality: values reordered non-monotonically (air bright, the rod dark).
double otherModality(double v) { return 400.0 - 0.004 * (v - 150.0) * (v - 150.0) + 0.3 * v; }

RegistrationParams fast(Metric metric) {
  RegistrationParams p;
  p.metric = metric;
  p.levels = {{4, 4.0}, {2, 2.0}, {1, 0.0}};
  p.samples = 2000;
  p.threads = 2;
  return p;
}

}  // namespace

TEST(Register, RecoversARigidMotionOfTheSameModality) {
  const Volume fixed = body();
  const dmat4 motion = rigidMotion({0.2, 0.5, 1.0}, 9.0, {10, -5, 0}, {14.0, -9.0, 11.0});
  const Volume moving = withMovedGeometry(fixed, motion);
  for (Metric m : {Metric::MeanSquares, Metric::Correlation}) {
    const RegistrationResult r = registerVolumes(fixed, moving, fast(m));
    EXPECT_TRUE(r.optimised);
    EXPECT_EQ(r.init.method, Init::Moments) << "different Frames of Reference: centres of mass";
    const auto tre = targetRegistrationError(moving, 50.0, r.fixedFromMoving, glm::inverse(motion));
    // The voxels are identical, only the geometry moved: the optimum is exact; 0.3 mm is a tenth
    // of a voxel.
    EXPECT_LT(tre.rms, 0.3) << toString(m) << " max " << tre.max;
    EXPECT_FALSE(r.suspect);
    ASSERT_EQ(r.levels.size(), 3u);
    for (const auto& l : r.levels) EXPECT_GT(l.iterations, 0);
  }
}

TEST(Register, RecoversARigidMotionAcrossModalitiesWithMutualInformation) {
  const Volume fixed = body();
  const Volume other = body(otherModality);
  const dmat4 motion = rigidMotion({1.0, -0.3, 0.2}, -8.0, {0, 0, 0}, {-12.0, 6.0, 15.0});
  const Volume moving = withMovedGeometry(other, motion);
  RegistrationParams p = fast(Metric::MattesMI);
  p.fixedMask.enabled = true;
  p.fixedMask.threshold = 20.0;
  const RegistrationResult r = registerVolumes(fixed, moving, p);
  // The moving body is darker than its air here, so its centre of mass is not the body's; the
  // geometric centres would be. Whatever the start, MI must end on the truth.
  const auto tre = targetRegistrationError(fixed, 50.0, r.fixedFromMoving, glm::inverse(motion));
  EXPECT_LT(tre.rms, 0.6) << "max " << tre.max << ", init " << toString(r.init.method);
}

TEST(Register, RecoversAnAffineChangeOfGeometry) {
  const Volume fixed = body();
  // 6 % scaling along one axis, a shear and a rotation: beyond any rigid transform.
  const dmat4 motion = translation({8, -6, 4}) * rotation({0, 0, 1}, 5.0) *
                       dmat4(dvec4(1.06, 0.0, 0.0, 0.0), dvec4(0.04, 0.97, 0.0, 0.0), dvec4(0.0, 0.0, 1.02, 0.0),
                             dvec4(0.0, 0.0, 0.0, 1.0));
  const Volume moving = withMovedGeometry(fixed, motion);
  RegistrationParams p = fast(Metric::MeanSquares);
  p.mode = Mode::Affine;
  p.maxIterations = 300;
  const RegistrationResult r = registerVolumes(fixed, moving, p);
  const auto tre = targetRegistrationError(moving, 50.0, r.fixedFromMoving, glm::inverse(motion));
  EXPECT_LT(tre.rms, 0.5) << "max " << tre.max;
  EXPECT_EQ(r.itkTransformType, "AffineTransform_double_3_3");
  EXPECT_EQ(r.itkParameters.size(), 12u);
}

TEST(Register, ObliqueAndShearedGridsKeepTheirGeometry) {
  // The same body sampled on a grid rotated 30 degrees about two axes (an oblique acquisition) and
  // on a sheared one (gantry tilt 15 degrees): both already sit on the axis-aligned volume, so the
  // registration must stay at the identity. A direction or shear lost on the way to ITK would not.
  const Volume fixed = body();
  const dvec3 c = fixed.worldPosition(dvec3(35.5, 31.5, 27.5));
  const dmat4 oblique = translation(c) * rotation({1, 1, 0}, 30.0) * translation(-c) * kGrid;
  dmat4 tilt(1.0);
  tilt[2][1] = std::tan(15.0 * M_PI / 180.0);  // z steps move along y
  const dmat4 sheared = translation(c) * tilt * translation(-c) * kGrid;
  RegistrationParams p = fast(Metric::MeanSquares);
  p.init = Init::Frame;
  for (const dmat4& grid : {oblique, sheared}) {
    Volume moving = body(nullptr, grid);
    moving.metadata.frameOfReferenceUid = "1.2.826.0.1.3680043.10.9999.2";
    const RegistrationResult r = registerVolumes(fixed, moving, p);
    // Resampled rather than moved data: the optimum sits within a fraction of a voxel.
    const auto tre = targetRegistrationError(moving, 50.0, r.fixedFromMoving, dmat4(1.0));
    EXPECT_LT(tre.rms, 0.35) << "max " << tre.max;
  }
}

TEST(Register, OneFrameOfReferenceIsTheIdentityUnlessRefinementIsAsked) {
  const Volume fixed = body();
  Volume moving = withMovedGeometry(fixed, translation({3, 0, 0}), fixed.metadata.frameOfReferenceUid);
  RegistrationParams p = fast(Metric::MeanSquares);
  RegistrationResult r = registerVolumes(fixed, moving, p);
  EXPECT_FALSE(r.optimised);
  EXPECT_EQ(r.init.method, Init::Frame);
  EXPECT_EQ(r.fixedFromMoving, dmat4(1.0));
  p.refineSameFrame = true;
  r = registerVolumes(fixed, moving, p);
  EXPECT_TRUE(r.optimised);
  EXPECT_NEAR(r.fixedFromMoving[3][0], -3.0, 0.3) << "the 3 mm offset is found";
}

TEST(Register, ReportsProgressPerLevelAndCancels) {
  const Volume fixed = body();
  // A rotation: centres of mass alone do not solve it, so every level iterates.
  const Volume moving = withMovedGeometry(fixed, rigidMotion({0, 0, 1}, 6.0, {0, 0, 0}, {5, 0, 0}));
  RegistrationParams p = fast(Metric::MeanSquares);
  int calls = 0, maxLevel = -1;
  p.progress = [&](const Progress& pr) {
    ++calls;
    maxLevel = std::max(maxLevel, pr.level);
    EXPECT_EQ(pr.levelCount, 3);
    EXPECT_TRUE(std::isfinite(pr.metric));
    return true;
  };
  registerVolumes(fixed, moving, p);
  EXPECT_GT(calls, 3);
  EXPECT_EQ(maxLevel, 2);

  p.progress = [](const Progress& pr) { return pr.iteration < 2; };
  try {
    registerVolumes(fixed, moving, p);
    FAIL() << "a progress callback returning false cancels";
  } catch (const RegistrationError& e) {
    EXPECT_EQ(e.reason(), Reason::Cancelled);
    EXPECT_EQ(e.level(), 0);
  }
  std::atomic<bool> cancel{true};
  p.progress = nullptr;
  p.cancel = &cancel;
  try {
    registerVolumes(fixed, moving, p);
    FAIL() << "a set cancel flag cancels";
  } catch (const RegistrationError& e) {
    EXPECT_EQ(e.reason(), Reason::Cancelled);
  }
}

namespace {
Reason reasonOf(const Volume& fixed, const Volume& moving, const RegistrationParams& p, std::string* what = nullptr) {
  try {
    registerVolumes(fixed, moving, p);
  } catch (const RegistrationError& e) {
    if (what) *what = e.what();
    return e.reason();
  }
  ADD_FAILURE() << "no RegistrationError";
  return Reason::Cancelled;
}
}  // namespace

TEST(RegisterBadInput, VolumesThatDoNotOverlapAfterInitialisation) {
  const Volume fixed = body();
  const Volume moving = withMovedGeometry(fixed, translation({0, 0, 5000}));
  RegistrationParams p = fast(Metric::MattesMI);
  p.init = Init::Frame;  // taken at its word: 5 m apart
  std::string what;
  EXPECT_EQ(reasonOf(fixed, moving, p, &what), Reason::NoOverlap);
  EXPECT_NE(what.find("frame initialisation"), std::string::npos) << what;
}

TEST(RegisterBadInput, AConstantImage) {
  const Volume fixed = body();
  Volume flat({40, 40, 40}, VoxelType::Float32, translation({-60, -60, -60}) * scaling({3, 3, 3}));
  for (float& x : flat.voxels<float>()) x = 17.0f;
  flat.metadata.sourcePath = "/data/flat";
  std::string what;
  EXPECT_EQ(reasonOf(fixed, flat, fast(Metric::MattesMI), &what), Reason::ConstantImage);
  EXPECT_NE(what.find("/data/flat"), std::string::npos) << "the error names the volume: " << what;
  EXPECT_EQ(reasonOf(flat, fixed, fast(Metric::MattesMI)), Reason::ConstantImage);
}

TEST(RegisterBadInput, AMaskThatLeavesTooFewSamples) {
  const Volume fixed = body();
  const Volume moving = withMovedGeometry(fixed, translation({4, 0, 0}));
  RegistrationParams p = fast(Metric::MattesMI);
  p.fixedMask.enabled = true;
  p.fixedMask.threshold = 425.0;  // only the rod's core, a few voxels
  std::string what;
  EXPECT_EQ(reasonOf(fixed, moving, p, &what), Reason::TooFewSamples);
  EXPECT_NE(what.find("fixed mask"), std::string::npos) << what;
  p.fixedMask = {};
  p.movingMask.enabled = true;
  p.movingMask.threshold = 1e6;  // empty
  EXPECT_EQ(reasonOf(fixed, moving, p), Reason::TooFewSamples);
}

TEST(RegisterBadInput, AMetricThatDiverges) {
  const Volume fixed = body();
  const Volume moving = withMovedGeometry(fixed, rigidMotion({0, 1, 0}, 6.0, {0, 0, 0}, {4, 0, 0}));
  RegistrationParams p = fast(Metric::MeanSquares);
  p.maxStepMm = 3000.0;  // the first step throws the moving volume out of the fixed one
  try {
    registerVolumes(fixed, moving, p);
    FAIL() << "diverging optimisation returned a transform";
  } catch (const RegistrationError& e) {
    EXPECT_EQ(e.reason(), Reason::Diverged) << e.what();
    EXPECT_EQ(e.level(), 0);
    EXPECT_TRUE(std::isfinite(e.lastMetric())) << "the last metric value before it left: " << e.what();
    EXPECT_NE(std::string(e.what()).find("level 1"), std::string::npos) << e.what();
  }
}

TEST(RegisterBadInput, AResultWorseThanTheStartIsRefused) {
  // Starting 2 degrees and 1 mm off, one 25 mm step can only make things worse, and one
  // iteration leaves no room to come back: refused instead of returned.
  const Volume fixed = body();
  Volume moving = withMovedGeometry(fixed, rigidMotion({1, 0, 0}, 2.0, {0, 0, 0}, {1, 0, 0}));
  RegistrationParams p = fast(Metric::MeanSquares);
  p.init = Init::Frame;
  p.levels = {{1, 0.0}};
  p.maxIterations = 1;
  p.maxStepMm = 25.0;
  std::string what;
  EXPECT_EQ(reasonOf(fixed, moving, p, &what), Reason::NotImproved);
  EXPECT_NE(what.find("worse than at the initialisation"), std::string::npos) << what;
}

TEST(RegisterBadInput, BadParametersAreArgumentErrors) {
  const Volume fixed = body();
  RegistrationParams p = fast(Metric::MattesMI);
  p.samples = 10;
  EXPECT_THROW(registerVolumes(fixed, fixed, p), ArgumentError);
  p = fast(Metric::MattesMI);
  p.levels = {};
  EXPECT_THROW(registerVolumes(fixed, fixed, p), ArgumentError);
  EXPECT_THROW(defaultLevels(0), ArgumentError);
}

TEST(Register, AResultThatMovesTheVolumeFurtherThanItsExtentIsSuspect) {
  // 20 x 10 x 5 voxels of 2 mm: corners 38 x 18 x 8 mm apart, a diagonal of 42.8 mm.
  const Volume moving({20, 10, 5}, VoxelType::Float32, translation({-50, 30, 10}) * scaling({2.0, 2.0, 2.0}));
  const double diagonal = std::sqrt(38.0 * 38.0 + 18.0 * 18.0 + 8.0 * 8.0);
  const dvec3 centre = moving.worldPosition(dvec3(9.5, 4.5, 2.0));
  RegistrationResult r;
  r.init.fixedFromMoving = translation({5, -7, 3});  // judged from where the initialisation put it
  struct Case {
    dmat4 motion;
    double displacement;  // of the farthest corner, by hand
  };
  for (const Case& c : {Case{translation({0, 0, 42.0}), 42.0}, Case{translation({0, 0, 43.5}), 43.5},
                        // a half turn about the centre sends each corner to the opposite one
                        Case{translation(centre) * rotation({0, 0, 1}, 180.0) * translation(-centre), std::sqrt(38.0 * 38.0 + 18.0 * 18.0)},
                        // a quarter turn about a point 100 mm away moves everything by about 141 mm
                        Case{translation(centre + dvec3(100, 0, 0)) * rotation({0, 0, 1}, 90.0) *
                                 translation(-(centre + dvec3(100, 0, 0))),
                             -1.0}}) {
    r.fixedFromMoving = r.init.fixedFromMoving * c.motion;
    r.suspect = false;
    r.warnings.clear();
    flagSuspect(moving, r);
    double expected = c.displacement;
    if (expected < 0.0) {  // by hand: the farthest corner from the rotation point
      expected = 0.0;
      for (int k = 0; k < 8; ++k) {
        const dvec3 q = moving.worldPosition(dvec3(k & 1 ? 19 : 0, k & 2 ? 9 : 0, k & 4 ? 4 : 0));
        const dvec3 d = q - (centre + dvec3(100, 0, 0));
        expected = std::max(expected, std::sqrt(2.0) * std::hypot(d.x, d.y));
      }
    }
    EXPECT_NEAR(r.maxDisplacementMm, expected, 1e-6);
    const bool further = expected > diagonal;
    EXPECT_EQ(r.suspect, further) << expected << " mm against a diagonal of " << diagonal << " mm";
    ASSERT_EQ(r.warnings.size(), further ? 1u : 0u);
    if (further) {
      EXPECT_NE(r.warnings[0].find("suspect result"), std::string::npos) << r.warnings[0];
    }
  }
}
