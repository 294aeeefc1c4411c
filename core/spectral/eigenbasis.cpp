// The one translation unit that instantiates Spectra (it takes 10-15 s to compile).
//
// The generalized problem C φ = λ M φ with diagonal M is solved in its standard form
// A ψ = λ ψ, A = M^-1/2 C M^-1/2, φ = M^-1/2 ψ: the Lanczos vectors are then orthonormal in
// the Euclidean inner product and ΦᵀMΦ = I follows. Shift-invert about σ < 0 uses
// (A - σI)^-1 = M^1/2 (C - σM)^-1 M^1/2, with one sparse Cholesky (LDLᵀ) factorization of
// the positive definite C - σM kept for every application.
#include "spectral/eigenbasis.h"

#include <Eigen/Eigenvalues>
#include <Eigen/SparseCholesky>
#include <Spectra/SymEigsShiftSolver.h>
#include <algorithm>
#include <cmath>

#include "spectral/block_lanczos.h"
#include "util/error.h"

namespace shape {
namespace {

class ShiftInvertOp {
 public:
  using Scalar = double;
  ShiftInvertOp(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& M)
      : C_(C), M_(M), sqrtM_(M.cwiseSqrt()) {}
  Eigen::Index rows() const { return C_.rows(); }
  Eigen::Index cols() const { return C_.cols(); }
  void set_shift(double sigma) {
    Eigen::SparseMatrix<double> K = C_;
    for (Eigen::Index i = 0; i < K.rows(); ++i) K.coeffRef(i, i) -= sigma * M_[i];
    ldlt_.compute(K);
    if (ldlt_.info() != Eigen::Success)
      throw Error(ErrorCode::kNumericalFailure,
                  "the Cholesky factorization of C - σM failed (is the mesh degenerate?)");
  }
  void perform_op(const double* x_in, double* y_out) const {
    Eigen::Map<const Eigen::VectorXd> x(x_in, rows());
    Eigen::Map<Eigen::VectorXd> y(y_out, rows());
    y = sqrtM_.cwiseProduct(ldlt_.solve(sqrtM_.cwiseProduct(x)));
  }

 private:
  const Eigen::SparseMatrix<double>& C_;
  const Eigen::VectorXd& M_;
  Eigen::VectorXd sqrtM_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt_;
};

void checkResult(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& M,
                 const EigenOptions& options, Eigenbasis& basis) {
  const Eigen::MatrixXd R =
      C * basis.vectors - M.asDiagonal() * basis.vectors * basis.values.asDiagonal();
  double c_norm = 0;  // ‖C‖₁: max absolute column sum
  for (Eigen::Index j = 0; j < C.outerSize(); ++j) {
    double s = 0;
    for (Eigen::SparseMatrix<double>::InnerIterator it(C, j); it; ++it) s += std::abs(it.value());
    c_norm = std::max(c_norm, s);
  }
  basis.max_residual = 0;
  basis.relative_residual = 0;
  for (int l = 0; l < basis.size(); ++l) {
    const double r = R.col(l).norm();
    basis.max_residual = std::max(basis.max_residual, r);
    basis.relative_residual =
        std::max(basis.relative_residual, r / (c_norm * basis.vectors.col(l).norm()));
  }
  const Eigen::MatrixXd G = basis.vectors.transpose() * M.asDiagonal() * basis.vectors;
  basis.orthonormality_error =
      (G - Eigen::MatrixXd::Identity(basis.size(), basis.size())).cwiseAbs().maxCoeff();
  if (!(basis.relative_residual <= options.max_relative_residual) ||
      !(basis.orthonormality_error <= 1e-6))
    throw Error(ErrorCode::kNumericalFailure,
                "the eigen-solver's result failed its check: relative residual " +
                    std::to_string(basis.relative_residual) + ", M-orthonormality error " +
                    std::to_string(basis.orthonormality_error) +
                    " (try a larger ncv or a finer mesh)");
}

Eigenbasis solveDense(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& M, int k) {
  const Eigen::VectorXd isq = M.cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd A = isq.asDiagonal() * Eigen::MatrixXd(C) * isq.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A);
  if (es.info() != Eigen::Success)
    throw Error(ErrorCode::kNumericalFailure, "the dense eigen-solver did not converge");
  Eigenbasis b;
  b.values = es.eigenvalues().head(k);
  b.vectors = isq.asDiagonal() * es.eigenvectors().leftCols(k);
  b.method = "dense";
  return b;
}

}  // namespace

