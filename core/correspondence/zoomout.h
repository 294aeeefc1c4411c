// ZoomOut spectral upsampling (Melzi, Ren, Rodolà, Sharma, Wonka, Ovsjanikov 2019): from a
// k0 by k0 functional map, alternate a point map and the functional map of that point map
// one band larger, up to k_end. Run on farthest-point samples of both shapes (the fast
// variant of Magnet et al. 2022), so a step costs #samples², not #V².
#pragma once

#include <Eigen/Core>
#include <vector>

#include "util/cancel.h"

namespace shape {

struct ZoomOutOptions {
  bool enabled = true;  // false: the point map of the initial map, unrefined
  int k_end = 100;      // final basis size (capped at both bases')
  int step = 1;         // basis functions added per iteration (the paper's 1)
};

// The refined k_end by k_end map. phi_a, phi_b: rows at the samples of A and B (#S by >= k_end
// columns); C0 is k0 by k0 (k0 <= k_end).
Eigen::MatrixXd zoomOut(const Eigen::MatrixXd& C0, const Eigen::MatrixXd& phi_a,
                        const Eigen::MatrixXd& phi_b, const ZoomOutOptions& options,
                        const Cancellation& cancel = {});

}  // namespace shape
