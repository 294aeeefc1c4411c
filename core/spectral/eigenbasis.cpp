// The one translation unit that instantiates Spectra (it takes 10-15 s to compile).
//
// The generalized problem C φ = λ M φ with diagonal M is solved in its standard form
// A ψ = λ ψ, A = M^-1/2 C M^-1/2, φ = M^-1/2 ψ: the Lanczos vectors are then orthonormal in
// the Euclidean inner product and ΦᵀMΦ = I follows. Shift-invert about σ < 0 uses
// (A - σI)^-1 = M^1/2 (C - σM)^-1 M^1/2, with one sparse Cholesky (LDLᵀ) factorization of
// the positive definite C - σM kept for every application.
#include "spectral/eigenbasis.h"

#include <Spectra/SymEigsShiftSolver.h>

#include <Eigen/Eigenvalues>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <new>
#include <numeric>
#include <vector>

#include "spectral/block_lanczos.h"
#include "util/error.h"

namespace shape {
namespace {

// Spectra's operator. It checks the cancellation at every application, so a cancelled solve
// leaves Spectra by an exception between two matrix-vector steps.
class ShiftInvertOp {
 public:
  using Scalar = double;
  ShiftInvertOp(const Eigen::SparseMatrix<double>& C, const Eigen::VectorXd& M,
                const Cancellation& cancel)
      : C_(C), M_(M), sqrtM_(M.cwiseSqrt()), cancel_(cancel) {}
  Eigen::Index rows() const { return C_.rows(); }
  Eigen::Index cols() const { return C_.cols(); }
  void set_shift(double sigma) {
    Eigen::SparseMatrix<double> K = C_;
    for (Eigen::Index i = 0; i < K.rows(); ++i) K.coeffRef(i, i) -= sigma * M_[i];
    cancel_.check("the eigen-solve");
    ldlt_.compute(K);
    cancel_.check("the eigen-solve");
    if (ldlt_.info() != Eigen::Success)
      throw Error(ErrorCode::kNumericalFailure,
                  "the Cholesky factorization of C - σM failed (is the mesh degenerate?)");
  }
  void perform_op(const double* x_in, double* y_out) const {
    cancel_.check("the eigen-solve");
    Eigen::Map<const Eigen::VectorXd> x(x_in, rows());
    Eigen::Map<Eigen::VectorXd> y(y_out, rows());
    y = sqrtM_.cwiseProduct(ldlt_.solve(sqrtM_.cwiseProduct(x)));
  }

