// The orientation-aware operator of Ren, Poulenard, Wonka and Ovsjanikov 2018 ("Continuous and
// orientation-preserving correspondences via functional maps", §4.2): for a function f, the
// derivative of g along the vector field n × ∇f (∇f rotated a quarter turn in the tangent
// plane, n the outward unit normal),
//     O_f(g) = <n × ∇f, ∇g>,
// which an orientation-preserving isometry T carries to itself (C O_f = O_{f∘T} C for the
// pull-back C) and an orientation-reversing one to its negative. Discretised with piecewise
// linear functions: per face t, ∇f_t = Σ_v f_v ∇B_v,t (B the hat functions), and the reduced
// operator (k by k) is
//     O_ij = Σ_t (area_t / 3) (Σ_{u∈t} φ_i(u)) <n_t × ∇f_t, ∇φ_j,t>   ≈ ∫ φ_i <n × ∇f, ∇φ_j>.
// Faces must be oriented consistently (counter-clockwise seen from outside, mesh/mesh.h);
// mirroring a mesh (with its faces re-oriented) negates every O_f.
#pragma once

#include <Eigen/Core>

#include "mesh/mesh.h"

namespace shape {

// Per-face quantities the operators share for one mesh and basis.
struct OrientationFrames {
  Eigen::MatrixXd corner_sum;     // #F by k: (area_t / 3) Σ_{u∈t} φ(u, :)
  Eigen::MatrixXd hat_gradients;  // #F by 9: ∇B of the face's 3 corners (x,y,z each)
  Eigen::MatrixXd normals;        // #F by 3: unit normals
};

// `phi` is #V by k (the basis functions, columns). Degenerate faces contribute nothing.
OrientationFrames orientationFrames(const Mesh& mesh, const Eigen::MatrixXd& phi);

// k by k reduced operator O_f for the per-vertex function f (#V).
Eigen::MatrixXd orientationOperator(const Mesh& mesh, const OrientationFrames& frames,
                                    const Eigen::MatrixXd& phi, const Eigen::VectorXd& f);

}  // namespace shape
