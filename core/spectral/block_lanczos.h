// A shift-invert block Lanczos eigen-solver for C φ = λ M φ with diagonal M, written for
// this product's case (150-200 smallest eigenpairs of a mesh Laplacian) because the generic
// solver spends most of its time on memory-bound reorthogonalisation and restarts:
//
// - standard form A = M^-1/2 C M^-1/2, operator T = (A - σI)^-1 = M^1/2 (C - σM)^-1 M^1/2
//   with one sparse LDLᵀ factorization of C - σM;
// - a block Krylov space (block size b) grown without restarts, fully reorthogonalised by
//   block classical Gram-Schmidt applied twice: matrix-matrix products, which use both cores,
//   instead of matrix-vector ones; the b triangular solves of a block share one pass over
//   the factor (the solves are memory-bound, so this is about 3x faster than b passes);
// - Rayleigh-Ritz on the projected matrix every few blocks, with the block Lanczos residual
//   bound ‖T y - θ y‖ = ‖B_m s_m‖ to stop;
// - a Sylvester-inertia count (negative pivots of LDLᵀ of C - τM) that proves no eigenvalue
//   below τ was missed, which single-vector Lanczos can do on repeated eigenvalues.
#pragma once

#include <Eigen/Core>
#include <Eigen/SparseCore>
#include <string>

#include "util/cancel.h"

namespace shape {

struct BlockLanczosOptions {
  int block_size = 6;         // b: repeated eigenvalues up to this multiplicity are safe
  double sigma = -0.01;       // the shift, in the units of C and M (caller scales by area)
  double tolerance = 1e-9;    // stop when ‖T y - θ y‖ <= tolerance θ for every wanted pair
  int max_basis = 0;          // Krylov basis size cap; 0 = min(n, 4k + 8b)
  bool check_inertia = true;  // verify the count of eigenvalues with a second factorization
  unsigned seed = 42;         // seed of the random start block
  bool nearest_to_sigma = false;  // the k eigenvalues nearest σ (σ inside the spectrum)
                                  // instead of the k smallest above it
  bool profile = false;  // print each stage's time (factorization, Krylov steps, Ritz vectors,
                         // inertia; the slices and their joins) to stderr
};

struct BlockLanczosResult {
  Eigen::VectorXd values;   // k eigenvalues, ascending
  Eigen::MatrixXd vectors;  // #V by k, M-orthonormal
  int basis_size = 0;       // Krylov basis size at convergence
  int solves = 0;           // applications of T (one per column)
  bool converged = false;
  std::string message;  // why it did not converge, when it did not
};

// Smallest k eigenpairs; never throws on non-convergence (see `converged`, `message`), throws
// Error(kNumericalFailure) when C - σM cannot be factorized or the projected eigenproblem
// fails, and Error(kCancelled) once `cancel` fires (checked at every block step and around
// each factorization, which itself cannot be interrupted).
BlockLanczosResult blockLanczosSmallest(const Eigen::SparseMatrix<double>& C,
                                        const Eigen::VectorXd& M, int k,
                                        const BlockLanczosOptions& options = {},
                                        const Cancellation& cancel = {});

// The same k smallest eigenpairs from `slices` slices of the spectrum, `concurrent` of them
// solved at a time (one thread each; the numbers do not depend on it): the lowest from below
// the spectrum, each other one nearest a shift placed by Weyl's law, neighbours joined at a
// gap inside their overlap. Inertia counts at every join and at the top verify that no
// eigenvalue was missed; when anything does not fit (small k or n, no overlap, a miss) it
// falls back to blockLanczosSmallest. Throws as blockLanczosSmallest does.
BlockLanczosResult blockLanczosSliced(const Eigen::SparseMatrix<double>& C,
                                      const Eigen::VectorXd& M, int k,
                                      const BlockLanczosOptions& options = {}, int slices = 2,
                                      int concurrent = 2, const Cancellation& cancel = {});

}  // namespace shape
