#include "descriptors/hks.h"

#include <cmath>

#include "descriptors/spectral_signature.h"
#include "util/error.h"

namespace shape {

Eigen::VectorXd hksTimes(const Eigenbasis& basis, const HksOptions& options) {
  if (!options.times.empty())
    return Eigen::Map<const Eigen::VectorXd>(options.times.data(),
                                             static_cast<Eigen::Index>(options.times.size()));
  if (options.num_times < 1) throw Error(ErrorCode::kInvalidArgument, "HKS needs >= 1 time");
  const double lk = basis.values[basis.size() - 1];
  const double l2 = firstNonZeroEigenvalue(basis);
  return logspace(4 * std::log(10.0) / lk, 4 * std::log(10.0) / l2, options.num_times);
}

Eigen::MatrixXd hks(const Eigenbasis& basis, const HksOptions& options) {
  const Eigen::VectorXd t = hksTimes(basis, options);
  const int zeros = zeroEigenvalues(basis.values);  // the constants carry no signature
  Eigen::MatrixXd K(basis.size(), t.size());
  for (int l = 0; l < basis.size(); ++l)
    for (Eigen::Index c = 0; c < t.size(); ++c)
      K(l, c) = l >= zeros ? std::exp(-t[c] * basis.values[l]) : 0.0;
  Eigen::MatrixXd sig = kernelSignature(basis, K);
  if (options.scaled) {
    for (Eigen::Index c = 0; c < t.size(); ++c) {
      const double trace = (-t[c] * basis.values.array()).exp().sum();
      sig.col(c) /= trace;
    }
  }
  return sig;
}

}  // namespace shape
