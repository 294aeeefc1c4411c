#include "bof/spectrum_channel.h"

#include <algorithm>
#include <cmath>

#include "spectral/eigenbasis.h"

namespace shape {

Eigen::VectorXd spectrumEntries(const Eigen::VectorXd& eigenvalues, int terms, double weight) {
  Eigen::VectorXd out = Eigen::VectorXd::Zero(spectrumLength(terms));
  if (terms <= 0) return out;
  // One zero per connected piece; entry i reads eigenvalue skip + i.
  const int skip = std::max(zeroEigenvalues(eigenvalues), 1) - 1;
  const int n = std::clamp(static_cast<int>(eigenvalues.size()) - 1 - skip, 0, terms);
  out[0] = n;
  // Past the zeros every eigenvalue is above 1e-8 of the largest, so each log is finite.
  for (int i = 1; i <= n; ++i) out[i] = weight * std::log(eigenvalues[skip + i]) / i;
  return out;
}

Eigen::VectorXd geodesicEntries(const Eigen::VectorXd& magnitudes, int terms, double weight) {
  Eigen::VectorXd out = Eigen::VectorXd::Zero(spectrumLength(terms));
  if (terms <= 0) return out;
  const int n = std::min(terms, static_cast<int>(magnitudes.size()));
  out[0] = n;
  for (int i = 1; i <= n; ++i) out[i] = weight * std::log(std::max(magnitudes[i - 1], 1e-300));
  return out;
}

double spectrumDistance(const Eigen::Ref<const Eigen::VectorXd>& a,
                        const Eigen::Ref<const Eigen::VectorXd>& b) {
  if (a.size() == 0 || b.size() != a.size()) return 0;
  // The counts are this code's own, but a vector read back from disk is checked anyway.
  const double count = std::min({a[0], b[0], static_cast<double>(a.size() - 1)});
  if (!(count >= 1)) return 0;
  const auto n = static_cast<Eigen::Index>(count);
  return (a.segment(1, n) - b.segment(1, n)).cwiseAbs().sum();
}

}  // namespace shape