 private:
  const Eigen::SparseMatrix<double>& C_;
  const Eigen::VectorXd& M_;
  Eigen::VectorXd sqrtM_;
  const Cancellation& cancel_;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt_;
};

// Connected components of the graph of C's off-diagonal pattern: the mesh's pieces (the
// cotangent assembly stores every edge, even one whose weight is 0).
int componentsOf(const Eigen::SparseMatrix<double>& C) {
  std::vector<int> parent(static_cast<size_t>(C.rows()));
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](int v) {
    while (parent[v] != v) v = parent[v] = parent[parent[v]];
    return v;
  };
  for (Eigen::Index j = 0; j < C.outerSize(); ++j)
    for (Eigen::SparseMatrix<double>::InnerIterator it(C, j); it; ++it) {
      const int a = find(static_cast<int>(it.row())), b = find(static_cast<int>(it.col()));
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
  int count = 0;
  for (int v = 0; v < static_cast<int>(parent.size()); ++v) count += find(v) == v;
  return count;
}

// Why an iterative solve failed, as a user can act on it. Each connected component adds a
// copy of the eigenvalue 0, and identical pieces repeat every eigenvalue; a Krylov method is
// only sure to find as many copies of an eigenvalue as its block size (block Lanczos) or 1
// (Spectra), beyond that it depends on rounding.
std::string failureReason(const Eigen::SparseMatrix<double>& C, int block_size,
                          const std::string& detail) {
  const int pieces = componentsOf(C);
  if (pieces > block_size)
    return "the mesh has " + std::to_string(pieces) +
           " connected components, so its spectrum starts with " + std::to_string(pieces) +
           " copies of the eigenvalue 0, but the eigen-solver is only sure to find " +
           std::to_string(block_size) + (block_size == 1 ? " copy" : " copies") +
           " of a repeated eigenvalue: keep the largest component, or remove the "
           "small or duplicated pieces, and try again (" +
           detail + ")";
  if (pieces > 1)
    return detail + " (the mesh has " + std::to_string(pieces) +
           " connected components; identical pieces repeat every eigenvalue, which the solver "
           "may fail to resolve: remove duplicated pieces)";
  return detail;
}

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
                             const EigenOptions& options, const Cancellation& cancel) {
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
  cancel.check("the eigen-solve");
  if (n < options.dense_below || ncv >= n || ncv <= k) {
    basis = solveDense(C, M, k);  // small n (or k near n): checked before and after only
  } else if (options.solver == EigenSolver::kBlockLanczos) {
    BlockLanczosOptions bo;
    bo.block_size = options.block_size;
    bo.sigma = sigma;
    bo.tolerance = 10 * options.tolerance;
    bo.profile = options.profile;
    // Below 5,000 vertices one solve is as fast as slices (each slice's factorization and
    // overlap cost more than the smaller bases save).
    BlockLanczosResult r =
        options.slices >= 2 && n >= 5000
            ? blockLanczosSliced(C, M, k, bo, options.slices, options.concurrent_slices, cancel)
            : blockLanczosSmallest(C, M, k, bo, cancel);
    if (!r.converged) {  // one retry with a wider block and a larger basis
      bo.block_size *= 2;
      bo.max_basis = std::min(n - bo.block_size, 6 * k + 8 * bo.block_size);
      const std::string first = r.message;
      r = blockLanczosSmallest(C, M, k, bo, cancel);
      if (!r.converged)
        throw Error(ErrorCode::kNumericalFailure,
                    failureReason(C, bo.block_size,
                                  "the eigen-solver did not converge for k = " + std::to_string(k) +
                                      ": " + first + "; with block size " +
                                      std::to_string(bo.block_size) + ": " + r.message));
    }
    basis.values = std::move(r.values);
    basis.vectors = std::move(r.vectors);
    basis.operator_applications = r.solves;
    basis.basis_size = r.basis_size;
    basis.method = "block-lanczos";
  } else {
    ShiftInvertOp op(C, M, cancel);
    // Spectra reports bad arguments and a failed tridiagonal eigen-decomposition as standard
    // exceptions; ours (Error, std::bad_alloc) pass through, the rest are numerical failures.
    try {
      Spectra::SymEigsShiftSolver<ShiftInvertOp> solver(op, k, ncv, sigma);
      solver.init();
      solver.compute(Spectra::SortRule::LargestMagn, options.max_restarts, options.tolerance,
                     Spectra::SortRule::SmallestAlge);
      if (solver.info() != Spectra::CompInfo::Successful)
        throw Error(
            ErrorCode::kNumericalFailure,
            failureReason(C, 1,
                          "the Lanczos eigen-solver did not converge for k = " + std::to_string(k) +
                              " within " + std::to_string(options.max_restarts) +
                              " restarts (ncv = " + std::to_string(ncv) + "); try a larger ncv"));
      basis.values = solver.eigenvalues();
      basis.vectors = M.cwiseSqrt().cwiseInverse().asDiagonal() * solver.eigenvectors();
      basis.restarts = static_cast<int>(solver.num_iterations());
      basis.operator_applications = static_cast<int>(solver.num_operations());
    } catch (const Error&) {
      throw;
    } catch (const std::bad_alloc&) {
      throw;
    } catch (const std::exception& e) {
      throw Error(ErrorCode::kNumericalFailure,
                  failureReason(C, 1, std::string("the Lanczos eigen-solver failed: ") + e.what()));
    }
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
  cancel.check("the eigen-solve");
  basis.mass = M;
  checkResult(C, M, options, basis);
  return basis;
}

Eigenbasis computeEigenbasis(const Mesh& mesh, const EigenOptions& options,
                             const Cancellation& cancel) {
  return computeEigenbasis(cotanStiffness(mesh), lumpedMass(mesh, options.mass), options, cancel);
}

int zeroEigenvalues(const Eigen::VectorXd& values) {
  if (values.size() == 0) return 0;
  const double top = values[values.size() - 1];
  int z = 0;
  while (z < values.size() && values[z] <= 1e-8 * top) ++z;
  return z;
}

namespace {

// The index of the first non-zero eigenvalue; throws when every computed one is zero.
int firstNonZeroIndex(const Eigenbasis& basis) {
  const int z = zeroEigenvalues(basis.values);
  if (z < basis.size()) return z;
  throw Error(ErrorCode::kNumericalFailure,
              "every computed eigenvalue is zero: compute more eigenpairs (k)");
}

}  // namespace

double firstNonZeroEigenvalue(const Eigenbasis& basis) {
  return basis.values[firstNonZeroIndex(basis)];
}

Eigen::VectorXd secondEigenvector(const Eigenbasis& basis) {
  return basis.vectors.col(firstNonZeroIndex(basis));
}

}  // namespace shape
