// Scale-invariant heat kernel signature (Bronstein & Kokkinos 2010; SPEC §2): HKS sampled at
// t = t0 α^τ, h(τ) = log HKS, discrete derivative in τ, magnitude of its DFT, the first
// frequencies kept. A uniform scaling shifts h in τ, which the DFT magnitude ignores.
#pragma once

#include <Eigen/Core>

#include "spectral/eigenbasis.h"

namespace shape {

struct SihksOptions {
  double t0 = 0.01;            // smallest time (unit-area mesh)
  double alpha = 2.0;          // logarithmic base of the time sampling
  double tau_max = 15.0;       // τ runs from 0 to tau_max ...
  double tau_step = 1.0 / 16;  // ... in these steps (241 samples with the defaults)
  int num_frequencies = 6;     // DFT magnitudes kept, from frequency 0
};

// #V by num_frequencies. The HKS inside includes the constant pair, so log HKS stays finite
// at large t (SPEC leaves this open; Bronstein & Kokkinos sum over all eigenpairs).
Eigen::MatrixXd sihks(const Eigenbasis& basis, const SihksOptions& options = {});

}  // namespace shape
