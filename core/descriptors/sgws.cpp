#include "descriptors/sgws.h"

#include <cmath>

#include "descriptors/spectral_signature.h"
#include "util/error.h"

namespace shape {
namespace {

// One column of the signature: the scaling function (scale < 0) or a wavelet at a scale.
struct Column {
  double scale;  // < 0 for S
};

std::vector<Column> columns(double lambda_max, const SgwsOptions& options) {
  if (options.resolution < 1 || options.resolution > 12)
    throw Error(ErrorCode::kInvalidArgument, "SGWS resolution R must be in 1..12");
  std::vector<Column> cols;
  for (int L = 1; L <= options.resolution; ++L) {
    std::vector<Column> level{{-1.0}};
    for (double t : sgwsScales(L, lambda_max, options)) level.push_back({t});
    for (const Column& c : level) {
      if (options.drop_duplicates) {
        bool seen = false;
        for (const Column& d : cols)
          seen = seen || (c.scale < 0 && d.scale < 0) ||
                 (c.scale > 0 && std::abs(d.scale - c.scale) <= 1e-12 * c.scale);
        if (seen) continue;
      }
      cols.push_back(c);
    }
  }
  return cols;
}

}  // namespace

double sgwsWavelet(double x) {
  if (x < 1) return x * x;
  if (x <= 2) return -5 + 11 * x - 6 * x * x + x * x * x;
  return 4 / (x * x);
}

double sgwsGamma() { return 1 + 2 / (3 * std::sqrt(3.0)); }

double sgwsScaling(double lambda, double lambda_min) {
  const double r = lambda / (0.6 * lambda_min);
  return sgwsGamma() * std::exp(-r * r * r * r);
}

std::vector<double> sgwsScales(int level, double lambda_max, const SgwsOptions& options) {
  if (level < 1) throw Error(ErrorCode::kInvalidArgument, "SGWS level must be >= 1");
  const double lambda_min = lambda_max / options.lambda_min_ratio;
  const double t1 = 2 / lambda_min;
  const double tL = options.scales == SgwsScales::kPaper ? 2 / lambda_max : 1 / lambda_max;
  if (level == 1) return {options.scales == SgwsScales::kPaper ? t1 : tL};
  std::vector<double> t(level);
  for (int i = 0; i < level; ++i)
    t[i] = std::exp(std::log(t1) + (std::log(tL) - std::log(t1)) * i / (level - 1));
  return t;
}

int sgwsDimension(const SgwsOptions& options) {
  return static_cast<int>(columns(1.0, options).size());
}

Eigen::MatrixXd sgws(const Eigenbasis& basis, const SgwsOptions& options) {
  const double lambda_max = basis.values[basis.size() - 1];
  if (!(lambda_max > 0))
    throw Error(ErrorCode::kNumericalFailure, "SGWS needs a positive largest eigenvalue");
  const double lambda_min = lambda_max / options.lambda_min_ratio;
  const std::vector<Column> cols = columns(lambda_max, options);
  Eigen::MatrixXd K(basis.size(), static_cast<Eigen::Index>(cols.size()));
  for (size_t c = 0; c < cols.size(); ++c)
    for (int l = 0; l < basis.size(); ++l) {
      const double lam = std::max(basis.values[l], 0.0);
      K(l, static_cast<Eigen::Index>(c)) =
          cols[c].scale < 0 ? sgwsScaling(lam, lambda_min) : sgwsWavelet(cols[c].scale * lam);
    }
  return kernelSignature(basis, K);
}

}  // namespace shape
