#include "spectral/block_lanczos.h"

#include <omp.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>
#include <vector>

#include "util/error.h"
#include "util/parallel.h"
#include "util/timer.h"

namespace shape {
namespace {

using Sparse = Eigen::SparseMatrix<double>;
using LDLT = Eigen::SimplicialLDLT<Sparse>;

Sparse shifted(const Sparse& C, const Eigen::VectorXd& M, double tau) {
  Sparse K = C;
  for (Eigen::Index i = 0; i < K.rows(); ++i) K.coeffRef(i, i) -= tau * M[i];
  return K;
}

// T = M^1/2 (C - σM)^-1 M^1/2 applied to a block of columns at once. Eigen's solve with a
// matrix right-hand side runs column by column, reading the whole factor L once per
// column; it is memory-bound, so streaming L once per block (the b values of a row kept
// together) does the b solves in about the time of two.
class BlockSolver {
 public:
  explicit BlockSolver(const LDLT& ldlt) {
    const auto& L = ldlt.matrixL().nestedExpression();
    n_ = static_cast<int>(L.cols());
    outer_ = L.outerIndexPtr();
    inner_ = L.innerIndexPtr();
    value_ = L.valuePtr();
    nnz_ = L.innerNonZeroPtr();
    if (ldlt.permutationP().size() == n_) {
      perm_ = ldlt.permutationP().indices();
    } else {
      perm_.resize(n_);
      std::iota(perm_.data(), perm_.data() + n_, 0);
    }
    dinv_ = ldlt.vectorD().cwiseInverse();
  }

  // W(:, c0:c0+b) = T X(:, c0:c0+b).
  void apply(const Eigen::VectorXd& sqrtM, const Eigen::Ref<const Eigen::MatrixXd>& X,
             Eigen::MatrixXd& W, int c0, int b) const {
    RowMajor Y(n_, b);
    for (int i = 0; i < n_; ++i)  // Y = P (M^1/2 X), Eigen's permutation convention
      for (int c = 0; c < b; ++c) Y(perm_[i], c) = sqrtM[i] * X(i, c0 + c);
    double* y = Y.data();
    std::vector<double> acc(b);
    for (int j = 0; j < n_; ++j) {  // L z = y, column by column of L
      const double* yj = y + static_cast<std::ptrdiff_t>(j) * b;
      const int end = outer_[j] + (nnz_ ? nnz_[j] : outer_[j + 1] - outer_[j]);
      for (int q = outer_[j]; q < end; ++q) {
        double* yi = y + static_cast<std::ptrdiff_t>(inner_[q]) * b;
        const double l = value_[q];
        for (int c = 0; c < b; ++c) yi[c] -= l * yj[c];
      }
    }
    for (int j = 0; j < n_; ++j)
      for (int c = 0; c < b; ++c) y[static_cast<std::ptrdiff_t>(j) * b + c] *= dinv_[j];
    for (int j = n_ - 1; j >= 0; --j) {  // Lᵀ x = z
      double* yj = y + static_cast<std::ptrdiff_t>(j) * b;
      for (int c = 0; c < b; ++c) acc[c] = yj[c];
      const int end = outer_[j] + (nnz_ ? nnz_[j] : outer_[j + 1] - outer_[j]);
      for (int q = outer_[j]; q < end; ++q) {
        const double* yi = y + static_cast<std::ptrdiff_t>(inner_[q]) * b;
        const double l = value_[q];
        for (int c = 0; c < b; ++c) acc[c] -= l * yi[c];
      }
      for (int c = 0; c < b; ++c) yj[c] = acc[c];
    }
    for (int i = 0; i < n_; ++i)  // W = M^1/2 Pᵀ x
      for (int c = 0; c < b; ++c) W(i, c0 + c) = sqrtM[i] * Y(perm_[i], c);
  }

  // W = T X; the columns split between the cores unless already inside a parallel region.
  void apply(const Eigen::VectorXd& sqrtM, const Eigen::Ref<const Eigen::MatrixXd>& X,
             Eigen::MatrixXd& W) const {
    W.resize(X.rows(), X.cols());
    const int cols = static_cast<int>(X.cols());
    const int parts = omp_in_parallel() ? 1 : std::max(1, std::min(cols, omp_get_max_threads()));
    ParallelErrors errors;  // the part's work block can fail to allocate
#pragma omp parallel for num_threads(parts) schedule(static)
    for (int t = 0; t < parts; ++t) {
      errors.run([&] {
        const int c0 = cols * t / parts, c1 = cols * (t + 1) / parts;
        apply(sqrtM, X, W, c0, c1 - c0);
      });
    }
    errors.rethrow();
  }

