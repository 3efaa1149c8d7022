#pragma once
// Affine helpers on GLM double matrices. Matrices are named aFromB and map column vectors:
// pA = aFromB * pB. World space is DICOM patient space (LPS, millimetres).
#include <glm/glm.hpp>

namespace vobj {

using dmat3 = glm::dmat3;
using dmat4 = glm::dmat4;
using dvec3 = glm::dvec3;
using dvec4 = glm::dvec4;

// Translate-rotate-scale-shear parts of an affine matrix M = T * R * diag(scale) * U, where R is a
// proper rotation (det +1), scale may have a negative z for reflections, and U is unit upper
// triangular (shear.x = U01, shear.y = U02, shear.z = U12). A gantry-tilted CT has a non-zero shear.
struct AffineParts {
  dvec3 translation{0.0};
  dmat3 rotation{1.0};
  dvec3 scale{1.0};
  dvec3 shear{0.0};
};

// a * b, named for readability at call sites: compose(worldFromObject, objectFromVoxel).
inline dmat4 compose(const dmat4& aFromB, const dmat4& bFromC) { return aFromB * bFromC; }

bool isFinite(const dmat4& m);
// Last row is (0, 0, 0, 1) within tol and every entry finite.
bool isAffine(const dmat4& m, double tol = 1e-12);
// Inverse of an affine matrix; throws GeometryError when m is non-finite, not affine, or its linear
// part is singular relative to its scale (condition estimate above 1e12). `what` names the matrix.
dmat4 invertAffine(const dmat4& m, const char* what = "matrix");

// Columns of unit length and pairwise orthogonal, within tol.
bool isOrthonormal(const dmat3& m, double tol = 1e-6);
bool isOrthonormal(const dvec3& a, const dvec3& b, double tol = 1e-6);

// Decomposition by Gram-Schmidt (QR) on the columns of the linear part. Throws GeometryError for a
// singular or non-finite matrix.
AffineParts decompose(const dmat4& m);
dmat4 recompose(const AffineParts& parts);

dmat4 translation(const dvec3& t);
dmat4 scaling(const dvec3& s);
// Rotation about `axis` (need not be unit length) by `degrees`, right-handed.
dmat4 rotation(const dvec3& axis, double degrees);

inline dvec3 transformPoint(const dmat4& m, const dvec3& p) { return dvec3(m * dvec4(p, 1.0)); }
inline dvec3 transformVector(const dmat4& m, const dvec3& v) { return dvec3(m * dvec4(v, 0.0)); }
// Inverse transpose of the linear part: carries gradients (normals) from B to A for aFromB.
dmat3 normalMatrix(const dmat4& aFromB);

// Lengths of the three columns of the linear part (voxel spacing for worldFromVoxel).
dvec3 columnLengths(const dmat4& m);

}  // namespace vobj
