#include "bof/pyramid.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "bof/chi2_sum.h"
#include "bof/spectrum_channel.h"
#include "util/enum_names.h"
#include "util/error.h"
#include "util/parallel.h"

namespace shape {

int pyramidLength(int words, int levels) { return words * ((1 << (levels + 1)) - 1); }

int vectorLength(int words, const PyramidOptions& options) {
  return pyramidLength(words, options.levels) + spectrumLength(options.spectrum) +
         spectrumLength(options.geodesic);
}

std::vector<GlobalBlock> globalBlocks(int words, const PyramidOptions& options) {
  std::vector<GlobalBlock> out;
  Eigen::Index at = pyramidLength(words, options.levels);
  for (int terms : {options.spectrum, options.geodesic})
    if (terms > 0) {
      out.push_back({at, terms});
      at += spectrumLength(terms);
    }
  return out;
}

Eigen::VectorXd buildPyramid(const Eigen::MatrixXd& codes, const Eigen::VectorXd& phi2, int levels,
                             const Eigen::VectorXd* weights) {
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
      for (int p = static_cast<int>(std::floor(lo));
           p < std::min(P, static_cast<int>(std::ceil(hi))); ++p) {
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
                      const Eigen::Ref<const Eigen::VectorXd>& b, HistogramDistance metric,
                      double bound) {
  if (a.size() != b.size())
    throw Error(ErrorCode::kInvalidArgument, "histograms of different lengths");
  switch (metric) {
    case HistogramDistance::kL1:
      return (a - b).cwiseAbs().sum();
    case HistogramDistance::kL2:
      return (a - b).norm();
    case HistogramDistance::kChi2:
      return chi2Sum<8>(a.data(), b.data(), static_cast<size_t>(a.size()), bound);
  }
  return 0;
}

namespace {

// Level l (starting at partition `offset`, P = 2^l partitions) of a against b, the smaller
// of b's two orientations; the reversed one is read in place, partition by partition.
// With bound > 0 (χ²): a value above `bound` may be a partial sum (each orientation's sums
// stop once they pass it; the smaller orientation is exact whenever it is at most `bound`).
double levelDistance(const PyramidRef& a, const PyramidRef& b, int K, int l, int offset,
                     HistogramDistance metric, double bound = 0) {
  const int P = 1 << l;
  const auto al = a.segment(static_cast<Eigen::Index>(offset) * K, P * K);
  const auto bl = b.segment(static_cast<Eigen::Index>(offset) * K, P * K);
  const double d = vectorDistance(al, bl, metric, bound);
  if (P == 1) return d;
  double r = 0;
  if (metric == HistogramDistance::kL2) {
    for (int p = 0; p < P; ++p)
      r += (al.segment(p * K, K) - bl.segment((P - 1 - p) * K, K)).squaredNorm();
    r = std::sqrt(r);
  } else {
    for (int p = 0; p < P; ++p) {
      // What the partitions still to come may add before r passes the bound (0 = no bound:
      // r is at the bound, and what follows decides).
      const double left = bound > 0 ? bound - r : 0;
      const auto ap = al.segment(p * K, K), bp = bl.segment((P - 1 - p) * K, K);
      double v = vectorDistance(ap, bp, metric, left);
      if (left > 0 && v > left) {
        if (r + v > bound) return std::min(d, r + v);  // past the bound: r may be partial
        v = vectorDistance(ap, bp, metric);  // rounding put r + v back at the bound: finish
      }
      r += v;
    }
  }
  return std::min(d, r);
}

void checkLayout(const PyramidRef& a, const PyramidRef& b, int words,
                 const PyramidOptions& options) {
  if (a.size() != vectorLength(words, options) || b.size() != a.size())
    throw Error(ErrorCode::kInvalidArgument, "pyramid vectors do not match the options' layout");
}

// The global channels' part: the spectrum channel's block, then the geodesic channel's (as
// globalBlocks lays them out, without its allocation: this runs for every distance).
double globalPart(const PyramidRef& a, const PyramidRef& b, int words,
                  const PyramidOptions& options) {
  Eigen::Index at = pyramidLength(words, options.levels);
  double d = 0;
  for (int terms : {options.spectrum, options.geodesic}) {
    const Eigen::Index length = spectrumLength(terms);
    if (length > 0) d += spectrumDistance(a.segment(at, length), b.segment(at, length));
    at += length;
  }
  return d;
}

}  // namespace

std::vector<double> levelDistances(const PyramidRef& a, const PyramidRef& b, int words,
                                   const PyramidOptions& options) {
  checkLayout(a, b, words, options);
  std::vector<double> B(options.levels + 1);
  for (int l = 0, offset = 0; l <= options.levels; offset += 1 << l, ++l)
    B[l] = levelDistance(a, b, words, l, offset, options.distance);
  return B;
}

double pyramidDistance(const PyramidRef& a, const PyramidRef& b, int words,
                       const PyramidOptions& options) {
  const PyramidParts parts = pyramidParts(a, b, words, options);
  return parts.histograms + parts.spectrum;
}

namespace {

// The combined level distances; bound as in histogramDistance (0 = none).
double combinedLevels(const PyramidRef& a, const PyramidRef& b, int words,
                      const PyramidOptions& options, double bound) {
  const int L = options.levels;
  if (options.distance != HistogramDistance::kChi2 || options.combine == Combine::kSpm) bound = 0;
  double d = 0;
  for (int l = 0, offset = 0; l <= L; offset += 1 << l, ++l) {
    if (options.combine == Combine::kSingle && l < L) continue;
    // What this level may add before the sum passes the bound (0 = no bound: the sum is at
    // the bound, and what follows decides). Level distances are ≥ 0, so the sum only grows.
    const double left = bound > 0 ? (options.combine == Combine::kSum ? bound - d : bound) : 0;
    double B = levelDistance(a, b, words, l, offset, options.distance, left);
    if (left > 0 && B > left) {
      const double sum = options.combine == Combine::kSum ? d + B : B;
      if (sum > bound) return sum;  // past the bound: may be a partial sum
      B = levelDistance(a, b, words, l, offset, options.distance);  // rounding: finish exactly
    }
    switch (options.combine) {
      case Combine::kSingle:
        d = B;
        break;
      case Combine::kSum:
        d += B;
        break;
      case Combine::kSpm:
        d += l == 0 ? std::ldexp(B, -L) : std::ldexp(B, -(L - l + 1));
        break;
    }
  }
  return d;
}

}  // namespace

double histogramDistance(const PyramidRef& a, const PyramidRef& b, int words,
                         const PyramidOptions& options, double bound) {
  checkLayout(a, b, words, options);
  // A bound of exactly 0 still stops at the first positive partial sum.
  return combinedLevels(a, b, words, options, bound < 0 ? 0 : std::max(bound, 1e-300));
}

PyramidParts pyramidParts(const PyramidRef& a, const PyramidRef& b, int words,
                          const PyramidOptions& options) {
  checkLayout(a, b, words, options);
  const double d = combinedLevels(a, b, words, options, 0);
  PyramidParts parts;
  parts.histograms = d;
  parts.spectrum = globalPart(a, b, words, options);
  return parts;
}

double spectrumPartDistance(const PyramidRef& a, const PyramidRef& b, int words,
                            const PyramidOptions& options) {
  checkLayout(a, b, words, options);
  return globalPart(a, b, words, options);
}

Eigen::MatrixXd distanceMatrix(const std::vector<Eigen::VectorXd>& pyramids, int words,
                               const PyramidOptions& options, const Cancellation& cancel,
                               Eigen::MatrixXd* spectrum_part) {
  const int N = static_cast<int>(pyramids.size());
  Eigen::MatrixXd D = Eigen::MatrixXd::Zero(N, N);
  if (spectrum_part) spectrum_part->setZero(N, N);
  ParallelErrors errors;  // a vector that does not fit the layout, a cancellation
#pragma omp parallel for schedule(dynamic, 8)
  for (int i = 0; i < N; ++i) {
    errors.run([&] {
      cancel.check("the distance matrix");
      for (int j = i + 1; j < N; ++j) {
        const PyramidParts parts = pyramidParts(pyramids[i], pyramids[j], words, options);
        D(i, j) = parts.histograms + parts.spectrum;
        if (spectrum_part) (*spectrum_part)(i, j) = parts.spectrum;
      }
    });
  }
  errors.rethrow();
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < i; ++j) {
      D(i, j) = D(j, i);
      if (spectrum_part) (*spectrum_part)(i, j) = (*spectrum_part)(j, i);
    }
  return D;
}

namespace {
constexpr EnumName<Combine> kCombineNames[] = {
    {Combine::kSingle, "single"}, {Combine::kSum, "sum"}, {Combine::kSpm, "spm"}};
constexpr EnumName<HistogramDistance> kDistanceNames[] = {{HistogramDistance::kL1, "l1"},
                                                          {HistogramDistance::kL2, "l2"},
                                                          {HistogramDistance::kChi2, "chi2"}};
}  // namespace

Combine parseCombine(const std::string& name) {
  return parseEnum(kCombineNames, name, "level combination");
}
HistogramDistance parseHistogramDistance(const std::string& name) {
  return parseEnum(kDistanceNames, name, "distance");
}
const char* combineName(Combine c) { return enumName(kCombineNames, c); }
const char* histogramDistanceName(HistogramDistance d) { return enumName(kDistanceNames, d); }

}  // namespace shape
