#include "spectral/block_lanczos.h"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <random>

#include "util/error.h"
#include "util/timer.h"
#include <cstdio>
#include <cstdlib>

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

// Gram-Schmidt against the first p columns of Q without a general matrix product: Eigen's
// GEMM packs the whole n x p basis for every thin (n x b) product, which was half of the
// solve time. Here rows are split in chunks that stay in cache and each column of Q is
// read once per pass; both passes run on every core.
constexpr int kRowChunk = 1024;

// h = Q(:, 0:p)ᵀ W.
void projectionCoefficients(const Eigen::MatrixXd& Q, int p, const Eigen::MatrixXd& W,
                            Eigen::MatrixXd& h) {
  const int n = static_cast<int>(W.rows()), b = static_cast<int>(W.cols());
  const int chunks = (n + kRowChunk - 1) / kRowChunk;
  h = Eigen::MatrixXd::Zero(p, b);
#pragma omp parallel
  {
    Eigen::MatrixXd local = Eigen::MatrixXd::Zero(p, b);
#pragma omp for schedule(static) nowait
    for (int c = 0; c < chunks; ++c) {
      const int r0 = c * kRowChunk, len = std::min(kRowChunk, n - r0);
      const auto Wc = W.middleRows(r0, len);
      for (int j = 0; j < p; ++j) {
        const auto q = Q.col(j).segment(r0, len);
        for (int col = 0; col < b; ++col) local(j, col) += q.dot(Wc.col(col));
      }
    }
#pragma omp critical
    h += local;
  }
}

// W -= Q(:, 0:p) h.
void subtractProjection(const Eigen::MatrixXd& Q, int p, const Eigen::MatrixXd& h,
                        Eigen::MatrixXd& W) {
  const int n = static_cast<int>(W.rows()), b = static_cast<int>(W.cols());
  const int chunks = (n + kRowChunk - 1) / kRowChunk;
#pragma omp parallel for schedule(static)
  for (int c = 0; c < chunks; ++c) {
    const int r0 = c * kRowChunk, len = std::min(kRowChunk, n - r0);
    auto Wc = W.middleRows(r0, len);
    for (int j = 0; j < p; ++j) {
      const auto q = Q.col(j).segment(r0, len);
      for (int col = 0; col < b; ++col) Wc.col(col) -= h(j, col) * q;
    }
  }
}

// W -= Q(:, 0:p) h, and h_next = Q(:, 0:p)ᵀ W of the result, in one sweep over Q: each row
// chunk of Q is still in cache for the second product (three passes over Q for classical
// Gram-Schmidt twice instead of four).
void subtractAndProject(const Eigen::MatrixXd& Q, int p, const Eigen::MatrixXd& h,
                        Eigen::MatrixXd& W, Eigen::MatrixXd& h_next) {
  const int n = static_cast<int>(W.rows()), b = static_cast<int>(W.cols());
  constexpr int kSmallChunk = 128;  // 128 rows x 500 columns of Q: 0.5 MB, in L2
  const int chunks = (n + kSmallChunk - 1) / kSmallChunk;
  h_next = Eigen::MatrixXd::Zero(p, b);
#pragma omp parallel
  {
    Eigen::MatrixXd local = Eigen::MatrixXd::Zero(p, b);
#pragma omp for schedule(static) nowait
    for (int c = 0; c < chunks; ++c) {
      const int r0 = c * kSmallChunk, len = std::min(kSmallChunk, n - r0);
      auto Wc = W.middleRows(r0, len);
      for (int j = 0; j < p; ++j) {
        const auto q = Q.col(j).segment(r0, len);
        for (int col = 0; col < b; ++col) Wc.col(col) -= h(j, col) * q;
      }
      for (int j = 0; j < p; ++j) {
        const auto q = Q.col(j).segment(r0, len);
        for (int col = 0; col < b; ++col) local(j, col) += q.dot(Wc.col(col));
      }
    }
#pragma omp critical
    h_next += local;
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
  double t_apply = 0, t_gs = 0, t_qr = 0, t_rr = 0;
  Stopwatch sw;
  for (int j = 0;; ++j) {
    sw.lap();
    applyT(ldlt, sqrtM, Q.middleCols(j * b, b), W);
    t_apply += sw.lap();
    res.solves += b;
    // Block classical Gram-Schmidt; a second pass only when the first removed most of W
    // (Kahan-Parlett: "twice is enough", and once is enough when little cancelled).
    // In shift-invert Lanczos the first pass nearly always cancels most of W, so the second
    // runs every step, fused with the first pass's subtraction.
    Eigen::MatrixXd h2;
    projectionCoefficients(Q, p, W, h);
    subtractAndProject(Q, p, h, W, h2);
    subtractProjection(Q, p, h2, W);
    h += h2;
    ++res.second_passes;
    H.block(0, j * b, p, b) = h;
    t_gs += sw.lap();
    thinQR(W, Qn, R1);
    // Columns of W that were (nearly) in span(Q) leave arbitrary directions in Qn: project
    // them out once more and renormalise; R2 R1 is then the exact coupling block.
    const double rmin = R1.diagonal().cwiseAbs().minCoeff();
    if (rmin < 1e-8 * std::max(1.0, h.cwiseAbs().maxCoeff())) {
      Eigen::MatrixXd hq;
      projectionCoefficients(Q, p, Qn, hq);
      subtractProjection(Q, p, hq, Qn);
      Eigen::MatrixXd Qn2;
      thinQR(Qn, Qn2, R2);
      Qn = Qn2;
      R1 = R2 * R1;
    }
    Q.middleCols(p, b) = Qn;
    H.block(p, j * b, b, b) = R1;
    t_qr += sw.lap();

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
      t_rr += sw.lap();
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

  if (std::getenv("SHAPE_LANCZOS_PROFILE"))
    std::fprintf(stderr, "lanczos n=%d p=%d apply %.3f gs %.3f qr %.3f rr %.3f second %d\n", n, p,
                 t_apply, t_gs, t_qr, t_rr, res.second_passes);
  sw.lap();
  res.basis_size = p;
  res.values.resize(k);
  const Eigen::MatrixXd Psi = Q.leftCols(p) * S.rightCols(k).rowwise().reverse();
  for (int i = 0; i < k; ++i) res.values[i] = options.sigma + 1.0 / theta[p - 1 - i];
  res.vectors = sqrtM.cwiseInverse().asDiagonal() * Psi;

  if (std::getenv("SHAPE_LANCZOS_PROFILE")) std::fprintf(stderr, "ritz vectors %.3f\n", sw.lap());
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
  if (std::getenv("SHAPE_LANCZOS_PROFILE")) std::fprintf(stderr, "inertia %.3f\n", sw.lap());
  return res;
}

}  // namespace shape
