// The multi-scale feature structural graph (FSG) descriptor of Xia & Hao (SPEC §6), from
// an eigenbasis alone (so it is intrinsic: invariant to rigid motion, and to scale on the
// unit-area mesh, and to the order of the vertices).
//
// For a vertex i and a scale s:
//   1. the neighbourhood N_s(i) = { j : D(i,j) <= s · D_max }, D the biharmonic distance
//      (paper eq. 1, SPEC §6) and D_max the shape's largest one, widened to the
//      `min_neighbourhood` nearest vertices when it holds fewer;
//   2. Poisson-disk samples of N_s(i): farthest-point sampling from i itself, in the
//      biharmonic embedding, stopping at `samples` points or when no vertex is 2r from the
//      chosen ones (every accepted sample is at least 2r from every other, the Poisson-disk
//      condition); deterministic, so no seed and no dependence on vertex order;
//   3. part one (eq. 4): the mean and the variance of the samples' HKS vectors, each scaled
//      to L∞ norm 1;
//   4. part two: the eigenvalues of A (A_ab = d_ab for a != b, A_aa = -Σ_b d_ab, d the
//      Euclidean distance between the samples' HKS vectors; SPEC's correction of eq. 5).
//      A is minus a graph Laplacian, so its eigenvalues are <= 0: the `eigenvalues` largest
//      magnitudes, sorted descending and divided by the sample count, zero padded.
// Per scale the vector is [mean (T) | variance (T) | eigenvalues (m)], T HKS times; the
// scales are concatenated in order.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "descriptors/hks.h"
#include "spectral/eigenbasis.h"
#include "util/cancel.h"

namespace shape {

struct FsgOptions {
  std::vector<double> scales = {0.05, 0.25};  // neighbourhood radii, fractions of D_max
  int samples = 24;                           // Poisson-disk samples per neighbourhood (at most)
  // A neighbourhood holding fewer vertices than this is widened to this many nearest
  // vertices (in biharmonic distance). On coarse meshes s = 0.05 D_max holds ~7 vertices,
  // too few for a variance or a graph that survive noise (docs/design.md).
  int min_neighbourhood = 24;
  double sample_radius = 0;  // r: samples at least 2r apart, as a fraction of D_max
                             // (0 = no floor; the spacing then follows from `samples`)
  int eigenvalues = 8;       // m: leading eigenvalues of the sample graph kept
  int sampling_dims = 8;     // leading biharmonic coordinates used to space the samples
  // true: the paper's eq. 4, the variance scaled to L∞ norm 1 on its own. false: the
  // variance divided by the square of the mean's L∞ norm and the eigenvalues by that norm,
  // so both stay relative to the features' level (more stable under noise, worse
  // correspondences; docs/design.md).
  bool separate_variance_scale = true;
  // The samples' HKS times run from 4 ln10 / λ_max up to 4 ln10 / λ_j with j =
  // `longest_time_eigenvalue` (index in the ascending spectrum, the constant pair at 0;
  // 1 = λ_2, SPEC §2's range). Larger j keeps only the shorter, more local times; with
  // neighbourhoods widened to min_neighbourhood it measured no better (docs/design.md).
  int longest_time_eigenvalue = 1;
  HksOptions hks = [] {  // the samples' features: scaled HKS at 16 log-spaced times
    HksOptions h;
    h.num_times = 16;
    h.scaled = true;
    return h;
  }();
};

// Columns φ_l / λ_l for every eigenpair with λ_l > 0 (the constant pairs dropped), so that
// the biharmonic distance is the Euclidean distance between rows (#V by k').
Eigen::MatrixXd biharmonicEmbedding(const Eigenbasis& basis);

// The largest biharmonic distance, by repeated farthest-point sweeps (exact on every shape
// tried; a lower bound in general).
double biharmonicDiameter(const Eigen::MatrixXd& embedding);

// Vertices within `radius` of vertex i in the embedding (i included), ascending, by the
// radius search fsgDescriptor uses.
std::vector<int> neighbourhood(const Eigen::MatrixXd& embedding, int i, double radius);

// Dimension of the descriptor for the options (per scale: 2T + m, times the scales).
int fsgDimension(const Eigenbasis& basis, const FsgOptions& options);

// #V by fsgDimension: the descriptor of every vertex at every scale (OpenMP over vertices).
// Throws Error(kInvalidArgument) for bad options, Error(kCancelled) once `cancel` fires
// (checked every 32 vertices).
Eigen::MatrixXd fsgDescriptor(const Eigenbasis& basis, const FsgOptions& options = {},
                              const Cancellation& cancel = {});

// The columns of scale number `scale` (0-based) of a descriptor matrix.
Eigen::MatrixXd fsgScale(const Eigen::MatrixXd& descriptor, const Eigenbasis& basis,
                         const FsgOptions& options, int scale);

}  // namespace shape
