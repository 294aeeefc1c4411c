// Intrinsic spatial pyramid matching (ISPM, SPEC §4): histograms of codes over partitions of
// the surface by rank quantiles of φ_2, and the flip-aware distance between two pyramids.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "util/cancel.h"

namespace shape {

enum class Combine {
  kSingle,  // the finest level L alone
  kSum,     // Σ_l B_l
  kSpm,     // spatial-pyramid weights: 2^-L B_0 + Σ_{l=1..L} 2^-(L-l+1) B_l
};

enum class HistogramDistance { kL1, kL2, kChi2 };

struct PyramidOptions {
  int levels = 0;  // L: levels 0..L, 2^l partitions each
  Combine combine = Combine::kSpm;
  HistogramDistance distance = HistogramDistance::kL2;  // the per-level metric (SPEC: L2)
  // Eigenvalue terms of the spectrum channel after the partitions (bof/spectrum_channel.h);
  // 0 = none (SPEC's method).
  int spectrum = 0;
  // Terms of the geodesic channel after the spectrum channel's (bof/spectrum_channel.h,
  // geodesicEntries); 0 = none.
  int geodesic = 0;
  // At training each global channel is weighted so that its mean distance is this fraction
  // of one descriptor channel's (bof/fused_pyramid.h, calibrateChannelWeights).
  double global_weight = 1;
};

// Layout of a pyramid vector: level 0 (1 partition), level 1 (2), ..., level L (2^L); each
// partition `words` entries. Length words * (2^(L+1) - 1).
int pyramidLength(int words, int levels);

// A shape's whole vector: the pyramid, then the spectrum channel's entries and the geodesic
// channel's when it has them (the global channels).
int vectorLength(int words, const PyramidOptions& options);

// The global channels a vector has, in its order (spectrum, then geodesic): where each block
// (a count, then its terms) starts, and its terms.
struct GlobalBlock {
  Eigen::Index start = 0;
  int terms = 0;
};
std::vector<GlobalBlock> globalBlocks(int words, const PyramidOptions& options);

// A shape's vector wherever it is kept: an Eigen::VectorXd or an index's row (no copy).
using PyramidRef = Eigen::Ref<const Eigen::VectorXd>;

// Builds the pyramid of one shape from its #V by words codes and φ_2 (#V). Vertices are
// ranked by φ_2 (ties by index); the rank interval [r, r+1) of each vertex is spread over
// the partitions it overlaps in proportion, so partitions hold exactly #V / 2^l vertices and
// negating φ_2 maps partition p to 2^l - 1 - p exactly. `weights` (optional, #V) weights each
// vertex's codes (area weighting). Each partition's histogram is L1-normalized; with
// levels >= 1 the whole vector is then L2-normalized (SPEC §4); with levels = 0 it stays the
// L1-normalized bag of features (SPEC §3).
Eigen::VectorXd buildPyramid(const Eigen::MatrixXd& codes, const Eigen::VectorXd& phi2, int levels,
                             const Eigen::VectorXd* weights = nullptr);

// B_l for l = 0..levels: the chosen metric between level l of a and b, the smaller of the two
// orientations of b's partitions (level 0 has one).
std::vector<double> levelDistances(const PyramidRef& a, const PyramidRef& b, int words,
                                   const PyramidOptions& options);

// The global channels' distance: the spectrum channel's plus the geodesic channel's
// (bof/spectrum_channel.h; 0 without them).
double spectrumPartDistance(const PyramidRef& a, const PyramidRef& b, int words,
                            const PyramidOptions& options);

// The combined distance of levelDistances(), plus spectrumPartDistance().
double pyramidDistance(const PyramidRef& a, const PyramidRef& b, int words,
                       const PyramidOptions& options);

// pyramidDistance in its two parts, in one pass: it is histograms + spectrum.
struct PyramidParts {
  double histograms = 0;  // the combined level distances
  double spectrum = 0;    // spectrumPartDistance(): both global channels
};
PyramidParts pyramidParts(const PyramidRef& a, const PyramidRef& b, int words,
                          const PyramidOptions& options);

// PyramidParts::histograms alone. With bound ≥ 0 it may stop once it knows the value exceeds
// `bound` (χ² summed level by level; other metrics and the spm combination always finish)
// and then returns a partial sum above `bound`; a value at most `bound` is the exact one,
// bit for bit.
double histogramDistance(const PyramidRef& a, const PyramidRef& b, int words,
                         const PyramidOptions& options, double bound = -1);

// N by N distances between pyramid vectors (symmetric, zero diagonal), rows in parallel; with
// `spectrum_part`, also the spectrum channel's part of each (same pass).
// Throws Error(kInvalidArgument) when a vector does not fit the layout, Error(kCancelled) once
// `cancel` fires (checked per row).
Eigen::MatrixXd distanceMatrix(const std::vector<Eigen::VectorXd>& pyramids, int words,
                               const PyramidOptions& options, const Cancellation& cancel = {},
                               Eigen::MatrixXd* spectrum_part = nullptr);

// Distance between two vectors in the chosen metric (χ²: Σ (a-b)²/(a+b), zero terms skipped).
// With bound > 0 and χ², a sum above `bound` may be returned before it is complete.
double vectorDistance(const Eigen::Ref<const Eigen::VectorXd>& a,
                      const Eigen::Ref<const Eigen::VectorXd>& b, HistogramDistance metric,
                      double bound = 0);

Combine parseCombine(const std::string& name);                      // single, sum, spm
HistogramDistance parseHistogramDistance(const std::string& name);  // l1, l2, chi2
const char* combineName(Combine c);
const char* histogramDistanceName(HistogramDistance d);

}  // namespace shape
