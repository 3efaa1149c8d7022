#include "vobj/core/affine.h"

#include <cmath>
#include <glm/gtc/matrix_transform.hpp>

#include "vobj/core/error.h"

namespace vobj {

bool isFinite(const dmat4& m) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(m[c][r])) return false;
  return true;
}

bool isAffine(const dmat4& m, double tol) {
  if (!isFinite(m)) return false;
  return std::abs(m[0][3]) <= tol && std::abs(m[1][3]) <= tol && std::abs(m[2][3]) <= tol &&
         std::abs(m[3][3] - 1.0) <= tol;
}

dmat4 invertAffine(const dmat4& m, const char* what) {
  if (!isFinite(m)) throw GeometryError(std::string(what) + " has a non-finite entry");
  if (!isAffine(m, 1e-9)) throw GeometryError(std::string(what) + " is not affine (last row is not 0 0 0 1)");
  const dmat3 l(m);
  const dvec3 len = columnLengths(m);
  const double scale = len.x * len.y * len.z;
  const double det = glm::determinant(l);
  // Relative determinant: 1 for orthogonal columns, 0 for parallel ones. Scale-free on purpose so
  // that both micrometre and kilometre grids are accepted.
  if (!(scale > 0.0) || !std::isfinite(scale) || std::abs(det) / scale < 1e-12)
    throw GeometryError(std::string(what) + " is singular");
  const dmat3 li = glm::inverse(l);
  dmat4 r(li);
  r[3] = dvec4(-(li * dvec3(m[3])), 1.0);
  if (!isFinite(r)) throw GeometryError(std::string(what) + " has no finite inverse");
  return r;
}

bool isOrthonormal(const dvec3& a, const dvec3& b, double tol) {
  return std::abs(glm::length(a) - 1.0) <= tol && std::abs(glm::length(b) - 1.0) <= tol &&
         std::abs(glm::dot(a, b)) <= tol;
}

bool isOrthonormal(const dmat3& m, double tol) {
  for (int i = 0; i < 3; ++i) {
    if (!std::isfinite(m[i].x) || !std::isfinite(m[i].y) || !std::isfinite(m[i].z)) return false;
    if (std::abs(glm::length(m[i]) - 1.0) > tol) return false;
    for (int j = i + 1; j < 3; ++j)
      if (std::abs(glm::dot(m[i], m[j])) > tol) return false;
  }
  return true;
}

AffineParts decompose(const dmat4& m) {
  (void)invertAffine(m, "matrix to decompose");  // validates finiteness and regularity
  const dvec3 c0(m[0]), c1(m[1]), c2(m[2]);
  // Modified Gram-Schmidt: L = Q * R with R upper triangular and positive diagonal.
  dvec3 q0 = c0;
  const double r00 = glm::length(q0);
  q0 /= r00;
  const double r01 = glm::dot(q0, c1);
  dvec3 q1 = c1 - r01 * q0;
  const double r11 = glm::length(q1);
  q1 /= r11;
  const double r02 = glm::dot(q0, c2);
  dvec3 q2 = c2 - r02 * q0;
  const double r12 = glm::dot(q1, q2);
  q2 -= r12 * q1;
  double r22 = glm::length(q2);
  q2 /= r22;
  if (glm::dot(glm::cross(q0, q1), q2) < 0.0) {  // reflection: keep R proper, flip the z scale
    q2 = -q2;
    r22 = -r22;
  }
  AffineParts p;
  p.translation = dvec3(m[3]);
  p.rotation = dmat3(q0, q1, q2);
  p.scale = dvec3(r00, r11, r22);
  p.shear = dvec3(r01 / r00, r02 / r00, r12 / r11);
  return p;
}

dmat4 recompose(const AffineParts& p) {
  dmat3 u(1.0);
  u[1][0] = p.shear.x;  // column 1, row 0
  u[2][0] = p.shear.y;
  u[2][1] = p.shear.z;
  dmat3 s(0.0);
  s[0][0] = p.scale.x;
  s[1][1] = p.scale.y;
  s[2][2] = p.scale.z;
  dmat4 r(p.rotation * s * u);
  r[3] = dvec4(p.translation, 1.0);
  return r;
}

dmat4 translation(const dvec3& t) { return glm::translate(dmat4(1.0), t); }
dmat4 scaling(const dvec3& s) { return glm::scale(dmat4(1.0), s); }
dmat4 rotation(const dvec3& axis, double degrees) {
  const double len = glm::length(axis);
  if (!(len > 0.0) || !std::isfinite(len) || !std::isfinite(degrees))
    throw GeometryError("rotation axis must be finite and non-zero");
  return glm::rotate(dmat4(1.0), glm::radians(degrees), axis / len);
}

dmat3 normalMatrix(const dmat4& aFromB) { return glm::transpose(glm::inverse(dmat3(aFromB))); }

dvec3 columnLengths(const dmat4& m) {
  return dvec3(glm::length(dvec3(m[0])), glm::length(dvec3(m[1])), glm::length(dvec3(m[2])));
}

}  // namespace vobj
