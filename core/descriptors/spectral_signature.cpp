#include "descriptors/spectral_signature.h"

#include <cmath>

#include "util/error.h"

namespace shape {

Eigen::MatrixXd kernelSignature(const Eigenbasis& basis, const Eigen::MatrixXd& K) {
  const Eigen::Index k = K.rows();
  return basis.vectors.leftCols(k).array().square().matrix() * K;
}

Eigen::VectorXd logspace(double a, double b, int n) {
  Eigen::VectorXd v(n);
  if (n == 1) {
    v[0] = a;
    return v;
  }
  const double la = std::log(a), lb = std::log(b);
  for (int i = 0; i < n; ++i) v[i] = std::exp(la + (lb - la) * i / (n - 1));
  return v;
}

}  // namespace shape
