// Conversions between point maps and functional maps (functional_map.h's convention: for
// T: A -> B, C = Φ_Aᵀ M_A Π Φ_B and Π Φ_B ≈ Φ_A C).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "util/cancel.h"

namespace shape {

// T(i) for every row i of phi_a: the row of phi_b nearest to row i of phi_a C (Ovsjanikov et
// al. 2012, §6.1). phi_a is #A by k_A, C k_A by k_B, phi_b #B by k_B (any rows, e.g. samples).
std::vector<int> pointMapOf(const Eigen::MatrixXd& C, const Eigen::MatrixXd& phi_a,
                            const Eigen::MatrixXd& phi_b, const Cancellation& cancel = {});

// The least-squares functional map of a point map given on rows: C minimising
// ‖phi_a C - phi_b(T, :)‖ (phi_a #S by k_A, T of size #S into the rows of phi_b). With every
// vertex and M-orthonormal bases this is Φ_Aᵀ M Π Φ_B up to the mass weighting; on
// well-spread samples it is the fast variant of ZoomOut's step (Magnet et al. 2022).
Eigen::MatrixXd functionalMapOf(const std::vector<int>& T, const Eigen::MatrixXd& phi_a,
                                const Eigen::MatrixXd& phi_b);

}  // namespace shape
