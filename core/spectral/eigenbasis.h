// The Laplace–Beltrami eigenbasis of a mesh: the smallest k solutions of C φ = λ M φ
// (SPEC §1), with the checks that make a result trustworthy.
#pragma once

#include <Eigen/Core>
#include <string>

#include "mesh/mesh.h"
#include "spectral/laplacian.h"
#include "util/cancel.h"

namespace shape {

enum class EigenSolver {
  kBlockLanczos,  // our shift-invert block Lanczos with an inertia check (block_lanczos.h)
  kSpectra,       // Spectra's shift-invert Lanczos over the same factorization (cross-check)
};

struct EigenOptions {
  int k = 150;  // eigenpairs wanted (paper 150, authors' code 200); capped at n-1
  MassType mass = MassType::kBarycentric;  // lumped mass variant
  double shift = -0.01;  // shift-invert σ, for a unit-area mesh (scaled by 1/area)
  EigenSolver solver = EigenSolver::kBlockLanczos;
  int block_size = 6;         // block Lanczos block size (largest safe multiplicity)
  int slices = 2;             // block Lanczos: >= 2 = that many slices of the spectrum
                              // (verified by inertia counts); 1 = one solve
  int concurrent_slices = 2;  // slices solved at once, one thread each (1 = one after the
                              // other, each on every core); the numbers do not depend on it
  int ncv = 0;                // Spectra's Krylov subspace size; 0 = max(2k+1, k+40)
  int max_restarts = 1000;    // Spectra's restarts before giving up
  double tolerance = 1e-10;   // Spectra: relative Ritz-value tolerance; block Lanczos:
                              // 10 x this bounds ‖Ty - θy‖ / θ
  int dense_below = 800;      // meshes with fewer vertices use a dense solver (exact, faster)
  double max_relative_residual = 1e-6;  // a larger residual is reported as a failure
  bool profile = false;                 // block Lanczos: print each stage's time to stderr
};

// Result of one solve. Conventions: eigenvalues ascending, λ_1 ≈ 0 with a constant φ_1 on a
// closed connected mesh (the constant pair is KEPT; callers that skip it say so);
// eigenvectors M-orthonormal (ΦᵀMΦ = I), the sign of each is arbitrary.
struct Eigenbasis {
  Eigen::VectorXd values;        // k eigenvalues, ascending
  Eigen::MatrixXd vectors;       // #V by k, column l is φ_l
  Eigen::VectorXd mass;          // #V lumped mass diagonal the basis is orthonormal in
  double max_residual = 0;       // max_l ‖Cφ_l - λ_l Mφ_l‖₂ (absolute, unit-area scale)
  double relative_residual = 0;  // max_l ‖Cφ_l - λ_l Mφ_l‖₂ / (‖C‖₁ ‖φ_l‖₂)
  double orthonormality_error = 0;  // max |ΦᵀMΦ - I|
  std::string method;               // "dense", "block-lanczos" or "spectra-lanczos"
  int restarts = 0;                 // Spectra's restarts (0 otherwise)
  int operator_applications = 0;    // applications of (C - σM)^-1 (0 for dense)
  int basis_size = 0;               // Krylov basis size (block Lanczos)

  int size() const { return static_cast<int>(values.size()); }
};

// Solves for the smallest min(k, n-1) eigenpairs. Throws Error(kNumericalFailure) with the
// reason when a factorization fails, the solver does not converge (e.g. on a mesh of more
// connected components, or more identical pieces, than the block Lanczos block size: the
// message says so) or the residual check fails; Error(kInvalidArgument) for k < 1 or a mesh
// of fewer than 3 vertices; Error(kCancelled) once `cancel` fires (checked at every Lanczos
// step or operator application, and around each sparse factorization, which cannot be
// interrupted; the dense solver for small meshes is only checked before and after).
// std::bad_alloc passes through.
Eigenbasis computeEigenbasis(const Mesh& mesh, const EigenOptions& options = {},
                             const Cancellation& cancel = {});

// How many of the ascending eigenvalues are zero up to rounding, i.e. at most 1e-8 of the
// largest: one per connected piece of the mesh (each piece's constant), when the solve found
// them all. 0 for an empty vector.
int zeroEigenvalues(const Eigen::VectorXd& values);

// The smallest non-zero eigenvalue (the first one above 1e-8 λ_k): λ_2 on a connected mesh,
// the first non-constant one on a mesh of several components. Throws
// Error(kNumericalFailure) when every computed eigenvalue is zero.
double firstNonZeroEigenvalue(const Eigenbasis& basis);

// φ_2: the eigenvector of firstNonZeroEigenvalue() (after every constant one on a mesh of
// several components), which orders the vertices for the intrinsic spatial pyramid.
Eigen::VectorXd secondEigenvector(const Eigenbasis& basis);

// The same from assembled operators (C #V by #V, M as its #V diagonal).
Eigenbasis computeEigenbasis(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& M,
                             const EigenOptions& options = {}, const Cancellation& cancel = {});

}  // namespace shape
