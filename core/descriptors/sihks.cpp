#include "descriptors/sihks.h"

#include <cmath>
#include <complex>

#include "descriptors/spectral_signature.h"
#include "util/error.h"

namespace shape {

Eigen::MatrixXd sihks(const Eigenbasis& basis, const SihksOptions& options) {
  const int nt = static_cast<int>(std::floor(options.tau_max / options.tau_step + 1e-9)) + 1;
  if (nt < 3 || options.num_frequencies < 1 || options.num_frequencies > nt - 1)
    throw Error(ErrorCode::kInvalidArgument,
                "SIHKS needs at least 3 time samples and 1..(samples-1) frequencies");
  Eigen::MatrixXd K(basis.size(), nt);
  for (int c = 0; c < nt; ++c) {
    const double t = options.t0 * std::pow(options.alpha, c * options.tau_step);
    K.col(c) = (-t * basis.values.array().max(0.0)).exp().matrix();
  }
  const Eigen::MatrixXd h = kernelSignature(basis, K).array().max(1e-300).log().matrix();
  const int nd = nt - 1;  // samples of the derivative
  const Eigen::MatrixXd dh = h.rightCols(nd) - h.leftCols(nd);
  const int nf = options.num_frequencies;
  // DFT of each row, only the kept frequencies: a #V by nd times nd by nf product for the
  // real and imaginary parts.
  Eigen::MatrixXd Cos(nd, nf), Sin(nd, nf);
  for (int s = 0; s < nd; ++s)
    for (int f = 0; f < nf; ++f) {
      const double a = -2 * M_PI * f * s / nd;
      Cos(s, f) = std::cos(a);
      Sin(s, f) = std::sin(a);
    }
  const Eigen::MatrixXd re = dh * Cos, im = dh * Sin;
  return (re.array().square() + im.array().square()).sqrt().matrix();
}

}  // namespace shape
