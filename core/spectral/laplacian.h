// Discrete Laplace–Beltrami operator of a triangle mesh (SPEC §1): the cotangent stiffness
// matrix C and the lumped mass matrix M, for the generalized problem C φ = λ M φ.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <string>

#include "mesh/mesh.h"

namespace shape {

enum class MassType {
  kBarycentric,   // a third of each face's area to each of its corners (the default)
  kMixedVoronoi,  // Meyer et al. 2003: Voronoi areas, barycentric-like split at obtuse faces
};

// #V by #V symmetric stiffness: C_ij = -(cot α_ij + cot β_ij) / 2 for every edge ij (one
// cotangent on a boundary edge), C_ii = -Σ_j C_ij. With this sign C is positive
// semi-definite, C·1 = 0, and the eigenvalues of C φ = λ M φ are >= 0.
Eigen::SparseMatrix<double> cotanStiffness(const Mesh& mesh);

// Diagonal of the lumped mass matrix (#V); its sum is the mesh's total area.
Eigen::VectorXd lumpedMass(const Mesh& mesh, MassType type = MassType::kBarycentric);

// "barycentric", "voronoi".
MassType parseMassType(const std::string& name);
const char* massTypeName(MassType type);

}  // namespace shape
