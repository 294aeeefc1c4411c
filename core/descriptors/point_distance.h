// Distances between two point signatures.
#pragma once

#include <Eigen/Core>

namespace shape {

// χ² distance of the paper's eq. 19: Σ_k (a_k - b_k)² / (|a_k| + |b_k|), terms with a zero
// denominator skipped. Symmetric, zero iff a = b, for non-negative signatures.
double chi2Distance(const Eigen::Ref<const Eigen::VectorXd>& a,
                    const Eigen::Ref<const Eigen::VectorXd>& b);

}  // namespace shape
