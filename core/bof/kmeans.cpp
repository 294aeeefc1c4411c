#include "bof/kmeans.h"

#include <algorithm>
#include <limits>
#include <random>

#include "util/error.h"
#include "util/parallel.h"

namespace shape {

Eigen::MatrixXd squaredDistances(const Eigen::MatrixXd& X, const Eigen::MatrixXd& C) {
  Eigen::MatrixXd D = -2.0 * (X * C.transpose());
  D.colwise() += X.rowwise().squaredNorm();
  D.rowwise() += C.rowwise().squaredNorm().transpose();
  return D.cwiseMax(0.0);
}

namespace {

// Nearest center of every row of X and the total squared distance, in row chunks (a full
// #X by k distance matrix per iteration would be allocated and page-faulted every time).
double assign(const Eigen::MatrixXd& X, const Eigen::MatrixXd& C, Eigen::VectorXi& labels,
              Eigen::VectorXd* nearest = nullptr) {
  const Eigen::Index n = X.rows();
  constexpr Eigen::Index kChunk = 2048;
  const Eigen::VectorXd cn = C.rowwise().squaredNorm();
  const int chunks = static_cast<int>((n + kChunk - 1) / kChunk);
  double total = 0;
  ParallelErrors errors;  // Dt can fail to allocate
#pragma omp parallel for schedule(static) reduction(+ : total)
  for (int c = 0; c < chunks; ++c) {
    errors.run([&] {
      const Eigen::Index lo = c * kChunk, len = std::min(kChunk, n - lo);
      // Transposed, so each point's distances are contiguous.
      Eigen::MatrixXd Dt = -2.0 * (C * X.middleRows(lo, len).transpose());
      Dt.colwise() += cn;
      for (Eigen::Index i = 0; i < len; ++i) {
        Eigen::Index j;
        const double d = std::max(0.0, Dt.col(i).minCoeff(&j) + X.row(lo + i).squaredNorm());
        labels[lo + i] = static_cast<int>(j);
        if (nearest) (*nearest)[lo + i] = d;
        total += d;
      }
    });
  }
  errors.rethrow();
  return total;
}

Eigen::MatrixXd plusPlusSeed(const Eigen::MatrixXd& X, int k, std::mt19937_64& rng) {
  const Eigen::Index n = X.rows();
  Eigen::MatrixXd C(k, X.cols());
  std::uniform_int_distribution<Eigen::Index> pick(0, n - 1);
  C.row(0) = X.row(pick(rng));
  Eigen::VectorXd d2 = (X.rowwise() - C.row(0)).rowwise().squaredNorm();
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int c = 1; c < k; ++c) {
    const double total = d2.sum();
    Eigen::Index chosen = pick(rng);
    if (total > 0) {
      double r = u(rng) * total;
      for (Eigen::Index i = 0; i < n; ++i) {
        r -= d2[i];
        if (r <= 0) {
          chosen = i;
          break;
        }
      }
    }
    C.row(c) = X.row(chosen);
    d2 = d2.cwiseMin((X.rowwise() - C.row(c)).rowwise().squaredNorm());
  }
  return C;
}

}  // namespace

KMeansResult kmeans(const Eigen::MatrixXd& X, const KMeansOptions& options,
                    const Cancellation& cancel) {
  const Eigen::Index n = X.rows();
  const int k = options.k;
  if (k < 1 || n < k)
    throw Error(ErrorCode::kInvalidArgument, "k-means needs at least k = " + std::to_string(k) +
                                                 " points, got " + std::to_string(n));
  KMeansResult best;
  best.inertia = std::numeric_limits<double>::infinity();
  for (int run = 0; run < std::max(1, options.restarts); ++run) {
    cancel.check("k-means");
    std::seed_seq seq{options.seed, static_cast<unsigned>(run)};
    std::mt19937_64 rng(seq);
    Eigen::MatrixXd C = plusPlusSeed(X, k, rng);
    Eigen::VectorXi labels(n);
    double inertia = std::numeric_limits<double>::infinity();
    int it = 0;
    for (; it < options.max_iterations; ++it) {
      cancel.check("k-means");
      const double now = assign(X, C, labels);
      Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(k, X.cols());
      Eigen::VectorXi count = Eigen::VectorXi::Zero(k);
      for (Eigen::Index i = 0; i < n; ++i) {
        sum.row(labels[i]) += X.row(i);
        ++count[labels[i]];
      }
      for (int c = 0; c < k; ++c) {
        if (count[c] > 0) {
          C.row(c) = sum.row(c) / count[c];
        } else {  // an empty cluster takes the point farthest from its center
          Eigen::VectorXd d(n);
          assign(X, C, labels, &d);
          Eigen::Index far = 0;
          d.maxCoeff(&far);
          C.row(c) = X.row(far);
        }
      }
      const bool done = inertia - now <= options.tolerance * now;
      inertia = now;
      if (done) break;
    }
    const double final_inertia = assign(X, C, labels);
    if (final_inertia < best.inertia) {
      best.centers = C;
      best.labels = labels;
      best.inertia = final_inertia;
      best.iterations = it + 1;
    }
  }
  return best;
}

}  // namespace shape
