#include "descriptors/wks.h"

#include <cmath>

#include "descriptors/spectral_signature.h"
#include "util/error.h"

namespace shape {

Eigen::MatrixXd wks(const Eigenbasis& basis, const WksOptions& options) {
  const int ne = options.num_energies;
  if (ne < 2) throw Error(ErrorCode::kInvalidArgument, "WKS needs at least 2 energies");
  const double lk = basis.values[basis.size() - 1];
  const double e_min = std::log(firstNonZeroEigenvalue(basis));
  const double e_max = std::log(lk) / 1.02;
  if (!(e_max > e_min))
    throw Error(ErrorCode::kNumericalFailure,
                "WKS energy range is empty (too few eigenpairs: increase k)");
  const double delta = (e_max - e_min) / (ne - 1);
  const double sigma = options.variance_factor * delta;
  const int zeros = zeroEigenvalues(basis.values);  // the constants carry no signature
  Eigen::MatrixXd K = Eigen::MatrixXd::Zero(basis.size(), ne);
  for (int c = 0; c < ne; ++c) {
    const double e = e_min + delta * c;
    for (int l = zeros; l < basis.size(); ++l) {
      const double d = e - std::log(basis.values[l]);
      K(l, c) = std::exp(-d * d / (2 * sigma * sigma));
    }
    K.col(c) /= K.col(c).sum();
  }
  return kernelSignature(basis, K);
}

}  // namespace shape
