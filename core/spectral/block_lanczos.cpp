#include "spectral/block_lanczos.h"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <random>

#include "util/error.h"

namespace shape {
namespace {

using Sparse = Eigen::SparseMatrix<double>;
using LDLT = Eigen::SimplicialLDLT<Sparse>;

Sparse shifted(const Sparse& C, const Eigen::VectorXd& M, double tau) {
  Sparse K = C;
  for (Eigen::Index i = 0; i < K.rows(); ++i) K.coeffRef(i, i) -= tau * M[i];
  return K;
}

// W = T X, column by column in parallel (the factorization is only read).
void applyT(const LDLT& ldlt, const Eigen::VectorXd& sqrtM, const Eigen::MatrixXd& X,
            Eigen::MatrixXd& W) {
  W.resize(X.rows(), X.cols());
  const int cols = static_cast<int>(X.cols());
#pragma omp parallel for schedule(static)
  for (int c = 0; c < cols; ++c) {
    const Eigen::VectorXd y = ldlt.solve(sqrtM.cwiseProduct(X.col(c)));
    W.col(c) = sqrtM.cwiseProduct(y);
  }
}

// Orthonormal basis of the columns of W (thin Q), and R with W = Q R.
void thinQR(const Eigen::MatrixXd& W, Eigen::MatrixXd& Q, Eigen::MatrixXd& R) {
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(W);
  Q = qr.householderQ() * Eigen::MatrixXd::Identity(W.rows(), W.cols());
  R = qr.matrixQR().topRows(W.cols()).triangularView<Eigen::Upper>();
}

}  // namespace

BlockLanczosResult blockLanczosSmallest(const Sparse& C, const Eigen::VectorXd& M, int k,
                                        const BlockLanczosOptions& options) {
  const int n = static_cast<int>(C.rows());
  const int b = std::max(1, std::min(options.block_size, n / 4));
  BlockLanczosResult res;
  int pmax = options.max_basis > 0 ? options.max_basis : 4 * k + 8 * b;
  pmax = std::min(pmax, n - b);
  pmax -= pmax % b;
  if (pmax < k + b) {
    res.message = "the mesh is too small for the block Lanczos solver";
    return res;
  }

  LDLT ldlt(shifted(C, M, options.sigma));
  if (ldlt.info() != Eigen::Success)
    throw Error(ErrorCode::kNumericalFailure,
                "the LDLT factorization of C - σM failed (is the mesh degenerate?)");
  const Eigen::VectorXd sqrtM = M.cwiseSqrt();

  Eigen::MatrixXd Q(n, pmax + b);
  Eigen::MatrixXd H = Eigen::MatrixXd::Zero(pmax + b, pmax + b);
  {
    std::mt19937 rng(options.seed);
    std::normal_distribution<double> normal;
    Eigen::MatrixXd X0(n, b);
    for (Eigen::Index i = 0; i < X0.size(); ++i) X0.data()[i] = normal(rng);
    Eigen::MatrixXd Q0, R0;
    thinQR(X0, Q0, R0);
    Q.leftCols(b) = Q0;
  }

  Eigen::MatrixXd W, h, Qn, R1, R2, S;
  Eigen::VectorXd theta;
  // Rayleigh-Ritz costs O(p³): check from p = k + 2b on, then every ~8 % of growth.
  int next_check = k + 2 * b;
  int p = b;  // current basis size
  for (int j = 0;; ++j) {
    applyT(ldlt, sqrtM, Q.middleCols(j * b, b), W);
    res.solves += b;
    // Block classical Gram-Schmidt, twice.
    h = Q.leftCols(p).transpose() * W;
    W.noalias() -= Q.leftCols(p) * h;
    Eigen::MatrixXd h2 = Q.leftCols(p).transpose() * W;
    W.noalias() -= Q.leftCols(p) * h2;
    h += h2;
    H.block(0, j * b, p, b) = h;
    thinQR(W, Qn, R1);
    // Columns of W that were (nearly) in span(Q) leave arbitrary directions in Qn: project
    // them out once more and renormalise; R2 R1 is then the exact coupling block.
    const double rmin = R1.diagonal().cwiseAbs().minCoeff();
    if (rmin < 1e-8 * std::max(1.0, h.cwiseAbs().maxCoeff())) {
      Qn.noalias() -= Q.leftCols(p) * (Q.leftCols(p).transpose() * Qn);
      Eigen::MatrixXd Qn2;
      thinQR(Qn, Qn2, R2);
      Qn = Qn2;
      R1 = R2 * R1;
    }
    Q.middleCols(p, b) = Qn;
    H.block(p, j * b, b, b) = R1;

    const bool last = p + b > pmax;
    if (p >= next_check || last) {
      next_check = p + std::max(2 * b, p / 12);
      const Eigen::MatrixXd Hp = 0.5 * (H.topLeftCorner(p, p) + H.topLeftCorner(p, p).transpose());
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Hp);
      theta = es.eigenvalues();  // ascending; wanted: the k largest
      S = es.eigenvectors();
      const Eigen::MatrixXd Bj = H.block(p, j * b, b, b);
      bool ok = true;
      double worst = 0;
      for (int i = p - k; i < p; ++i) {
        const double r = (Bj * S.block(p - b, i, b, 1)).norm();
        worst = std::max(worst, r / std::abs(theta[i]));
        if (r > options.tolerance * std::abs(theta[i])) ok = false;
      }
      if (ok || last) {
        res.converged = ok;
        if (!ok)
          res.message = "block Lanczos reached its basis cap (" + std::to_string(pmax) +
                        ") with relative residual " + std::to_string(worst);
        break;
      }
    }
    p += b;
  }

  res.basis_size = p;
  res.values.resize(k);
  const Eigen::MatrixXd Psi = Q.leftCols(p) * S.rightCols(k).rowwise().reverse();
  for (int i = 0; i < k; ++i) res.values[i] = options.sigma + 1.0 / theta[p - 1 - i];
  res.vectors = sqrtM.cwiseInverse().asDiagonal() * Psi;

  if (res.converged && options.check_inertia && k >= 2) {
    // τ in the largest relative gap among the top few values; the number of negative pivots
    // of LDLᵀ(C - τM) is the number of eigenvalues below τ (Sylvester's law of inertia).
    int cut = k - 1;
    double best = 0;
    for (int i = std::max(1, k - 12); i < k; ++i) {
      const double gap = (res.values[i] - res.values[i - 1]) / std::max(1e-300, res.values[i]);
      if (gap > best) best = gap, cut = i;
    }
    const double tau = 0.5 * (res.values[cut - 1] + res.values[cut]);
    LDLT indef(shifted(C, M, tau));
    if (indef.info() == Eigen::Success) {
      const int below = static_cast<int>((indef.vectorD().array() < 0).count());
      if (below != cut) {
        res.converged = false;
        res.message = "the inertia count found " + std::to_string(below) +
                      " eigenvalues below " + std::to_string(tau) + " but the solver " +
                      std::to_string(cut) + " (a repeated eigenvalue was missed)";
      }
    }
  }
  return res;
}

}  // namespace shape