 private:
  using RowMajor = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  int n_ = 0;
  const int* outer_ = nullptr;
  const int* inner_ = nullptr;
  const int* nnz_ = nullptr;
  const double* value_ = nullptr;
  Eigen::VectorXi perm_;
  Eigen::VectorXd dinv_;
};

// Gram-Schmidt against the first p columns of Q without a general matrix product: Eigen's
// GEMM packs the whole n x p basis for every thin (n x b) product, which was half of the
// solve time. One sweep over Q in row chunks that stay in cache, on every core: first
// W -= Q(:, 0:p) h (when `subtract` is given), then *project = Q(:, 0:p)ᵀ W of the result
// (when `project` is given), so a subtraction and the next projection share one read of Q.
void gramSchmidtSweep(const Eigen::MatrixXd& Q, int p, Eigen::MatrixXd& W,
                      const Eigen::MatrixXd* subtract, Eigen::MatrixXd* project, int chunk) {
  const int n = static_cast<int>(W.rows()), b = static_cast<int>(W.cols());
  const int chunks = (n + chunk - 1) / chunk;
  // The chunks fall into a fixed number of groups, each summed in order and the groups
  // summed in order: the projection is the same on any number of threads.
  constexpr int kGroups = 8;
  const int groups = std::min(kGroups, chunks);
  std::vector<Eigen::MatrixXd> partial(project ? groups : 0);
  ParallelErrors errors;  // `local` can fail to allocate
#pragma omp parallel for schedule(static)
  for (int g = 0; g < groups; ++g) {
    errors.run([&] {
      Eigen::MatrixXd local = Eigen::MatrixXd::Zero(project ? p : 0, b);
      for (int c = chunks * g / groups; c < chunks * (g + 1) / groups; ++c) {
        const int r0 = c * chunk, len = std::min(chunk, n - r0);
        auto Wc = W.middleRows(r0, len);
        if (subtract)
          for (int j = 0; j < p; ++j) {
            const auto q = Q.col(j).segment(r0, len);
            for (int col = 0; col < b; ++col) Wc.col(col) -= (*subtract)(j, col) * q;
          }
        if (project)
          for (int j = 0; j < p; ++j) {
            const auto q = Q.col(j).segment(r0, len);
            for (int col = 0; col < b; ++col) local(j, col) += q.dot(Wc.col(col));
          }
      }
      if (project) partial[g] = std::move(local);
    });
  }
  errors.rethrow();
  if (project) {
    *project = Eigen::MatrixXd::Zero(p, b);
    for (const auto& part : partial) *project += part;
  }
}

// Chunk rows: 1,024 for a single product; 128 when two share the chunk (128 rows x 500
// columns of Q is 0.5 MB, in L2).
constexpr int kRowChunk = 1024, kSharedChunk = 128;

// W -= Q(:, 0:p) Q(:, 0:p)ᵀ W, returning the coefficients in *h.
void orthogonalizeOnce(const Eigen::MatrixXd& Q, int p, Eigen::MatrixXd& W, Eigen::MatrixXd* h) {
  gramSchmidtSweep(Q, p, W, nullptr, h, kRowChunk);
  gramSchmidtSweep(Q, p, W, h, nullptr, kRowChunk);
}

// Orthonormal basis of the columns of W (thin Q), and R with W = Q R.
void thinQR(const Eigen::MatrixXd& W, Eigen::MatrixXd& Q, Eigen::MatrixXd& R) {
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(W);
  Q = qr.householderQ() * Eigen::MatrixXd::Identity(W.rows(), W.cols());
  R = qr.matrixQR().topRows(W.cols()).triangularView<Eigen::Upper>();
}

}  // namespace

BlockLanczosResult blockLanczosSmallest(const Sparse& C, const Eigen::VectorXd& M, int k,
                                        const BlockLanczosOptions& options,
                                        const Cancellation& cancel) {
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

  // The factorization cannot be interrupted (about 0.5 s at 50,000 vertices): check around it.
  cancel.check("the eigen-solve");
  Stopwatch fsw;
  LDLT ldlt(shifted(C, M, options.sigma));
  if (options.profile)
    std::fprintf(stderr, "factorize %.3f nnz(L) %ld\n", fsw.lap(),
                 static_cast<long>(ldlt.matrixL().nestedExpression().nonZeros()));
  cancel.check("the eigen-solve");
  if (ldlt.info() != Eigen::Success)
    throw Error(ErrorCode::kNumericalFailure,
                "the LDLT factorization of C - σM failed (is the mesh degenerate?)");
  const Eigen::VectorXd sqrtM = M.cwiseSqrt();
  const BlockSolver solver(ldlt);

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
  std::vector<int> wanted;
  // Rayleigh-Ritz costs O(p³): check from p = k + 2b on, then every ~8 % of growth.
  int next_check = k + 2 * b;
  int p = b;  // current basis size
  double t_apply = 0, t_gs = 0, t_qr = 0, t_rr = 0;
  Stopwatch sw;
  for (int j = 0;; ++j) {
    cancel.check("the eigen-solve");  // one block step: ~0.1 s at 50,000 vertices
    sw.lap();
    solver.apply(sqrtM, Q.middleCols(j * b, b), W);
    t_apply += sw.lap();
    res.solves += b;
    // Block classical Gram-Schmidt twice ("twice is enough"). In shift-invert Lanczos the
    // first pass always cancels most of W, so the second always runs; it shares a sweep
    // over Q with the first pass's subtraction.
    Eigen::MatrixXd h2;
    gramSchmidtSweep(Q, p, W, nullptr, &h, kRowChunk);
    gramSchmidtSweep(Q, p, W, &h, &h2, kSharedChunk);
    gramSchmidtSweep(Q, p, W, &h2, nullptr, kRowChunk);
    h += h2;
    H.block(0, j * b, p, b) = h;
    t_gs += sw.lap();
    thinQR(W, Qn, R1);
    // Columns of W that were (nearly) in span(Q) leave arbitrary directions in Qn: project
    // them out once more and renormalise; R2 R1 is then the exact coupling block.
    const double rmin = R1.diagonal().cwiseAbs().minCoeff();
    if (rmin < 1e-8 * std::max(1.0, h.cwiseAbs().maxCoeff())) {
      Eigen::MatrixXd hq;
      orthogonalizeOnce(Q, p, Qn, &hq);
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
      if (es.info() != Eigen::Success) {
        res.message = "the projected " + std::to_string(p) + " x " + std::to_string(p) +
                      " eigenproblem of block Lanczos did not converge";
        return res;
      }
      theta = es.eigenvalues();  // ascending
      S = es.eigenvectors();
      // Wanted: the k largest θ (σ below the spectrum), or the k largest |θ| (the
      // eigenvalues nearest an interior σ).
      wanted.resize(p);
      std::iota(wanted.begin(), wanted.end(), 0);
      std::sort(wanted.begin(), wanted.end(), [&](int a, int c) {
        return options.nearest_to_sigma ? std::abs(theta[a]) > std::abs(theta[c])
                                        : theta[a] > theta[c];
      });
      wanted.resize(k);
      const Eigen::MatrixXd Bj = H.block(p, j * b, b, b);
      bool ok = true;
      double worst = 0;
      for (int i : wanted) {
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

  if (options.profile)
    std::fprintf(stderr, "lanczos n=%d p=%d apply %.3f gs %.3f qr %.3f rr %.3f\n", n, p, t_apply,
                 t_gs, t_qr, t_rr);
  cancel.check("the eigen-solve");
  sw.lap();
  res.basis_size = p;
  // Ascending eigenvalues λ = σ + 1/θ.
  std::sort(wanted.begin(), wanted.end(), [&](int a, int c) {
    return options.sigma + 1.0 / theta[a] < options.sigma + 1.0 / theta[c];
  });
  Eigen::MatrixXd Sw(p, k);
  res.values.resize(k);
  for (int i = 0; i < k; ++i) {
    Sw.col(i) = S.col(wanted[i]);
    res.values[i] = options.sigma + 1.0 / theta[wanted[i]];
  }
  res.vectors = sqrtM.cwiseInverse().asDiagonal() * (Q.leftCols(p) * Sw);

  if (options.profile) std::fprintf(stderr, "ritz vectors %.3f\n", sw.lap());
  if (res.converged && options.check_inertia && !options.nearest_to_sigma && k >= 2) {
    cancel.check("the eigen-solve");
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
    cancel.check("the eigen-solve");
    if (indef.info() == Eigen::Success) {
      const int below = static_cast<int>((indef.vectorD().array() < 0).count());
      if (below != cut) {
        res.converged = false;
        res.message = "the inertia count found " + std::to_string(below) + " eigenvalues below " +
                      std::to_string(tau) + " but the solver " + std::to_string(cut) +
                      " (a repeated eigenvalue was missed)";
      }
    }
  }
  if (options.profile) std::fprintf(stderr, "inertia %.3f\n", sw.lap());
  return res;
}

BlockLanczosResult blockLanczosSliced(const Sparse& C, const Eigen::VectorXd& M, int k,
                                      const BlockLanczosOptions& options, int slices,
                                      int concurrent, const Cancellation& cancel) {
  const int n = static_cast<int>(C.rows());
  const bool profile = options.profile;
  concurrent = std::max(1, concurrent);
  auto single = [&](const char* why) {
    BlockLanczosResult r = blockLanczosSmallest(C, M, k, options, cancel);
    if (profile) std::fprintf(stderr, "sliced: fell back (%s)\n", why);
    return r;
  };
  slices = std::min(slices, k / 32);
  if (slices < 2 || n < 5000) return single("k or n too small to slice");
  // Slice 0 from below the spectrum; slice s >= 1 nearest a shift at the middle of its
  // share, placed by Weyl's law (λ_j ≈ 4π j / area on a surface), with margins for overlap.
  const double area = M.sum(), share = static_cast<double>(k) / slices;
  std::vector<BlockLanczosOptions> opts(slices, options);
  std::vector<int> want(slices);
  for (int i = 0; i < slices; ++i) {
    opts[i].check_inertia = false;
    if (i == 0) {
      want[i] = static_cast<int>(std::ceil(share)) + 8;
    } else {
      want[i] = static_cast<int>(std::ceil(share)) + std::max(12, 48 / slices);
      opts[i].nearest_to_sigma = true;
      opts[i].sigma = 4 * M_PI * (share * (i + 0.5) - 4) / area;
    }
  }
  std::vector<BlockLanczosResult> part(slices);
  ParallelErrors errors;  // a cancellation, a failed factorization, an allocation
#pragma omp parallel for num_threads(concurrent) schedule(dynamic, 1)
  for (int i = 0; i < slices; ++i)
    errors.run([&] { part[i] = blockLanczosSmallest(C, M, want[i], opts[i], cancel); });
  errors.rethrow();
  for (int i = 0; i < slices; ++i)
    if (!part[i].converged) return single("a slice did not converge");

  // Join slice by slice at the widest relative gap of the list so far inside the next
  // slice's window, so neighbouring slices share no eigenspace.
  std::vector<std::pair<double, Eigen::VectorXd>> merged;
  for (int i = 0; i < want[0]; ++i) merged.emplace_back(part[0].values[i], part[0].vectors.col(i));
  std::vector<std::pair<double, int>> checks;  // (τ, eigenvalues expected below τ)
  for (int sl = 1; sl < slices; ++sl) {
    const double lo = part[sl].values[0];
    int cut = -1;
    double best = 0;
    for (int i = 0; i + 1 < static_cast<int>(merged.size()); ++i) {
      if (merged[i].first <= lo) continue;
      const double gap =
          (merged[i + 1].first - merged[i].first) / std::max(1e-300, merged[i + 1].first);
      if (gap > best) best = gap, cut = i;
    }
    if (profile)
      std::fprintf(stderr, "sliced: slice %d [%g, %g] sigma %g joins at %d\n", sl, lo,
                   part[sl].values[want[sl] - 1], opts[sl].sigma, cut);
    if (cut < 0 || best < 1e-6) return single("neighbouring slices do not overlap");
    const double tau = 0.5 * (merged[cut].first + merged[cut + 1].first);
    merged.resize(cut + 1);
    checks.push_back({tau, cut + 1});
    for (int i = 0; i < want[sl]; ++i)
      if (part[sl].values[i] > tau)
        merged.emplace_back(part[sl].values[i], part[sl].vectors.col(i));
  }
  if (static_cast<int>(merged.size()) < k + 1) return single("the top slice stops short of k");
  // Sylvester's law of inertia at every join and in the widest gap among the last values (a
  // repeated eigenvalue may straddle index k): exactly the expected counts below, or a slice
  // missed an eigenvalue.
  int top = k;
  double widest = 0;
  for (int i = std::max(checks.back().second + 1, k - 12); i <= k; ++i) {
    const double gap = (merged[i].first - merged[i - 1].first) / std::max(1e-300, merged[i].first);
    if (gap > widest) widest = gap, top = i;
  }
  checks.push_back({0.5 * (merged[top - 1].first + merged[top].first), top});
  std::vector<int> below(checks.size(), -1);
#pragma omp parallel for num_threads(concurrent) schedule(dynamic, 1)
  for (int c = 0; c < static_cast<int>(checks.size()); ++c) {
    errors.run([&] {
      cancel.check("the eigen-solve");
      LDLT f(shifted(C, M, checks[c].first));
      if (f.info() == Eigen::Success)
        below[c] = static_cast<int>((f.vectorD().array() < 0).count());
    });
  }
  errors.rethrow();
  cancel.check("the eigen-solve");
  for (size_t c = 0; c < checks.size(); ++c) {
    if (profile)
      std::fprintf(stderr, "sliced: inertia at %g: %d below, expected %d\n", checks[c].first,
                   below[c], checks[c].second);
    if (below[c] != checks[c].second) return single("the inertia count disagrees");
  }
  BlockLanczosResult res;
  res.converged = true;
  res.values.resize(k);
  res.vectors.resize(n, k);
  for (int i = 0; i < k; ++i) {
    res.values[i] = merged[i].first;
    res.vectors.col(i) = merged[i].second;
  }
  for (const auto& r : part) {
    res.solves += r.solves;
    res.basis_size += r.basis_size;
  }
  return res;
}

}  // namespace shape