Eigenbasis computeEigenbasis(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& M,
                             const EigenOptions& options) {
  const int n = static_cast<int>(C.rows());
  if (n < 3) throw Error(ErrorCode::kInvalidArgument, "the mesh needs at least 3 vertices");
  if (options.k < 1) throw Error(ErrorCode::kInvalidArgument, "k must be at least 1");
  if (!(M.minCoeff() > 0))
    throw Error(ErrorCode::kInvalidMesh, "a vertex has zero mass (an isolated vertex?)");
  const int k = std::min(options.k, n - 1);
  const double area = M.sum();
  // Krylov size: generous (repeated eigenvalues of symmetric shapes need room, see
  // DEPENDENCIES.md), but no more than n.
  int ncv = options.ncv > 0 ? options.ncv : std::max(2 * k + 1, k + 40);
  ncv = std::min(ncv, n);

  Eigenbasis basis;
  const double sigma = options.shift / area;
  if (n < options.dense_below || ncv >= n || ncv <= k) {
    basis = solveDense(C, M, k);
  } else if (options.solver == EigenSolver::kBlockLanczos) {
    BlockLanczosOptions bo;
    bo.block_size = options.block_size;
    bo.sigma = sigma;
    bo.tolerance = 10 * options.tolerance;
    BlockLanczosResult r = options.slices >= 2 ? blockLanczosSliced(C, M, k, bo, options.slices)
                                               : blockLanczosSmallest(C, M, k, bo);
    if (!r.converged) {  // one retry with a wider block and a larger basis
      bo.block_size *= 2;
      bo.max_basis = std::min(n - bo.block_size, 6 * k + 8 * bo.block_size);
      const std::string first = r.message;
      r = blockLanczosSmallest(C, M, k, bo);
      if (!r.converged)
        throw Error(ErrorCode::kNumericalFailure,
                    "the eigen-solver did not converge for k = " + std::to_string(k) + ": " +
                        first + "; with block size " + std::to_string(bo.block_size) + ": " +
                        r.message);
    }
    basis.values = std::move(r.values);
    basis.vectors = std::move(r.vectors);
    basis.operator_applications = r.solves;
    basis.basis_size = r.basis_size;
    basis.method = "block-lanczos";
  } else {
    ShiftInvertOp op(C, M);
    Spectra::SymEigsShiftSolver<ShiftInvertOp> solver(op, k, ncv, sigma);
    solver.init();
    solver.compute(Spectra::SortRule::LargestMagn, options.max_restarts, options.tolerance,
                   Spectra::SortRule::SmallestAlge);
    if (solver.info() != Spectra::CompInfo::Successful)
      throw Error(ErrorCode::kNumericalFailure,
                  "the Lanczos eigen-solver did not converge for k = " + std::to_string(k) +
                      " within " + std::to_string(options.max_restarts) +
                      " restarts (ncv = " + std::to_string(ncv) + "); try a larger ncv");
    basis.values = solver.eigenvalues();
    basis.vectors = M.cwiseSqrt().cwiseInverse().asDiagonal() * solver.eigenvectors();
    basis.restarts = static_cast<int>(solver.num_iterations());
    basis.operator_applications = static_cast<int>(solver.num_operations());
    basis.method = "spectra-lanczos";
    // Sort ascending explicitly (Spectra's order is by the shifted values).
    std::vector<int> order(k);
    for (int i = 0; i < k; ++i) order[i] = i;
    std::sort(order.begin(), order.end(),
              [&](int a, int b) { return basis.values[a] < basis.values[b]; });
    Eigen::VectorXd v(k);
    Eigen::MatrixXd V(n, k);
    for (int i = 0; i < k; ++i) {
      v[i] = basis.values[order[i]];
      V.col(i) = basis.vectors.col(order[i]);
    }
    basis.values = v;
    basis.vectors = V;
  }
  basis.mass = M;
  checkResult(C, M, options, basis);
  return basis;
}

Eigenbasis computeEigenbasis(const Mesh& mesh, const EigenOptions& options) {
  return computeEigenbasis(cotanStiffness(mesh), lumpedMass(mesh, options.mass), options);
}

}  // namespace shape
