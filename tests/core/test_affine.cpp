#include <gtest/gtest.h>

#include <cmath>

#include "vobj/core/affine.h"
#include "vobj/core/error.h"

using namespace vobj;

namespace {
void expectNear(const dmat4& a, const dmat4& b, double tol) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) EXPECT_NEAR(a[c][r], b[c][r], tol) << "entry col " << c << " row " << r;
}
void expectNear(const dvec3& a, const dvec3& b, double tol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}
}  // namespace

TEST(Affine, RotationAboutZMapsXToY) {
  const dmat4 r = rotation(dvec3(0, 0, 5), 90.0);
  expectNear(transformVector(r, dvec3(1, 0, 0)), dvec3(0, 1, 0), 1e-15);
  expectNear(transformVector(r, dvec3(0, 1, 0)), dvec3(-1, 0, 0), 1e-15);
}

TEST(Affine, InverseRoundTripsForGenericAffine) {
  const dmat4 m = translation({12.5, -3.0, 400.0}) * rotation({1, 2, 3}, 37.0) * scaling({0.7, 1.9, 3.1});
  const dmat4 inv = invertAffine(m);
  expectNear(m * inv, dmat4(1.0), 1e-13);
  expectNear(inv * m, dmat4(1.0), 1e-13);
  const dvec3 p(3.0, -7.0, 11.0);
  expectNear(transformPoint(inv, transformPoint(m, p)), p, 1e-12);
}

TEST(Affine, InverseRoundTripsFarFromOrigin) {
  // Patient coordinates of a table far from isocentre, plus a micrometre grid.
  const dmat4 m = translation({1e6, -2e6, 3e5}) * rotation({0, 1, 1}, 13.0) * scaling({1e-3, 1e-3, 2e-3});
  const dmat4 inv = invertAffine(m);
  const dvec3 ijk(511.0, 17.0, 99.0);
  expectNear(transformPoint(inv, transformPoint(m, ijk)), ijk, 1e-6);
}

TEST(Affine, SingularAndNonFiniteMatricesAreTypedErrors) {
  dmat4 flat = scaling({1.0, 1.0, 0.0});
  EXPECT_THROW(invertAffine(flat), GeometryError);
  dmat4 parallelColumns(1.0);
  parallelColumns[1] = dvec4(1.0, 1e-14, 0.0, 0.0);
  EXPECT_THROW(invertAffine(parallelColumns), GeometryError);
  dmat4 nan(1.0);
  nan[3][0] = std::nan("");
  EXPECT_THROW(invertAffine(nan), GeometryError);
  dmat4 projective(1.0);
  projective[0][3] = 0.5;
  EXPECT_THROW(invertAffine(projective), GeometryError);
  EXPECT_THROW(rotation({0, 0, 0}, 10.0), GeometryError);
}

TEST(Affine, DecomposesKnownTranslateRotateScaleShear) {
  AffineParts p;
  p.translation = {1.0, 2.0, 3.0};
  p.rotation = dmat3(rotation({0, 0, 1}, 90.0));
  p.scale = {2.0, 3.0, 4.0};
  p.shear = {0.5, -0.25, 0.125};
  const dmat4 m = recompose(p);
  // Hand-computed: linear = Rz90 * diag(2,3,4) * U(0.5,-0.25,0.125).
  // diag*U columns: (2,0,0), (1,3,0), (-0.5,0.375,4); Rz90 maps (x,y,z) -> (-y,x,z).
  expectNear(dvec3(m[0]), dvec3(0, 2, 0), 1e-14);
  expectNear(dvec3(m[1]), dvec3(-3, 1, 0), 1e-14);
  expectNear(dvec3(m[2]), dvec3(-0.375, -0.5, 4), 1e-14);
  const AffineParts d = decompose(m);
  expectNear(d.translation, p.translation, 1e-14);
  expectNear(d.scale, p.scale, 1e-13);
  expectNear(d.shear, p.shear, 1e-13);
  for (int c = 0; c < 3; ++c) expectNear(d.rotation[c], p.rotation[c], 1e-13);
  expectNear(recompose(d), m, 1e-13);
}

TEST(Affine, ReflectionKeepsRotationProperAndFlipsZScale) {
  const dmat4 m = scaling({1.0, 1.0, -2.0});
  const AffineParts d = decompose(m);
  EXPECT_NEAR(glm::determinant(d.rotation), 1.0, 1e-14);
  expectNear(d.scale, dvec3(1.0, 1.0, -2.0), 1e-14);
  expectNear(recompose(d), m, 1e-14);
}

TEST(Affine, GantryTiltIsAShear) {
  // CT tilted by 18.5 degrees: slice direction leans in y by sin(tilt) per unit of z-travel.
  const double tilt = glm::radians(18.5), dz = 5.0;
  dmat4 m(1.0);
  m[2] = dvec4(0.0, dz * std::tan(tilt), dz, 0.0);
  const AffineParts d = decompose(m);
  EXPECT_NEAR(d.shear.x, 0.0, 1e-15);
  EXPECT_NEAR(d.shear.y, 0.0, 1e-15);
  EXPECT_NEAR(d.shear.z, dz * std::tan(tilt), 1e-12);  // U12 = r12 / r11 with r11 = 1
  EXPECT_NEAR(d.scale.z, dz, 1e-12);
  EXPECT_FALSE(isOrthonormal(dmat3(m)));
}

TEST(Affine, OrthonormalityDetection) {
  EXPECT_TRUE(isOrthonormal(dmat3(rotation({1, 1, 0}, 33.0))));
  EXPECT_FALSE(isOrthonormal(dmat3(scaling({1.0, 1.0, 1.01}))));
  dmat3 skew(1.0);
  skew[1] = glm::normalize(dvec3(0.01, 1.0, 0.0));
  EXPECT_FALSE(isOrthonormal(skew));
  EXPECT_TRUE(isOrthonormal(dvec3(1, 0, 0), dvec3(0, 0, -1)));
  EXPECT_FALSE(isOrthonormal(dvec3(1, 0, 0), dvec3(0.1, 1, 0)));
  EXPECT_FALSE(isOrthonormal(dvec3(std::nan(""), 0, 0), dvec3(0, 1, 0)));
}

TEST(Affine, NormalMatrixKeepsGradientsPerpendicularUnderAnisotropicScale) {
  // A plane x + y = c in object space; its normal (1,1,0). Scale x by 4: the world normal must stay
  // perpendicular to world tangent vectors of the plane.
  const dmat4 m = scaling({4.0, 1.0, 1.0});
  const dvec3 tangentObj(1.0, -1.0, 0.0);
  const dvec3 tangentWorld = transformVector(m, tangentObj);
  const dvec3 normalWorld = normalMatrix(m) * dvec3(1.0, 1.0, 0.0);
  EXPECT_NEAR(glm::dot(tangentWorld, normalWorld), 0.0, 1e-14);
}
