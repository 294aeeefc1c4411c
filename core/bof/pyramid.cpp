#include "bof/pyramid.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "util/error.h"

namespace shape {

int pyramidLength(int words, int levels) { return words * ((1 << (levels + 1)) - 1); }

Eigen::VectorXd buildPyramid(const Eigen::MatrixXd& codes, const Eigen::VectorXd& phi2,
                             int levels, const Eigen::VectorXd* weights) {
  if (levels < 0 || levels > 10)
    throw Error(ErrorCode::kInvalidArgument, "pyramid levels must be in 0..10");
  const int n = static_cast<int>(codes.rows()), K = static_cast<int>(codes.cols());
  if (phi2.size() != n) throw Error(ErrorCode::kInvalidArgument, "φ_2 and codes differ in size");
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return phi2[a] < phi2[b]; });
  Eigen::VectorXd out = Eigen::VectorXd::Zero(pyramidLength(K, levels));
  int offset = 0;
  for (int l = 0; l <= levels; ++l) {
    const int P = 1 << l;
    for (int r = 0; r < n; ++r) {
      const int v = order[r];
      const double w = weights ? (*weights)[v] : 1.0;
      const double lo = double(r) * P / n, hi = double(r + 1) * P / n;
      for (int p = static_cast<int>(std::floor(lo)); p < std::min(P, static_cast<int>(std::ceil(hi))); ++p) {
        const double overlap = std::min(hi, p + 1.0) - std::max(lo, double(p));
        if (overlap <= 0) continue;
        out.segment((offset + p) * K, K) += (w * overlap / (hi - lo)) * codes.row(v).transpose();
      }
    }
    for (int p = 0; p < P; ++p) {
      auto part = out.segment((offset + p) * K, K);
      const double s = part.sum();
      if (s > 0) part /= s;
    }
    offset += P;
  }
  if (levels >= 1) {
    const double norm = out.norm();
    if (norm > 0) out /= norm;
  }
  return out;
}

double vectorDistance(const Eigen::Ref<const Eigen::VectorXd>& a,
                      const Eigen::Ref<const Eigen::VectorXd>& b, HistogramDistance metric) {
  switch (metric) {
    case HistogramDistance::kL1: return (a - b).cwiseAbs().sum();
    case HistogramDistance::kL2: return (a - b).norm();
    case HistogramDistance::kChi2: {
      double d = 0;
      for (Eigen::Index i = 0; i < a.size(); ++i) {
        const double s = a[i] + b[i];
        if (s > 0) d += (a[i] - b[i]) * (a[i] - b[i]) / s;
      }
      return d;
    }
  }
  return 0;
}

std::vector<double> levelDistances(const Eigen::VectorXd& a, const Eigen::VectorXd& b,
                                   int words, const PyramidOptions& options) {
  const int K = words;
  if (a.size() != pyramidLength(K, options.levels) || b.size() != a.size())
    throw Error(ErrorCode::kInvalidArgument, "pyramid vectors do not match the options' layout");
  std::vector<double> B(options.levels + 1);
  Eigen::VectorXd rev;
  int offset = 0;
  for (int l = 0; l <= options.levels; ++l) {
    const int P = 1 << l;
    const auto al = a.segment(offset * K, P * K), bl = b.segment(offset * K, P * K);
    double d = vectorDistance(al, bl, options.distance);
    if (P > 1) {
      rev.resize(P * K);
      for (int p = 0; p < P; ++p) rev.segment(p * K, K) = bl.segment((P - 1 - p) * K, K);
      d = std::min(d, vectorDistance(al, rev, options.distance));
    }
    B[l] = d;
    offset += P;
  }
  return B;
}

double pyramidDistance(const Eigen::VectorXd& a, const Eigen::VectorXd& b, int words,
                       const PyramidOptions& options) {
  const std::vector<double> B = levelDistances(a, b, words, options);
  const int L = options.levels;
  switch (options.combine) {
    case Combine::kSingle: return B[L];
    case Combine::kSum: return std::accumulate(B.begin(), B.end(), 0.0);
    case Combine::kSpm: {
      double d = std::ldexp(B[0], -L);
      for (int l = 1; l <= L; ++l) d += std::ldexp(B[l], -(L - l + 1));
      return d;
    }
  }
  return B[L];
}

Combine parseCombine(const std::string& name) {
  if (name == "single") return Combine::kSingle;
  if (name == "sum") return Combine::kSum;
  if (name == "spm") return Combine::kSpm;
  throw Error(ErrorCode::kInvalidArgument, "unknown level combination '" + name +
                                               "' (use single, sum or spm)");
}

HistogramDistance parseHistogramDistance(const std::string& name) {
  if (name == "l1") return HistogramDistance::kL1;
  if (name == "l2") return HistogramDistance::kL2;
  if (name == "chi2") return HistogramDistance::kChi2;
  throw Error(ErrorCode::kInvalidArgument, "unknown distance '" + name + "' (use l1, l2 or chi2)");
}

const char* combineName(Combine c) {
  switch (c) {
    case Combine::kSingle: return "single";
    case Combine::kSum: return "sum";
    case Combine::kSpm: return "spm";
  }
  return "spm";
}

const char* histogramDistanceName(HistogramDistance d) {
  switch (d) {
    case HistogramDistance::kL1: return "l1";
    case HistogramDistance::kL2: return "l2";
    case HistogramDistance::kChi2: return "chi2";
  }
  return "l2";
}

}  // namespace shape
