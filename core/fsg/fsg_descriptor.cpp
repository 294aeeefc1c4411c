#include "fsg/fsg_descriptor.h"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numeric>

#include "descriptors/spectral_signature.h"
#include "util/error.h"
#include "util/parallel.h"

namespace shape {
namespace {

// Radius queries in the biharmonic embedding without an n x n matrix: vertices sorted by the
// leading coordinate (the largest weight 1/λ_2), a slab of ±radius around the query in it,
// then the squared distance summed coordinate by coordinate with an early exit.
class RadiusSearch {
 public:
  explicit RadiusSearch(const Eigen::MatrixXd& E) : E_(E), order_(E.rows()) {
    std::iota(order_.begin(), order_.end(), 0);
    std::sort(order_.begin(), order_.end(),
              [&](int a, int b) { return E(a, 0) < E(b, 0) || (E(a, 0) == E(b, 0) && a < b); });
    first_.resize(order_.size());
    for (size_t r = 0; r < order_.size(); ++r) first_[r] = E(order_[r], 0);
  }
  // Vertices within radius of vertex i, or the `at_least` nearest when fewer are; ascending
  // by index.
  std::vector<int> query(int i, double radius, int at_least) const {
    std::vector<int> out = query(i, radius);
    const int n = static_cast<int>(E_.rows());
    at_least = std::min(at_least, n);
    if (static_cast<int>(out.size()) >= at_least) return out;
    double r = radius > 0 ? radius : 1e-12;
    while (static_cast<int>(out.size()) < at_least) {
      r *= 1.5;
      out = query(i, r);
    }
    std::vector<std::pair<double, int>> by_distance;
    for (int j : out) by_distance.push_back({(E_.row(i) - E_.row(j)).squaredNorm(), j});
    std::nth_element(by_distance.begin(), by_distance.begin() + (at_least - 1), by_distance.end());
    out.clear();
    for (int k = 0; k < at_least; ++k) out.push_back(by_distance[k].second);
    std::sort(out.begin(), out.end());
    return out;
  }

  // Vertices within radius of vertex i, ascending by index.
  std::vector<int> query(int i, double radius) const {
    const double r2 = radius * radius, x = E_(i, 0);
    auto lo = std::lower_bound(first_.begin(), first_.end(), x - radius);
    auto hi = std::upper_bound(first_.begin(), first_.end(), x + radius);
    std::vector<int> out;
    const int d = static_cast<int>(E_.cols());
    for (auto it = lo; it != hi; ++it) {
      const int j = order_[static_cast<size_t>(it - first_.begin())];
      double s = 0;
      int c = 0;
      for (; c < d && s <= r2; ++c) {
        const double t = E_(i, c) - E_(j, c);
        s += t * t;
      }
      if (s <= r2) out.push_back(j);
    }
    std::sort(out.begin(), out.end());
    return out;
  }

