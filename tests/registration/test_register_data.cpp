// Registration of real studies (../shared/data) and the generated phantoms (sample_data/out): a
// known rigid change of one volume's geometry, recovered within a target registration error over
// the body. Skipped with a message where the data is absent.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

#include "test_data.h"
#include "vobj/io/load.h"
#include "vobj/registration/evaluation.h"
#include "vobj/registration/register.h"

using namespace vobj;
using namespace vobj::registration;

namespace {

// Loaded once for the suite: the CT load alone takes about a second.
struct Acrin {
  std::unique_ptr<Volume> ct, pet;
};
Acrin& acrin() {
  static Acrin a = [] {
    Acrin r;
    const auto dir = vobj::test::sharedData("acrin-nsclc-fdg-pet");
    if (std::filesystem::exists(dir / "CT") && std::filesystem::exists(dir / "PET_AC")) {
      r.ct = std::make_unique<Volume>(io::loadOne(dir / "CT"));
      r.pet = std::make_unique<Volume>(io::loadOne(dir / "PET_AC"));
    }
    return r;
  }();
  return a;
}

dvec3 centreOf(const Volume& v) { return v.worldPosition(0.5 * dvec3(v.dims() - glm::ivec3(1))); }

void report(const char* what, const RegistrationResult& r, const Tre& tre) {
  std::printf("%s: TRE rms %.3f mm, max %.3f mm over %zu body points; init %s; %.2f s; iterations", what, tre.rms,
              tre.max, tre.points, toString(r.init.method), r.seconds);
  for (const auto& l : r.levels) std::printf(" %d", l.iterations);
  std::printf("\n");
}

}  // namespace

TEST(RegisterAcrin, CtAgainstItselfMovedRigidlyWithinHalfAMillimetre) {
  VOBJ_REQUIRE_DIR(vobj::test::sharedData("acrin-nsclc-fdg-pet/CT"));
  const Volume& ct = *acrin().ct;
  // 10 degrees about an oblique axis and 20 mm: the largest motion the issue asks for.
  const dmat4 motion = rigidMotion({0.3, 0.2, 1.0}, 10.0, centreOf(ct), {12.0, -10.0, 12.5});
  const Volume moved = withMovedGeometry(ct, motion);
  RegistrationParams p;
  p.metric = Metric::MeanSquares;  // same scanner, same values
  p.levels = {{4, 2.0}, {2, 1.0}};
  p.fixedMask.enabled = true;
  const RegistrationResult r = registerVolumes(ct, moved, p);
  const auto tre = targetRegistrationError(moved, -500.0, r.fixedFromMoving, glm::inverse(motion));
  report("ACRIN CT vs moved CT", r, tre);
  EXPECT_EQ(r.init.method, Init::Moments);
  EXPECT_LT(tre.rms, 0.5) << "max " << tre.max;
  EXPECT_FALSE(r.suspect);
}

TEST(RegisterAcrin, PetAgainstCtAfterARigidChangeOfItsGeometryWithinTwoMillimetres) {
  VOBJ_REQUIRE_DIR(vobj::test::sharedData("acrin-nsclc-fdg-pet/PET_AC"));
  const Volume& ct = *acrin().ct;
  const Volume& pet = *acrin().pet;
  ASSERT_EQ(ct.metadata.frameOfReferenceUid, pet.metadata.frameOfReferenceUid) << "the scanner aligned them";
  // Rewrite the PET's position and orientation (new Frame of Reference): the truth is the inverse.
  const dmat4 motion = rigidMotion({-0.4, 1.0, 0.3}, 7.0, centreOf(pet), {-15.0, 8.0, 10.0});
  const Volume moved = withMovedGeometry(pet, motion);
  RegistrationParams p;  // Mattes MI, new samples every iteration
  p.levels = {{8, 4.0}, {4, 2.0}, {1, 0.0}};
  const RegistrationResult r = registerVolumes(ct, moved, p);
  const auto tre = targetRegistrationError(moved, bodyThreshold(moved), r.fixedFromMoving, glm::inverse(motion));
  report("ACRIN PET vs CT", r, tre);
  EXPECT_LE(tre.rms, 2.0) << "max " << tre.max << " (PET voxels are 4.7 mm)";
}

TEST(RegisterPhantoms, PetPhantomAgainstCtPhantom) {
  const auto dir = vobj::test::sampleData("phantoms");
  VOBJ_REQUIRE_DIR(dir / "ct");
  VOBJ_REQUIRE_DIR(dir / "pet");
  const Volume ct = io::loadOne(dir / "ct");
  const Volume pet = io::loadOne(dir / "pet");
  const dmat4 motion = rigidMotion({0.0, 0.3, 1.0}, -6.0, centreOf(pet), {10.0, 12.0, -8.0});
  const Volume moved = withMovedGeometry(pet, motion);
  RegistrationParams p;
  p.levels = {{8, 4.0}, {4, 2.0}, {2, 0.0}};
  p.fixedMask.enabled = true;
  const RegistrationResult r = registerVolumes(ct, moved, p);
  const auto tre = targetRegistrationError(moved, bodyThreshold(moved), r.fixedFromMoving, glm::inverse(motion));
  report("phantom PET vs CT", r, tre);
  // 4 mm PET voxels with partial volume and 10 % noise: within half a voxel.
  EXPECT_LE(tre.rms, 2.0) << "max " << tre.max;
}
