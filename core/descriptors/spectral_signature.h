// The form every point signature here shares (SPEC §2): sig(j)_c = Σ_l K(λ_l)_c φ_l(j)².
#pragma once

#include <Eigen/Core>

#include "spectral/eigenbasis.h"

namespace shape {

// #V by d signature from a k by d matrix of kernel values K(l, c) = K_c(λ_l), over the first
// K.rows() eigenpairs of `basis` (so a caller skips the constant pair by zeroing its row).
Eigen::MatrixXd kernelSignature(const Eigenbasis& basis, const Eigen::MatrixXd& K);

// n log-spaced values from a to b inclusive (a, b > 0); n = 1 gives {a}.
Eigen::VectorXd logspace(double a, double b, int n);

}  // namespace shape
