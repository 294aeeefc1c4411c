// The spectrum channel: a shape's Laplace–Beltrami eigenvalues compared directly (shape-DNA,
// Reuter, Wolter and Peinecke 2006), beside the bag of features. Not in the SGWS paper
// (docs/design.md "Spectrum channel"). Isometries keep the spectrum, so it is pose-invariant
// like the point signatures, but it sees the whole shape at once where the histograms see
// only how often each local signature occurs.
//
// A shape's vector carries it after the pyramid's partitions: first the number n of terms,
// then log λ_i / i for i = 1..n (λ_0 ≈ 0 left out), multiplied by the channel's weight. Two
// shapes are compared over the terms both have: Σ_{i ≤ min(n_a, n_b)} |t_a,i − t_b,i|, an
// L1 distance of log-eigenvalues weighted by 1/i (the upper spectrum, more sensitive to the
// mesh, counts less).
//
// A surface in c pieces has the eigenvalue 0 c times (a constant on each piece) and otherwise
// the union of its pieces' spectra, so all c zeros are left out: a speck of debris beside a
// body (whose own nonzero eigenvalues lie far up, as it is small) leaves the body's terms as
// they were.
#pragma once

#include <Eigen/Core>

namespace shape {

// Entries the channel adds to a vector for up to `terms` eigenvalues (0 when terms = 0).
inline int spectrumLength(int terms) { return terms > 0 ? terms + 1 : 0; }

// The channel's entries of a shape with these eigenvalues (ascending, λ_0 first), weight w:
// with z = max(1, zeroEigenvalues(eigenvalues)), n = min(terms, eigenvalues − z) terms
// log λ_{z−1+i} / i, the rest 0.
Eigen::VectorXd spectrumEntries(const Eigen::VectorXd& eigenvalues, int terms, double weight);

// The geodesic channel's entries (descriptors/geodesic_spectrum.h: the magnitudes of the
// geodesic distance kernel's eigenvalues, largest first), weight w: the count n =
// min(terms, magnitudes), then w log |μ_i| for i = 1..n, the rest 0 (spectrumLength(terms)
// long, compared by spectrumDistance). Unweighted by i: the kernel's eigenvalues fall off
// fast, and all of the first terms measured useful (docs/design.md "Geodesic channel").
Eigen::VectorXd geodesicEntries(const Eigen::VectorXd& magnitudes, int terms, double weight);

// The distance between two shapes' channel entries (spectrumLength(terms) long each).
double spectrumDistance(const Eigen::Ref<const Eigen::VectorXd>& a,
                        const Eigen::Ref<const Eigen::VectorXd>& b);

}  // namespace shape
