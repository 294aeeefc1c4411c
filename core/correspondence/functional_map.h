// The functional map between two shapes from descriptor functions (Ovsjanikov et al. 2012),
// with the regularisers of Nogneng & Ovsjanikov 2017 and Ren et al. 2018.
//
// Convention: for a point map T: A -> B the functional map is the pull-back of functions,
// C = Φ_Aᵀ M_A Π Φ_B (k_A by k_B, Π_{i,T(i)} = 1), so a function on B with coefficients b
// becomes the function on A with coefficients C b, and Π Φ_B ≈ Φ_A C.
//
// C minimises the quadratic energy (each term normalised as its comment says)
//   w_d ‖C F_B - F_A‖²                         descriptor preservation (F = Φᵀ M descriptors)
// + w_l Σ_ij C_ij² ((λ^A_i - λ^B_j) / λ_max)²  Laplacian commutativity
// + w_c Σ_f ‖C D^B_f - D^A_f C‖²               descriptor commutativity (D_f = Φᵀ M diag(f) Φ)
// + w_o Σ_f ‖C O^B_f - s O^A_f C‖²             orientation (orientation_operator.h), s = +1
//                                              for orientation-preserving maps, -1 reversing
// solved exactly (its normal equations, a k_A k_B square system).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "correspondence/orientation_operator.h"
#include "mesh/mesh.h"
#include "spectral/eigenbasis.h"
#include "util/cancel.h"

namespace shape {

struct FunctionalMapOptions {
  int k = 30;                      // eigenfunctions of each shape in the solved map
  double descriptor_weight = 1.0;  // w_d (descriptors normalised to unit L2 norm on the surface)
  double laplacian_weight = 1e-2;  // w_l, on eigenvalue gaps relative to the larger λ_k
  double commutativity_weight = 1e-1;  // w_c, each D_f scaled to unit Frobenius norm
  double orientation_weight = 1e-1;    // w_o, each O_f scaled to unit Frobenius norm; 0 = off
  int operator_functions = 20;         // descriptor columns (evenly spread) that get operators
  bool orientation_reversing = false;  // s = -1: look for a map that mirrors
};

// One shape's descriptors in its reduced basis.
struct ReducedDescriptors {
  Eigen::MatrixXd coefficients;                 // k by d: Φᵀ M F (F with unit-norm columns)
  std::vector<Eigen::MatrixXd> multiplication;  // k by k each: D_f
  std::vector<Eigen::MatrixXd> orientation;     // k by k each: O_f (empty when w_o = 0)
  Eigen::VectorXd eigenvalues;                  // the k eigenvalues
};

// F is #V by d (the same descriptor definition on both shapes). Uses the first
// min(options.k, basis.size()) eigenpairs.
ReducedDescriptors reduceDescriptors(const Mesh& mesh, const Eigenbasis& basis,
                                     const Eigen::MatrixXd& descriptors,
                                     const FunctionalMapOptions& options);

// C (k_A by k_B) minimising the energy above. Throws Error(kInvalidArgument) when the
// descriptor counts differ, Error(kNumericalFailure) when the system cannot be solved.
Eigen::MatrixXd solveFunctionalMap(const ReducedDescriptors& a, const ReducedDescriptors& b,
                                   const FunctionalMapOptions& options,
                                   const Cancellation& cancel = {});

// How well C commutes with the orientation operators, in [-1, 1]: (r - p) / (r + p) with
// p = Σ_f ‖C O^B_f - O^A_f C‖ and r = Σ_f ‖C O^B_f + O^A_f C‖. Near +1 for an
// orientation-preserving map, near -1 for a reversing one (a left-right flip of a
// bilaterally symmetric shape, or a map onto a mirror image).
double orientationAgreement(const Eigen::MatrixXd& C, const std::vector<Eigen::MatrixXd>& ops_a,
                            const std::vector<Eigen::MatrixXd>& ops_b);

}  // namespace shape
