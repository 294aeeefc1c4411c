// Wave kernel signature (Aubry, Schlickewei, Cremers 2011; SPEC §2):
// WKS(j, e) = Σ_l exp(-(e - log λ_l)² / 2σ²) φ_l(j)² / C_e, C_e = Σ_l exp(-(e - log λ_l)² / 2σ²),
// over the non-zero eigenvalues.
#pragma once

#include <Eigen/Core>

#include "spectral/eigenbasis.h"

namespace shape {

struct WksOptions {
  int num_energies = 100;        // log-energies uniformly spaced in [log λ_2, log λ_k / 1.02]
  double variance_factor = 6.0;  // σ = variance_factor × (e_2 - e_1), the energy increment
};

// #V by num_energies.
Eigen::MatrixXd wks(const Eigenbasis& basis, const WksOptions& options = {});

}  // namespace shape
