// Heat kernel signature (Sun, Ovsjanikov, Guibas 2009; SPEC §2):
// HKS(j, t) = Σ_l exp(-t λ_l) φ_l(j)², the constant pair(s) (λ ≈ 0) skipped.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "spectral/eigenbasis.h"

namespace shape {

struct HksOptions {
  int num_times = 100;        // log-spaced times from 4 ln10 / λ_k to 4 ln10 / λ_2
  bool scaled = false;        // divide each time's column by the heat trace Σ_l exp(-t λ_l)
  std::vector<double> times;  // explicit times; when non-empty they replace num_times
};

// The times HKS uses on this basis (ascending).
Eigen::VectorXd hksTimes(const Eigenbasis& basis, const HksOptions& options = {});

// #V by #times.
Eigen::MatrixXd hks(const Eigenbasis& basis, const HksOptions& options = {});

}  // namespace shape