 private:
  const Eigen::MatrixXd& E_;
  std::vector<int> order_;
  std::vector<double> first_;
};

// The HKS options with FSG's time range filled in.
HksOptions featureOptions(const Eigenbasis& basis, const FsgOptions& o) {
  HksOptions h = o.hks;
  if (h.times.empty()) {
    const int j = std::clamp(o.longest_time_eigenvalue, 1, basis.size() - 1);
    const double lmax = basis.values[basis.size() - 1];
    const double lj = std::max(basis.values[j], 1e-12 * lmax);
    const Eigen::VectorXd t =
        logspace(4 * std::log(10.0) / lmax, 4 * std::log(10.0) / lj, std::max(1, h.num_times));
    h.times.assign(t.data(), t.data() + t.size());
  }
  return h;
}

int hksCount(const Eigenbasis& basis, const FsgOptions& o) {
  return static_cast<int>(featureOptions(basis, o).times.size());
}

// Farthest-point (Poisson-disk) samples of the neighbourhood, starting at the centre.
std::vector<int> samplesOf(const Eigen::MatrixXd& S, int centre, const std::vector<int>& nbhd,
                           int max_samples, double min_spacing) {
  std::vector<int> chosen = {centre};
  std::vector<double> d2(nbhd.size(), std::numeric_limits<double>::infinity());
  const double floor2 = min_spacing * min_spacing;
  while (static_cast<int>(chosen.size()) < max_samples) {
    const int last = chosen.back();
    int best = -1;
    double best_d2 = -1;
    for (size_t c = 0; c < nbhd.size(); ++c) {
      const double t = (S.row(nbhd[c]) - S.row(last)).squaredNorm();
      if (t < d2[c]) d2[c] = t;
      if (d2[c] > best_d2) {  // ties keep the lower vertex index (nbhd is ascending)
        best_d2 = d2[c];
        best = nbhd[c];
      }
    }
    if (best < 0 || best_d2 <= 0 || best_d2 < floor2) break;
    chosen.push_back(best);
  }
  return chosen;
}

// One scale's vector for one vertex: [mean | variance | eigenvalues].
void describe(const Eigen::MatrixXd& H, const std::vector<int>& samples, int m, bool separate,
              Eigen::RowVectorXd& out) {
  const int T = static_cast<int>(H.cols()), n = static_cast<int>(samples.size());
  Eigen::MatrixXd X(n, T);
  for (int a = 0; a < n; ++a) X.row(a) = H.row(samples[a]);
  Eigen::RowVectorXd mean = X.colwise().mean();
  Eigen::RowVectorXd var = (X.rowwise() - mean).array().square().colwise().mean();
  const double mmax = mean.cwiseAbs().maxCoeff(), vmax = var.cwiseAbs().maxCoeff();
  const double level = mmax > 0 ? mmax : 1;
  mean /= level;
  if (separate) {
    if (vmax > 0) var /= vmax;
  } else {
    var /= level * level;
  }
  out.segment(0, T) = mean;
  out.segment(T, T) = var;
  out.segment(2 * T, m).setZero();
  if (n < 2) return;
  Eigen::MatrixXd A(n, n);
  for (int a = 0; a < n; ++a) {
    A(a, a) = 0;
    for (int b = a + 1; b < n; ++b) A(a, b) = A(b, a) = (X.row(a) - X.row(b)).norm();
  }
  for (int a = 0; a < n; ++a) A(a, a) = -A.row(a).sum();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(A, Eigen::EigenvaluesOnly);
  if (es.info() != Eigen::Success)
    throw Error(ErrorCode::kNumericalFailure,
                "the eigenvalues of an FSG sample graph did not converge (non-finite HKS "
                "features? check the eigenbasis)");
  Eigen::VectorXd mag = es.eigenvalues().cwiseAbs();
  std::sort(mag.data(), mag.data() + mag.size(), std::greater<double>());
  const double scale = separate ? n : n * level;
  for (int e = 0; e < std::min(m, n); ++e) out[2 * T + e] = mag[e] / scale;
}

}  // namespace

Eigen::MatrixXd biharmonicEmbedding(const Eigenbasis& basis) {
  const double tol = 1e-8 * std::max(1.0, basis.values.cwiseAbs().maxCoeff());
  std::vector<int> keep;
  for (int l = 0; l < basis.size(); ++l)
    if (basis.values[l] > tol) keep.push_back(l);
  if (keep.empty())
    throw Error(ErrorCode::kInvalidArgument,
                "the biharmonic distance needs at least one non-zero eigenvalue");
  Eigen::MatrixXd E(basis.vectors.rows(), static_cast<long>(keep.size()));
  for (size_t c = 0; c < keep.size(); ++c)
    E.col(static_cast<long>(c)) = basis.vectors.col(keep[c]) / basis.values[keep[c]];
  return E;
}

double biharmonicDiameter(const Eigen::MatrixXd& E) {
  int from = 0;
  double best = 0;
  for (int sweep = 0; sweep < 4; ++sweep) {
    Eigen::Index far = 0;
    const double d = std::sqrt((E.rowwise() - E.row(from)).rowwise().squaredNorm().maxCoeff(&far));
    if (d <= best && sweep > 0) break;
    best = std::max(best, d);
    from = static_cast<int>(far);
  }
  return best;
}

std::vector<int> neighbourhood(const Eigen::MatrixXd& E, int i, double radius) {
  if (i < 0 || i >= E.rows())
    throw Error(ErrorCode::kInvalidArgument, "vertex " + std::to_string(i) + " is out of range");
  return RadiusSearch(E).query(i, radius);
}

int fsgDimension(const Eigenbasis& basis, const FsgOptions& o) {
  return static_cast<int>(o.scales.size()) * (2 * hksCount(basis, o) + o.eigenvalues);
}

Eigen::MatrixXd fsgDescriptor(const Eigenbasis& basis, const FsgOptions& o,
                              const Cancellation& cancel) {
  if (o.scales.empty()) throw Error(ErrorCode::kInvalidArgument, "FSG needs at least one scale");
  for (double s : o.scales)
    if (!(s > 0) || s > 1)
      throw Error(ErrorCode::kInvalidArgument,
                  "FSG scales are fractions of the largest biharmonic distance, in (0, 1]");
  if (o.samples < 1 || o.eigenvalues < 1 || o.sampling_dims < 1)
    throw Error(ErrorCode::kInvalidArgument,
                "FSG samples, eigenvalues and sampling_dims must be >= 1");
  const Eigen::MatrixXd E = biharmonicEmbedding(basis);
  const double dmax = biharmonicDiameter(E);
  const Eigen::MatrixXd S = E.leftCols(std::min<long>(o.sampling_dims, E.cols()));
  const Eigen::MatrixXd H = hks(basis, featureOptions(basis, o));
  const int T = static_cast<int>(H.cols()), per = 2 * T + o.eigenvalues;
  const int n = static_cast<int>(E.rows());
  Eigen::MatrixXd out(n, per * static_cast<int>(o.scales.size()));
  const RadiusSearch search(E);
  cancel.check("the FSG descriptor");
  ParallelErrors errors;  // allocations, a cancellation
#pragma omp parallel for schedule(dynamic, 16)
  for (int i = 0; i < n; ++i) {
    errors.run([&] {
      if (i % 32 == 0) cancel.check("the FSG descriptor");  // ~30 ms of work per 32 vertices
      Eigen::RowVectorXd v(per);
      for (size_t k = 0; k < o.scales.size(); ++k) {
        const std::vector<int> nbhd = search.query(i, o.scales[k] * dmax, o.min_neighbourhood);
        const std::vector<int> samples =
            samplesOf(S, i, nbhd, o.samples, 2 * o.sample_radius * dmax);
        describe(H, samples, o.eigenvalues, o.separate_variance_scale, v);
        out.row(i).segment(static_cast<long>(k) * per, per) = v;
      }
    });
  }
  errors.rethrow();
  return out;
}

Eigen::MatrixXd fsgScale(const Eigen::MatrixXd& descriptor, const Eigenbasis& basis,
                         const FsgOptions& o, int scale) {
  const int per = 2 * hksCount(basis, o) + o.eigenvalues;
  if (scale < 0 || scale >= static_cast<int>(o.scales.size()))
    throw Error(ErrorCode::kInvalidArgument, "no scale " + std::to_string(scale));
  return descriptor.middleCols(static_cast<long>(scale) * per, per);
}

}  // namespace shape
